"""Every benchmark script runs as a user runs it, ``python benchmarks/x.py --quick`` from the repository root
in a fresh interpreter without PYTHONPATH, and prints its table. No number is checked: performance claims
live in the benchmarks' output, never in a test. A script that cannot run says why in one line."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
HELPERS = {"bench_support", "peer_fi_demo", "peer_models"}
"""Modules the scripts import, not scripts."""
TABLE = {
    "app_soak": "summary ur5:",
    "app_step_cost": "| ur5 |",
    "classroom": "| students | RTF median |",
    "core_benchmark": "One closed-loop step (Simulation.step)",
    "drag_latency": "| 3 | ",
    "guard_cost": "real-time factor, median (min)",
    "idle_cpu": "| ur5 |",
    "joint_limits_benchmark": "objective+clamp",
    "load": "broadcast frames encoded / sent again",
    "peers": "Agreement with fi-demo's ee pose and Jacobian",
    "sweep_budget": "median",
    "sweep_rtf": "median RTF without a sweep",
    "ui_latency": "| CSV export |",
    "urdf_load_budget": "cycle below the root",
}
"""A line of each script's table (the last part it prints, where it has several)."""
OWN_SMOKE_TEST = {
    "atlas": "tests/test_atlas_bench.py",
    "ik": "tests/test_solve_ik_extras.py",
    "sweep_scale": "tests/test_sweep_scale_bench.py",
}
"""Scripts whose ``--quick`` run is smoke-tested beside their feature's tests (with their own arguments)."""
TIMEOUT = 1200.0  # s: a hang guard for a loaded machine, not a speed claim


def _run(args: list[str], timeout: float = TIMEOUT) -> subprocess.CompletedProcess:
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    return subprocess.run([sys.executable, *args], cwd=ROOT, env=env, capture_output=True, text=True, timeout=timeout)


def test_every_script_is_listed():
    scripts = {p.stem for p in (ROOT / "benchmarks").glob("*.py")} - HELPERS
    assert scripts == set(TABLE) | set(OWN_SMOKE_TEST)
    for script, test in OWN_SMOKE_TEST.items():
        text = (ROOT / test).read_text()
        assert f"benchmarks/{script}.py" in text, (script, test)  # its test runs the script as a user does


@pytest.mark.parametrize(
    "script", [pytest.param(s, marks=pytest.mark.browser) if s == "app_soak" else s for s in sorted(TABLE)]
)
def test_quick_run_prints_its_table(script):
    done = _run([f"benchmarks/{script}.py", "--quick"])
    assert done.returncode == 0, done.stderr[-3000:]
    assert TABLE[script] in done.stdout, done.stdout[-3000:]


def test_a_missing_module_fails_at_once_in_one_line():
    code = "import sys; sys.argv = ['x.py']; import bench_support; bench_support.require('fi_demo_no_such_module')"
    done = _run(["-c", f"import sys; sys.path.insert(0, 'benchmarks'); {code}"], timeout=120)
    assert done.returncode == 2
    assert done.stderr.strip().splitlines() == [
        "x.py: error: needs the Python module 'fi_demo_no_such_module' (No module named 'fi_demo_no_such_module'); "
        'install it: pip install -e ".[test]"'
    ]


def test_a_child_that_dies_is_reported_with_its_exit_code_and_last_line():
    sys.path.insert(0, str(ROOT / "benchmarks"))
    try:
        import bench_support
    finally:
        sys.path.remove(str(ROOT / "benchmarks"))
    child = bench_support.Child([sys.executable, "-c", "print('loading'); raise SystemExit(3)"], "the demo server")
    with pytest.raises(bench_support.BenchmarkError, match=r"the demo server exited with code 3 .*last line: loading"):
        child.wait_for(r"open http://", timeout=120)
    silent = bench_support.Child([sys.executable, "-c", "import time; time.sleep(600)"], "a silent child")
    with pytest.raises(bench_support.BenchmarkError, match=r"a silent child printed no line matching"):
        silent.wait_for(r"open http://", timeout=0.5)
    assert silent.proc.poll() is not None  # stopped, not left running
