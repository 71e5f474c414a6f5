"""benchmarks/atlas.py runs (``--quick``) and prints its table: a smoke test, no timing is asserted."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent


def test_the_quick_benchmark_prints_its_table():
    run = subprocess.run(
        [sys.executable, "benchmarks/atlas.py", "--quick", "--repeats", "1"],
        cwd=REPO, capture_output=True, text=True, timeout=300,
    )  # fmt: skip
    assert run.returncode == 0, run.stderr
    lines = run.stdout.splitlines()
    assert lines[1].split()[:4] == ["robot", "grid", "task", "median"]
    row = lines[2].split()
    assert row[:3] == ["ur5", "32x32", "pose"] and float(row[3]) > 0 and int(row[-1]) > 0
