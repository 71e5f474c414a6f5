"""What the singularity atlas costs: σ_min and w over a grid of two joints, in one batched call.

For each robot and grid, :func:`fi_core.singularity_atlas.compute_atlas` runs ``--repeats`` times (after one
warm-up); the table gives the median and the fastest wall time, the time per cell and the share of the
batched SVD in it (measured in the same run, median of its own repeats). The goal: 128 x 128 cells of the
UR5's pose Jacobian in at most 2 s.

    python benchmarks/atlas.py            # 64 x 64, 128 x 128 and 256 x 256 on the UR5, Panda, planar 3R
    python benchmarks/atlas.py --quick    # 32 x 32 on the UR5 only, 3 repeats (a smoke test)
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))

GOAL_S = 2.0
"""The goal for 128 x 128 cells of the UR5, s (docs/app.md: a person should not wait for a map)."""


def measure(robot: str, shape: tuple[int, int], repeats: int) -> dict:
    """Median and best wall time of one atlas, and of its batched SVD alone, s."""
    import robots
    from app.atlas.cli import compute

    model = robots.load(robot)
    q = np.asarray(model.q_default, dtype=float)
    task = "position" if getattr(model, "planar_axes", None) else "pose"
    compute(model, q, (1, 2), shape, task)  # warm-up
    times, svd = [], []
    K = np.random.default_rng(0).normal(size=(shape[0] * shape[1], 6 if task == "pose" else 2, model.chain.n_dof))
    for _ in range(repeats):
        start = time.perf_counter()
        atlas = compute(model, q, (1, 2), shape, task)
        times.append(time.perf_counter() - start)
        start = time.perf_counter()
        np.linalg.svd(K, compute_uv=False)
        svd.append(time.perf_counter() - start)
    cells = shape[0] * shape[1]
    median = statistics.median(times)
    return {
        "robot": robot,
        "grid": f"{shape[0]}x{shape[1]}",
        "task": task,
        "median_s": median,
        "best_s": min(times),
        "us_per_cell": 1e6 * median / cells,
        "svd_share": statistics.median(svd) / median,
        "singular": int(atlas.singular.sum()),
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="32 x 32 on the UR5, 3 repeats")
    parser.add_argument("--repeats", type=int, default=None, help="timed runs per case (default 7; --quick 3)")
    args = parser.parse_args(argv)
    repeats = args.repeats or (3 if args.quick else 7)
    if args.quick:
        cases = [("ur5", (32, 32))]
    else:
        cases = [(r, s) for r in ("ur5", "panda", "planar_3r") for s in ((64, 64), (128, 128), (256, 256))]
    print(f"singularity atlas, joints 2 x 3, {repeats} timed runs per case (median; best)")
    head = ("robot", "grid", "task", "median s", "best s", "µs/cell", "SVD share", "singular")
    print(f"{head[0]:<10} " + " ".join(f"{h:>{w}}" for h, w in zip(head[1:], (8, 8, 9, 8, 8, 9, 8), strict=True)))
    for robot, shape in cases:
        r = measure(robot, shape, repeats)
        print(
            f"{r['robot']:<10} {r['grid']:>8} {r['task']:>8} {r['median_s']:>9.3f} {r['best_s']:>8.3f} "
            f"{r['us_per_cell']:>8.1f} {100 * r['svd_share']:>8.0f}% {r['singular']:>8}"
        )
        if (robot, shape) == ("ur5", (128, 128)):
            verdict = "met" if r["median_s"] <= GOAL_S else "MISSED"
            print(f"{'':<10} goal: 128 x 128 UR5 in <= {GOAL_S:g} s: {verdict} ({r['median_s']:.3f} s median)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
