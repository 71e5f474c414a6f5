"""How the gain map scales on Dask: a 48 x 48 grid in this process and on 1 and 2 local workers,
for a few tile sizes; per-cell cost, the speed-up, and each tile's overhead on the cluster.

Every configuration runs the same study (UR5, pose task, the "line through singularity", ``--duration``
simulated seconds), interleaved ``--repeat`` times; the table gives medians of wall time (the cluster is
started before and is not timed: its start-up is printed apart), and CPU times. It also checks that every configuration
computed the same numbers as the in-process run with the same tiles.

    python benchmarks/sweep_scale.py                  # 48 x 48, 0.2 s, tiles of 64, 144 and 576 cells
    python benchmarks/sweep_scale.py --repeat 3
    python benchmarks/sweep_scale.py --quick          # 8 x 8, 0.02 s: a smoke test of the script

The machine is shared, so wall times (and the wall speed-up) depend on its load; CPU times hardly do.
Columns: ``CPU s`` is the CPU time of the whole run (this process, the scheduler in it, and every worker
process, all threads); ``CPU vs here`` that over the in-process run with the same tiles (1.00: Dask costs
nothing extra); ``CPU overhead/tile`` the extra CPU per tile (pickling, scheduling, the result's trip back);
``speed-up, CPU`` the in-process CPU time over the busiest process's (the speed-up with one free core per
worker); ``speed-up, wall`` the measured one.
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

try:
    import psutil
except ImportError:  # one line, not a traceback: it is a test-extra dependency
    raise SystemExit('sweep_scale: error: needs psutil (pip install psutil, or pip install -e ".[test]")') from None

from app.sweep import grid, scenario  # noqa: E402
from app.sweep.cluster import ClusterSpec, open_executor  # noqa: E402
from app.sweep.engine import run_sweep  # noqa: E402
from app.sweep.tiles import plan_tiles  # noqa: E402

HEADER = (
    "| where | tile cells | tiles | wall s | CPU s | CPU ms/cell | CPU vs here | CPU overhead/tile ms "
    "| speed-up, CPU | speed-up, wall | same numbers |\n"
    "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"
)


def _same(a, b) -> bool:
    return all(np.array_equal(a.metrics[n], b.metrics[n], equal_nan=True) for n in b.metrics) and np.array_equal(
        a.final_q, b.final_q
    )


def _cpu(processes) -> list[float]:
    """CPU seconds (user + system, every thread) used so far by each process."""
    return [sum(p.cpu_times()[:2]) for p in processes]


def _measure(sc, g, executor, size: int, workers) -> dict:
    main0, workers0 = time.process_time(), _cpu(workers)
    start = time.perf_counter()
    result = run_sweep(sc, g, executor=executor, tile_cells=size)
    wall = time.perf_counter() - start
    per_worker = [b - a for a, b in zip(workers0, _cpu(workers), strict=True)]
    main = time.process_time() - main0
    return {"wall": wall, "cpu": main + sum(per_worker), "path": max([main, *per_worker]), "result": result}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="8 x 8 cells, 0.02 s, tiles of 16 and 64")
    parser.add_argument("--repeat", type=int, default=1, help="interleaved repetitions (medians are shown)")
    parser.add_argument("--duration", type=float, default=None, help="simulated seconds per cell (0.2)")
    parser.add_argument("--cells", type=int, default=None, help="values per axis (48)")
    parser.add_argument("--tiles", default=None, help="comma list of tile sizes (64,144,576)")
    args = parser.parse_args(argv)
    n = args.cells or (8 if args.quick else 48)
    duration = args.duration or (0.02 if args.quick else 0.2)
    sizes = [int(t) for t in (args.tiles or ("16,64" if args.quick else "64,144,576")).split(",")]
    sc = scenario.from_robot("ur5", "line through singularity", task="pose", duration=duration)
    g = grid.make_grid(sc.params, "gamma", "lambda_p", shape=(n, n))
    load0 = os.getloadavg()[0]
    print(f"{n} x {n} = {g.size} cells, {sc.n_steps} steps each, {os.cpu_count()} cores, load {load0:.1f}")

    runs: dict[tuple[str, int], list[dict]] = {}
    startup = {}
    with contextlib.ExitStack() as stack:
        executors = {"here": (None, [])}
        for workers in (1, 2):
            start = time.perf_counter()
            executor = stack.enter_context(open_executor(ClusterSpec(workers=workers)))
            startup[workers] = time.perf_counter() - start
            pids = executor.client.run(os.getpid).values()
            executors[f"{workers} worker" + ("s" if workers > 1 else "")] = (
                executor,
                [psutil.Process(p) for p in pids],
            )
        warm = grid.make_grid(sc.params, "gamma", "lambda_p", shape=(2, 2))
        for executor, _ in executors.values():  # imports, caches and the workers' first task: not measured
            run_sweep(sc, warm, executor=executor)
        for _ in range(max(1, args.repeat)):  # interleaved: a change of the machine's load hits every column
            for size in sizes:
                for where, (executor, processes) in executors.items():
                    runs.setdefault((where, size), []).append(_measure(sc, g, executor, size, processes))

    print(
        f"local cluster start-up: 1 worker {startup[1]:.1f} s, 2 workers {startup[2]:.1f} s (not in the table); "
        f"load {load0:.1f} -> {os.getloadavg()[0]:.1f}"
    )
    print(HEADER)
    for size in sizes:
        tiles = len(plan_tiles(g, size))
        here = {k: statistics.median(r[k] for r in runs[("here", size)]) for k in ("wall", "cpu", "path")}
        for where in ("here", "1 worker", "2 workers"):
            m = {k: statistics.median(r[k] for r in runs[(where, size)]) for k in ("wall", "cpu", "path")}
            same = all(_same(r["result"], runs[("here", size)][0]["result"]) for r in runs[(where, size)])
            overhead = (m["cpu"] - here["cpu"]) / tiles * 1e3
            print(
                f"| {where} | {size} | {tiles} | {m['wall']:.2f} | {m['cpu']:.2f} | {m['cpu'] / g.size * 1e3:.3f} | "
                f"{m['cpu'] / here['cpu']:.2f} | {overhead:.1f} | {here['cpu'] / m['path']:.2f} | "
                f"{here['wall'] / m['wall']:.2f} | {'yes' if same else 'NO'} |"
            )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
