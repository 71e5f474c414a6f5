"""``fi-demo sweep`` with a cluster, through the real command line in a subprocess: bad ``--axis``,
``--scheduler`` and ``--workers`` values get one line and exit 2; without Dask, one line saying how to
install it; Ctrl-C on a ``--workers 2`` run exits 130 and leaves no worker process behind."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
from pathlib import Path

import psutil
import pytest
from conftest import wait_for
from polling import ctrl_c_reaches_the_child

REPO = Path(__file__).resolve().parent.parent
DEADLINE = 120.0


def _env(**extra: str) -> dict:
    path = os.pathsep.join([*extra.pop("front", "").split(os.pathsep), str(REPO)]).strip(os.pathsep)
    return dict(os.environ, PYTHONPATH=path, **extra)


def _sweep(*args: str, env: dict | None = None) -> subprocess.CompletedProcess:
    cmd = [sys.executable, "-m", "app.cli", "sweep", *args]
    return subprocess.run(cmd, capture_output=True, text=True, env=env or _env(), timeout=DEADLINE, cwd=REPO)


@pytest.mark.parametrize(
    ("args", "match"),
    [
        (["--axis", "gamma=1e6:1e2:3", "--axis", "lambda_p=1:2:2"], "LOW < HIGH"),
        (["--axis", "speed=1:2:3", "--axis", "lambda_p=1:2:2"], "invalid gain='speed'"),
        (["--axis", "gamma=1:2:" + "9" * 5000, "--axis", "lambda_p=1:2:2"], "invalid axis="),
        (["--scheduler", "http://10.0.0.5:8786"], "invalid --scheduler 'http://10.0.0.5:8786'"),
        (["--scheduler", "tcp://host:99999"], "port in 1..65535"),
        (["--workers", "0"], "invalid --workers '0'"),
    ],
)
def test_bad_axis_scheduler_and_workers_get_one_line_and_exit_2(tmp_path, args, match):
    done = _sweep(*args, "--out", str(tmp_path / "never"))
    assert done.returncode == 2, done.stderr
    assert done.stderr.count("\n") == 1 and done.stderr.startswith("fi-demo sweep: error: "), done.stderr
    assert match in done.stderr and "Traceback" not in done.stderr
    assert not (tmp_path / "never").exists()


def test_without_dask_a_cluster_gets_one_line_saying_how_to_install_it(tmp_path):
    hidden = tmp_path / "hide"
    (hidden / "distributed").mkdir(parents=True)
    (hidden / "distributed" / "__init__.py").write_text("raise ImportError('hidden for the test')\n")
    env = _env(front=str(hidden))
    for option in (["--workers", "2"], ["--scheduler", "tcp://127.0.0.1:8786"]):
        done = _sweep(*option, "--quick", "--out", str(tmp_path / "never"), env=env)
        assert done.returncode == 2, done.stderr
        assert done.stderr.count("\n") == 1 and "pip install 'fi-demo[cluster]'" in done.stderr, done.stderr
    server = subprocess.run(
        [sys.executable, "-m", "app.cli", "--workers", "2", "--port", "0"],
        capture_output=True, text=True, env=env, timeout=DEADLINE, cwd=REPO,
    )  # fmt: skip
    assert server.returncode == 2 and server.stderr.count("\n") == 1 and "[cluster]" in server.stderr
    assert not (tmp_path / "never").exists()


def test_ctrl_c_stops_the_local_cluster_and_leaves_no_worker_process(tmp_path):
    out = tmp_path / "out"
    cmd = [sys.executable, "-m", "app.cli", "sweep", "--workers", "2", "--grid", "8x8", "--duration", "20"]
    cmd += ["--tile-cells", "8", "--out", str(out)]  # 8 tiles of 20 s: minutes if not stopped
    proc = subprocess.Popen(
        cmd,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=_env(),
        cwd=REPO,
        start_new_session=True,
        preexec_fn=ctrl_c_reaches_the_child,
    )  # its own process group, as a shell gives a command: Ctrl-C goes to the whole group
    parent = psutil.Process(proc.pid)
    seen: set[psutil.Process] = set()

    def workers_running() -> bool:
        seen.update(parent.children(recursive=True))
        return (out / "tiles" / "study.json").exists() and len(seen) >= 2  # the cluster is up, the work begun

    try:
        assert wait_for(workers_running, timeout=DEADLINE, every=0.2), f"no cluster: {proc.poll()}"
        seen.update(parent.children(recursive=True))
        os.killpg(proc.pid, signal.SIGINT)  # what a terminal's Ctrl-C does
        _, err = proc.communicate(timeout=DEADLINE)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 130, err
    assert "interrupted" in err and "Traceback" not in err
    assert not (out / "sweep.csv").exists()

    def all_gone() -> bool:
        return not [p for p in seen if p.is_running() and p.status() != psutil.STATUS_ZOMBIE]

    assert wait_for(all_gone, timeout=DEADLINE, every=0.2), [p.cmdline()[:3] for p in seen if p.is_running()]
