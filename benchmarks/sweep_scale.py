"""How the gain map scales on Dask (issue 21): a 48 x 48 grid in this process and on 1 and 2 local workers,
for a few tile sizes; per-cell cost, the speed-up, and each tile's overhead on the cluster.

Every configuration runs the same study (UR5, pose task, the "line through singularity", ``--duration``
simulated seconds), interleaved ``--repeat`` times; the table gives medians of wall time (the cluster is
started before and is not timed: its start-up is printed apart). It also checks that every configuration
computed the same numbers as the in-process run with the same tiles.

    python benchmarks/sweep_scale.py                  # 48 x 48, 0.5 s, tiles of 64, 144 and 576 cells
    python benchmarks/sweep_scale.py --repeat 3
    python benchmarks/sweep_scale.py --quick          # 8 x 8, 0.02 s: a smoke test of the script

Columns: ``ms/cell`` is wall time per cell; ``cost vs here`` the worker-time per cell (wall x workers) over
the in-process run's with the same tiles (1.00: no overhead); ``speed-up`` the in-process wall time over this
one; ``overhead/tile`` the extra worker-time per tile over the in-process run (what a tile costs beyond its
simulation: pickling, scheduling, the result's trip back).
"""

from __future__ import annotations

import argparse
import contextlib
import os
import statistics
import sys
import time
from pathlib import Path

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):  # as fi-demo does, before NumPy
    os.environ.setdefault(_var, "1")

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

import numpy as np  # noqa: E402  (after the BLAS settings)

from app.sweep import grid, scenario  # noqa: E402
from app.sweep.cluster import ClusterSpec, open_executor  # noqa: E402
from app.sweep.engine import run_sweep  # noqa: E402
from app.sweep.tiles import plan_tiles  # noqa: E402

HEADER = (
    "| where | tile cells | tiles | wall s | ms/cell | cost vs here | speed-up | overhead/tile ms | same numbers |\n"
    "| --- | --- | --- | --- | --- | --- | --- | --- | --- |"
)


def _same(a, b) -> bool:
    return all(np.array_equal(a.metrics[n], b.metrics[n], equal_nan=True) for n in b.metrics) and np.array_equal(
        a.final_q, b.final_q
    )


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="8 x 8 cells, 0.02 s, tiles of 16 and 64")
    parser.add_argument("--repeat", type=int, default=1, help="interleaved repetitions (medians are shown)")
    parser.add_argument("--duration", type=float, default=None, help="simulated seconds per cell (0.5)")
    parser.add_argument("--cells", type=int, default=None, help="values per axis (48)")
    parser.add_argument("--tiles", default=None, help="comma list of tile sizes (64,144,576)")
    args = parser.parse_args(argv)
    n = args.cells or (8 if args.quick else 48)
    duration = args.duration or (0.02 if args.quick else 0.5)
    sizes = [int(t) for t in (args.tiles or ("16,64" if args.quick else "64,144,576")).split(",")]
    sc = scenario.from_robot("ur5", "line through singularity", task="pose", duration=duration)
    g = grid.make_grid(sc.params, "gamma", "lambda_p", shape=(n, n))
    print(f"{n} x {n} = {g.size} cells, {sc.n_steps} steps each, {os.cpu_count()} cores, load {os.getloadavg()[0]:.1f}")

    walls: dict[tuple[str, int], list[float]] = {}
    results: dict[tuple[str, int], object] = {}
    startup = {}
    with contextlib.ExitStack() as stack:
        executors = {"here": None}
        for workers in (1, 2):
            start = time.perf_counter()
            executors[f"{workers} worker" + ("s" if workers > 1 else "")] = stack.enter_context(
                open_executor(ClusterSpec(workers=workers))
            )
            startup[workers] = time.perf_counter() - start
        for _ in range(max(1, args.repeat)):  # interleaved: a change of the machine's load hits every column
            for size in sizes:
                for where, executor in executors.items():
                    start = time.perf_counter()
                    result = run_sweep(sc, g, executor=executor, tile_cells=size)
                    walls.setdefault((where, size), []).append(time.perf_counter() - start)
                    results[(where, size)] = result

    print(f"local cluster start-up: 1 worker {startup[1]:.1f} s, 2 workers {startup[2]:.1f} s (not in the table)")
    print(HEADER)
    for size in sizes:
        tiles = len(plan_tiles(g, size))
        here = statistics.median(walls[("here", size)])
        for where, workers in (("here", 1), ("1 worker", 1), ("2 workers", 2)):
            wall = statistics.median(walls[(where, size)])
            overhead = (wall * workers - here) / tiles * 1e3
            same = _same(results[(where, size)], results[("here", size)])
            cost = wall * workers / here
            print(
                f"| {where} | {size} | {tiles} | {wall:.2f} | {wall / g.size * 1e3:.3f} | {cost:.2f} | "
                f"{here / wall:.2f} | {overhead if where != 'here' else 0.0:.1f} | {'yes' if same else 'NO'} |"
            )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
