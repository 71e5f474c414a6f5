"""Cost of the joint-limit mode in one closed-loop step (``Simulation.step``), measured in one run.

Run: ``python benchmarks/joint_limits_benchmark.py`` (about a minute; ``--quick`` for a smoke
run). The UR5 and the Panda (``robots.load``) track a circle (pose and position tasks) with FI (gamma = 1e4),
pinv and DLS, dt = 1 ms, in three modes: ``off`` (``joint_limits=None``: the hot path must cost what it did
before the mode existed), ``objective`` (the limit row of eqs. 23-25) and ``objective+clamp`` (plus the hard
velocity clamp). Run it with ``PYTHONPATH=<an older checkout>`` to time ``off`` on code without the mode
(the other modes are then skipped; ``--off-only`` times the same table on this code). Interleaved blocks,
median CPU time, one BLAS thread, as in ``core_benchmark.py``.
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # before numpy is imported (see core_benchmark.py)
os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("MKL_NUM_THREADS", "1")

import argparse  # after the thread settings on purpose
import dataclasses

from core_benchmark import interleaved_us  # benchmarks/ is on sys.path when this script runs

import fi_core as fc
import robots

DT = 1e-3  # s
HAS_LIMITS = "joint_limits" in {f.name for f in dataclasses.fields(fc.SimulationParams)}


def make_simulation(model, task: str, method: str, mode: str) -> fc.Simulation:
    extra = {}
    if mode != "off":
        extra = {"joint_limits": fc.JointLimits.from_chain(model.chain), "joint_limit_clamp": mode != "objective"}
    params = fc.SimulationParams(method=method, task=task, gamma=1e4, **extra)
    sim = fc.Simulation(model.chain, params, q0=model.q_default)
    start = sim.current_pose()
    sim.set_reference(fc.Circle(center=start.position - [0.05, 0.0, 0.0], radius=0.05, period=4.0, quat=start.quat))
    return sim


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--rounds", type=int, default=15, help="interleaved blocks per candidate (median taken)")
    parser.add_argument("--quick", action="store_true", help="fewer repetitions (a smoke run)")
    parser.add_argument("--off-only", action="store_true", help="time the mode off only (the same table as old code)")
    args = parser.parse_args(argv)
    rounds, block = (3, 50) if args.quick else (args.rounds, 300)
    modes = ("off", "objective", "objective+clamp") if HAS_LIMITS and not args.off_only else ("off",)
    print("Simulation.step with the joint-limit mode off / objective / objective + clamp, median us per step")
    print(f"{'robot':<7} {'task':<9} {'method':<7}" + "".join(f" {m:>16}" for m in modes))
    for name in ("ur5", "panda"):
        model = robots.load(name)
        sims = {
            (task, method, mode): make_simulation(model, task, method, mode)
            for task in ("pose", "position")
            for method in ("fi", "pinv", "dls")
            for mode in modes
        }
        t = interleaved_us({key: (lambda s=s: s.step(DT)) for key, s in sims.items()}, rounds, block)
        for task in ("pose", "position"):
            for method in ("fi", "pinv", "dls"):
                cells = "".join(f" {t[(task, method, mode)]:>16.1f}" for mode in modes)
                print(f"{name:<7} {task:<9} {method:<7}{cells}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
