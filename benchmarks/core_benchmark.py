"""Median per-step cost of the FI core against pinv and DLS, measured in one run on this machine.

Run: ``python benchmarks/core_benchmark.py`` (about 15 s; ``--quick`` for a smoke run). Tables:

1. The FI update + modified control (eqs. 18, 21) for K of 3x3, 6x6 and 6x7, through the raw functions
   (``integrate_theta`` + ``modified_control``) and through the object API (``FilteredInverse.update`` +
   ``modified_control``), against the pinv and DLS controls, in two regimes: (a) a gain at which one Euler
   step per dt is stable (the FI takes that single step) and (b) the paper's own gains with lengths in cm
   (Case I: 3-DoF Zebra Zero, Gamma = I; Case III: 6-DoF, Gamma = 25 I; Panda, 25 I; dt = 1 ms), where
   Theta is integrated exactly by scaling and squaring. Then ``integrate_theta`` alone on the UR5's 6x6.
2. One whole closed-loop step (``Simulation.step``: FK + Jacobian + task + law + integration) of the UR5
   and the Panda (``robots.load``), pose and position tasks, FI (gamma = 1e4) / pinv / DLS, circular
   reference, dt = 1 ms.
3. A batch of 1,000 UR5s, scalar gains and per-robot gains (``SimulationParams`` fields as (1000,) arrays:
   the same values, then a spread of them), and the stiffest gain of the spread as a scalar.
4. Building a ``Simulation`` for an existing chain.

Measurements are interleaved (every candidate of a table runs one block in turn, over and over) and the
median block is reported, so a busy machine shifts all columns together; ratios are taken within the run.
CPU time (``time.process_time``) is measured, not wall time, since the machine is shared. BLAS runs with one
thread (set below, before NumPy loads): the products here are tiny, and on a shared 2-core machine extra
BLAS threads only spin. Performance claims of the project live here, never in unit tests.
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # before numpy is imported (see the module docstring)
os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("MKL_NUM_THREADS", "1")

import argparse  # after the thread settings on purpose (ruff does not flag E402 here)
import statistics
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))  # runnable without PYTHONPATH too

import fi_core as fc
import robots

DT = 1e-3  # s


def interleaved_us(candidates: dict, rounds: int, block: int, warm: bool = False) -> dict[str, float]:
    """Median per-call CPU time (us) of each callable, measured in interleaved blocks of ``block`` calls.

    ``warm``: one untimed call before each block, for candidates whose data outgrow the caches (a batch of
    1,000): otherwise the first block after a switch pays for reloading them.
    """
    samples: dict[str, list[float]] = {name: [] for name in candidates}
    for fn in candidates.values():
        fn()  # warm-up
    for _ in range(rounds):
        for name, fn in candidates.items():
            if warm:
                fn()
            t0 = time.process_time()
            for _ in range(block):
                fn()
            samples[name].append((time.process_time() - t0) / block * 1e6)
    return {name: statistics.median(values) for name, values in samples.items()}


# ------------------------------------------------------------------ table 1: the laws
def zebra_jacobian(units: str, dof: int) -> np.ndarray:
    """The Zebra Zero's Jacobian at the paper's q(0): (3, 3) for Case I, (6, 6) for Case III."""
    if dof == 3:
        model = robots.load("zebra_zero", ee_link="wrist_center")
        q = np.zeros(model.chain.n_dof)
        q[:3] = (0.0, np.pi / 2, -np.pi)
    else:
        model = robots.load("zebra_zero")
        q = np.array([0.0, np.pi / 2, -np.pi, 0.0, np.pi / 2, 0.0])
    chain = model.chain.scaled(100.0) if units == "cm" else model.chain
    J = chain.jacobian(q, len(chain.link_names) - 1)
    return J[:3, :3] if dof == 3 else J


def panda_jacobian(units: str) -> np.ndarray:
    model = robots.load("panda")
    chain = model.chain.scaled(100.0) if units == "cm" else model.chain
    return chain.jacobian(model.q_default, len(chain.link_names) - 1)


def law_table(rounds: int, block: int) -> list[tuple]:
    rows = []
    cases = [
        ("3x3", zebra_jacobian("cm", 3), 1.0, "b: Case I, cm, Gamma = I"),
        ("6x6", zebra_jacobian("cm", 6), 25.0, "b: Case III, cm, Gamma = 25 I"),
        ("6x7", panda_jacobian("cm"), 25.0, "b: Panda, cm, Gamma = 25 I"),
    ]
    for name, K, gamma_b, label_b in cases:
        m, n = K.shape
        v = np.linspace(1.0, 2.0, m)
        bound = float(np.vdot(K, K))
        # Regime (a): gamma dt ||K||_F^2 = 0.04, where the "auto" integrator takes one Euler step (<= 0.05).
        gamma_a = 0.04 / (DT * bound)
        delta, w0 = 300.0, 1e3  # the paper's DLS (cm^2, cm^3)
        for gamma, label in ((gamma_a, f"a: gamma = {gamma_a:.2g} (one Euler step)"), (gamma_b, label_b)):
            theta0 = np.linalg.pinv(K) * 0.5
            raw = {"theta": theta0}
            fi = fc.FilteredInverse(n, m, gamma, theta0=theta0)

            def raw_step(K=K, v=v, gamma=gamma, raw=raw):
                raw["theta"] = fc.integrate_theta(raw["theta"], K, gamma, DT)
                return fc.modified_control(raw["theta"], K, v)

            def object_step(K=K, v=v, fi=fi):
                return fc.modified_control(fi.update(K, DT), K, v)

            t = interleaved_us(
                {
                    "raw": raw_step,
                    "object": object_step,
                    "pinv": lambda K=K, v=v: fc.pinv_control(K, v),
                    "dls": lambda K=K, v=v, d=delta, w=w0: fc.dls_control(K, v, d, w),
                },
                rounds,
                block,
            )
            rows.append((name, label, gamma * DT * bound, t["raw"], t["object"], t["pinv"], t["dls"]))
    return rows


def integrate_table(rounds: int, block: int) -> dict[str, float]:
    ur5 = robots.load("ur5")
    K = ur5.chain.jacobian(ur5.q_default + 0.2, len(ur5.chain.link_names) - 1)  # (6, 6), m and rad
    theta = np.linalg.pinv(K) * 0.5
    return interleaved_us(
        {
            "integrate_theta, exact, 6x6 (UR5, gamma = 1e4)": lambda: fc.integrate_theta(theta, K, 1e4, DT),
            "pinv_control, 6x6 (for scale)": lambda: fc.pinv_control(K, K[0]),
        },
        rounds,
        block,
    )


# ------------------------------------------------------------------ tables 2-3: the closed loop
def make_simulation(model, task: str, method: str, q0: np.ndarray, **gains) -> fc.Simulation:
    params = fc.SimulationParams(method=method, task=task, **({"gamma": 1e4} | gains))
    sim = fc.Simulation(model.chain, params, q0=q0)
    start = sim.current_pose()
    circle = fc.Circle(center=start.position - [0.05, 0.0, 0.0], radius=0.05, period=4.0, quat=start.quat)
    sim.set_reference(circle)
    return sim


def step_table(rounds: int, block: int) -> list[tuple]:
    rows = []
    for name in ("ur5", "panda"):
        model = robots.load(name)
        sims = {
            (task, method): make_simulation(model, task, method, model.q_default)
            for task in ("pose", "position")
            for method in ("fi", "pinv", "dls")
        }
        t = interleaved_us({key: (lambda s=s: s.step(DT)) for key, s in sims.items()}, rounds, block)
        rows += [(name, task, method, us) for (task, method), us in t.items()]
    return rows


def batch_table(rounds: int, block: int, size: int = 1000) -> list[tuple]:
    """Rows (task, gains, us per step, robot-steps/s) for a batch of ``size`` UR5s.

    "per-robot =" gives every robot the scalar run's own gains as (size,) arrays: the cost of per-robot
    gains themselves. "per-robot spread" is a gain sweep (Gamma 1e3..1e5, Lambda 2..10 1/s): its stiffer
    robots need more squarings than Gamma = 1e4 (up to those of "scalar 1e5"), which is physics, not
    overhead.
    """
    model = robots.load("ur5")
    rng = np.random.default_rng(0)
    q0 = model.q_default + 0.1 * rng.standard_normal((size, model.chain.n_dof))
    defaults = fc.SimulationParams()
    same = {
        "gamma": np.full(size, 1e4),
        "lambda_p": np.full(size, defaults.lambda_p),
        "lambda_o": np.full(size, defaults.lambda_o),
    }
    spread = {
        "gamma": np.geomspace(1e3, 1e5, size),
        "lambda_p": np.linspace(2.0, 10.0, size),
        "lambda_o": np.linspace(2.0, 10.0, size),
    }
    sims = {}
    for task in ("pose", "position"):
        sims[(task, "scalar")] = make_simulation(model, task, "fi", q0)
        sims[(task, "per-robot =")] = make_simulation(model, task, "fi", q0, **same)
        sims[(task, "per-robot spread")] = make_simulation(model, task, "fi", q0, **spread)
        sims[(task, "scalar 1e5")] = make_simulation(model, task, "fi", q0, gamma=1e5)
    t = interleaved_us({key: (lambda s=s: s.step(DT)) for key, s in sims.items()}, rounds, block, warm=True)
    return [(task, gains, us, size * 1e6 / us) for (task, gains), us in t.items()]


def construction_table(rounds: int, block: int) -> dict[str, float]:
    model = robots.load("ur5")
    params = fc.SimulationParams(task="pose")
    q0 = model.q_default
    return interleaved_us(
        {
            "Simulation(chain, params)": lambda: fc.Simulation(model.chain, params),
            "Simulation(chain, params, q0=q0)": lambda: fc.Simulation(model.chain, params, q0=q0),
            "SimulationParams(task='pose')": lambda: fc.SimulationParams(task="pose"),
        },
        rounds,
        block,
    )


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--rounds", type=int, default=41, help="interleaved blocks per candidate (median taken)")
    parser.add_argument("--quick", action="store_true", help="fewer repetitions (a smoke run)")
    args = parser.parse_args(argv)
    rounds, block = (3, 50) if args.quick else (args.rounds, 300)

    print("FI update + modified control (raw functions / FilteredInverse object) vs pinv / DLS control,")
    print("median us per step (dt = 1 ms)")
    head = f"{'K':<5} {'regime':<36} {'g*dt*|K|F^2':>11} {'FI raw':>7} {'FI obj':>7} {'pinv':>7} {'DLS':>7}"
    print(head + f" {'raw/pinv':>8} {'obj/pinv':>8} {'obj/raw':>7}")
    for name, label, stiffness, raw, obj, pinv, dls in law_table(rounds, block):
        print(
            f"{name:<5} {label:<36} {stiffness:>11.3g} {raw:>7.1f} {obj:>7.1f} {pinv:>7.1f} {dls:>7.1f}"
            f" {raw / pinv:>8.2f} {obj / pinv:>8.2f} {obj / raw:>7.2f}"
        )
    print()
    for label, us in integrate_table(rounds, block).items():
        print(f"{label:<50} {us:>7.1f} us")

    print()
    print("One closed-loop step (Simulation.step), FI gamma = 1e4 (exact integrator), circular reference")
    print(f"{'robot':<7} {'task':<9} {'method':<7} {'us/step':>8} {'steps/s':>9} {'x FI':>6}")
    rows = step_table(rounds, block)
    fi_time = {(r, task): us for r, task, method, us in rows if method == "fi"}
    for robot, task, method, us in rows:
        print(f"{robot:<7} {task:<9} {method:<7} {us:>8.1f} {1e6 / us:>9,.0f} {us / fi_time[(robot, task)]:>6.2f}")

    print()
    print("Batch of 1,000 UR5s, FI, one Simulation.step for all: gamma = 1e4 as a scalar or as a (1000,) array")
    print("(per-robot =), a gain sweep over the batch (per-robot spread: gamma 1e3..1e5), and gamma = 1e5")
    print(f"{'task':<9} {'gains':<17} {'us/step':>9} {'robot-steps/s':>14} {'x scalar':>9}")
    batch = batch_table(rounds, max(3, block // 60))
    scalar = {task: us for task, gains, us, _ in batch if gains == "scalar"}
    for task, gains, us, rate in batch:
        print(f"{task:<9} {gains:<17} {us:>9.1f} {rate:>14,.0f} {us / scalar[task]:>9.2f}")

    print()
    print("Construction for an existing chain (UR5)")
    for label, us in construction_table(rounds, block).items():
        print(f"{label:<50} {us:>7.1f} us")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
