"""What loading a URDF costs at the edges of the loader's budget, and what refusing one costs.

For each case, a fresh interpreter (so its peak RSS is the load's own) imports ``robots``, then calls
``robots.load`` five times (once with ``--quick``) and prints the median time, the peak RSS growth over the
import, and the outcome.
The cases: a bundled arm, the largest accepted models (64-joint chain, 256 joints, a 4 MiB file, 17,000 XML
elements) and files that are refused (23,000 joints in 4.4 MB, a 3,000-joint chain, a cycle).

    python benchmarks/urdf_load_budget.py            # about 15 s
    python benchmarks/urdf_load_budget.py --quick    # one load per case (a smoke run)

Writes only into a temporary directory. A measuring interpreter that fails or takes more than 120 s is
reported in its row; the other rows still run.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
from pathlib import Path

from bench_support import REPO, run  # benchmarks/ is on sys.path when this script runs

LIMIT = '<limit lower="-1" upper="1" effort="1" velocity="1"/>'

MEASURE = r"""
import resource, statistics, sys, time
import robots
before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
times, outcome = [], ""
for _ in range(int(sys.argv[2])):
    start = time.perf_counter()
    try:
        model = robots.load(sys.argv[1])
        outcome = f"loaded, {model.n_dof} DoF"
    except robots.RobotError as exc:
        outcome = f"{type(exc).__name__}: {exc.reason[:60]}"
    times.append(time.perf_counter() - start)
grown = (resource.getrusage(resource.RUSAGE_SELF).ru_maxrss - before) / 1024
print(f"{statistics.median(times) * 1e3:.1f}\t{grown:.1f}\t{outcome}")
"""


def arms(n_arms: int, per_arm: int, extra: str = "") -> str:
    links, joints = ['<link name="base"/>'], []
    for a in range(n_arms):
        names = ["base", *(f"a{a}_l{i}" for i in range(1, per_arm + 1))]
        links += [f'<link name="{name}"/>' for name in names[1:]]
        joints += [
            f'<joint name="a{a}_j{i}" type="revolute"><parent link="{names[i - 1]}"/><child link="{names[i]}"/>'
            f'<axis xyz="0 0 1"/>{LIMIT}</joint>'
            for i in range(1, per_arm + 1)
        ]
    return '<robot name="x">' + "".join(links) + "".join(joints) + extra + "</robot>"


def cases() -> dict[str, str]:
    four_arms = arms(4, 64)
    cycle = (
        '<robot name="x"><link name="root"/><link name="x"/><link name="a"/><link name="b"/><link name="c"/>'
        '<joint name="j0" type="fixed"><parent link="root"/><child link="x"/></joint>'
        '<joint name="j1" type="fixed"><parent link="a"/><child link="b"/></joint>'
        '<joint name="j2" type="fixed"><parent link="b"/><child link="a"/></joint>'
        '<joint name="j3" type="fixed"><parent link="b"/><child link="c"/></joint></robot>'
    )
    return {
        "64-joint chain": arms(1, 64),
        "256 joints (4 arms of 64)": four_arms,
        "4 MiB, 256 joints": arms(4, 64, "<!--" + "x" * (4 * 2**20 - len(four_arms) - 20) + "-->"),
        "17,000 XML elements": arms(4, 64, "<gazebo/>" * 17_000),
        "23,000 joints (4.4 MB)": arms(1, 23_000),
        "3,000-joint chain": arms(1, 3_000),
        "cycle below the root": cycle,
    }


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="one load per case (a smoke run)")
    repeats = "1" if parser.parse_args().quick else "5"
    rows = [("panda (bundled)", "panda")]
    with tempfile.TemporaryDirectory() as tmp:
        for name, text in cases().items():
            path = Path(tmp) / f"case{len(rows)}.urdf"
            path.write_text(text, encoding="utf-8")
            rows.append((name, str(path)))
        print(f"{'case':<28} {'size':>9} {'median ms':>10} {'peak RSS +MB':>13}  outcome")
        for name, target in rows:
            size = Path(target).stat().st_size if target.endswith(".urdf") else 0
            try:
                result = subprocess.run(
                    [sys.executable, "-c", MEASURE, target, repeats],
                    cwd=REPO,
                    capture_output=True,
                    text=True,
                    timeout=120,
                )
            except subprocess.TimeoutExpired:
                print(f"{name:<28} failed: took more than 120 s (stopped)")
                continue
            if result.returncode != 0:
                last = (result.stderr.strip() or "no output").splitlines()[-1]
                print(f"{name:<28} failed: exit code {result.returncode}: {last}")
                continue
            ms, rss, outcome = result.stdout.strip().split("\t")
            print(f"{name:<28} {size / 1e3:>7.0f}kB {ms:>10} {rss:>13}  {outcome}")
    return 0


if __name__ == "__main__":
    raise SystemExit(run(main))
