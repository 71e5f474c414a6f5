"""fi-demo side by side with Pinocchio, MuJoCo, Robotics Toolbox, pink and mink, in one run on this machine.

Run: ``python benchmarks/peers.py`` (about 30 s; ``--quick``: a few seconds, noisy). The peers are the
optional ``bench`` extra (``pip install -e ".[bench]"``); a library that is missing or fails to import or
to load the robot becomes a row "not installed: reason" (or "failed to load: ...") and the others carry on.

Every library loads the same URDF (``robots.load("ur5")`` and ``"panda"``: example-robot-data, found
offline). First each library's end-effector pose and Jacobian are checked against ours at random
configurations (world-aligned, linear rows first, our joint order; pink and mink report body-frame
Jacobians, converted); a library that disagrees beyond 1e-12 gets no timings. Then, interleaved block by
block (A B C A B C ...) and reported as medians:

1. FK + Jacobian of the end effector;
2. one closed-loop step (circular reference, dt = 1 ms, the same v = r_dot + Lambda e for the hand-written
   loops, which are checked to follow fi-demo's own trajectory), pose and position tasks, UR5 and Panda;
3. a batch of 1,000 UR5s (fi-demo's batched Simulation against a Python loop over Pinocchio);
4. a full IK solve to a pose error of 1e-6 from the default configuration.

BLAS runs with one thread (set below, before NumPy loads), as in ``core_benchmark.py``.

Performance claims of the project live in benchmark scripts like this one, never in unit tests.
"""

from __future__ import annotations

import os

# One BLAS thread, set before NumPy loads (as core_benchmark.py does): the products here are tiny, and extra
# OpenBLAS threads only spin on a shared machine (about 3x slower for the batch). Pinocchio does not use BLAS.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("MKL_NUM_THREADS", "1")

import argparse  # after the thread settings on purpose
import statistics
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from functools import partial
from pathlib import Path

import numpy as np

if __package__ in (None, ""):  # run as a script: make the repository root importable
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import fi_core as fc
import robots
from benchmarks import peer_fi_demo as ours
from benchmarks import peer_models as pm

DT = 1e-3  # s, the closed-loop step
AGREEMENT_TOL = 1e-12  # largest pose / Jacobian deviation from ours before a library's timings are refused
TRAJECTORY_TOL = 1e-9  # rad: the hand-written loops compute the same v, so they follow fi-demo's q(t) to rounding
IK_TOL = 1e-6  # m and rad: max(position error, rotation angle) at which an IK solve has converged
ROBOTS = ("ur5", "panda")
QP_LIBRARIES = {"pink": ("Pinocchio", ("pink", "daqp")), "mink": ("MuJoCo", ("mink", "daqp"))}
"""The QP-based peers: the kinematics library each one runs on, and the modules it needs."""


# ---------------------------------------------------------------------- shared helpers
def interleaved_medians(
    cases: dict[str, Callable[[], object]],
    repeats: int,
    block: int,
    clock: Callable[[], float] = time.perf_counter,
    failures: dict[str, str] | None = None,
) -> dict[str, float]:
    """Median per-call time of each case, µs, timing blocks in turn (A B C A B C ...).

    Interleaving makes a burst of load from another process hit every case alike, so the ratios
    between cases stay meaningful on a shared machine. A case that raises is dropped from the result
    and its reason recorded in ``failures`` (when given): a peer's error must not end the benchmark.
    """
    samples: dict[str, list[float]] = {name: [] for name in cases}
    live = dict(cases)
    for _ in range(repeats + 1):  # the first round is a warm-up (caches, lazy imports), not recorded
        for name, fn in list(live.items()):
            try:
                t0 = clock()
                for _ in range(block):
                    fn()
                elapsed = clock() - t0
            except Exception as err:  # any peer error: drop the case, keep the others
                del live[name]
                if failures is not None:
                    failures[name] = _failure(err, "failed")
                continue
            samples[name].append(elapsed / block * 1e6)
    return {name: statistics.median(samples[name][1:]) for name in live}


class PinocchioLoop:
    """The hand-written loop: Pinocchio FK + Jacobian, fi-demo's v, then NumPy pinv or fi_core's FI."""

    def __init__(self, kin: pm.PinocchioKinematics, spec: pm.LoopSpec, method: str, q0: np.ndarray | None = None):
        self.kin, self.spec, self.method = kin, spec, method
        self.q = np.array(spec.q0 if q0 is None else q0, dtype=float)
        self.theta = np.zeros((spec.robot.n_dof, 6 if spec.task == "pose" else 3))
        self.t = 0.0

    def step(self) -> None:
        kin = self.kin
        J = kin.pin.computeFrameJacobian(kin.model, kin.data, self.q, kin.frame, kin.pin.LOCAL_WORLD_ALIGNED)
        M = kin.data.oMf[kin.frame]
        K, v = ours.command(self.spec, self.t, M.translation, M.rotation, J)
        if self.method == "pinv":
            u = np.linalg.pinv(K).dot(v)
        else:
            self.theta, u = ours.fi_control(self.theta, K, v, self.spec.dt)
        self.q = self.q + self.spec.dt * u
        self.t += self.spec.dt


# ---------------------------------------------------------------------- the libraries
@dataclass
class Bench:
    """Each library's modules, its adapters per robot, and why a library has no numbers."""

    modules: dict[str, object] = field(default_factory=dict)
    """Import name -> module, for the peers that imported."""
    problems: dict[tuple[str, str], str] = field(default_factory=dict)
    """(library, robot) -> reason it is not timed ("not installed: ...", "refused: ...")."""
    kinematics: dict[tuple[str, str], object] = field(default_factory=dict)
    """(library, robot) -> FK + Jacobian adapter."""
    deviation: dict[tuple[str, str], float] = field(default_factory=dict)
    """(library, robot) -> max pose / Jacobian deviation from ours."""
    failures: dict[str, str] = field(default_factory=dict)
    """"measurement: case" -> why a case raised while being timed (it then has no number)."""

    def timed(self, what: str, cases: dict, repeats: int, block: int) -> dict:
        """:func:`interleaved_medians`, with failing cases recorded under ``what``."""
        failures: dict = {}
        times = interleaved_medians(cases, repeats, block, failures=failures)
        self.failures.update({f"{what}: {key}": reason for key, reason in failures.items()})
        return times

    def ok(self, library: str, robot: str) -> bool:
        return (library, robot) not in self.problems

    def status(self, library: str, robot: str) -> str:
        return self.problems.get((library, robot), "")


KINEMATICS = {  # library -> (import name, adapter)
    "Pinocchio": ("pinocchio", pm.PinocchioKinematics),
    "MuJoCo": ("mujoco", pm.MujocoKinematics),
    "RTB": ("roboticstoolbox", pm.RtbKinematics),
}


def load_bench(models: dict[str, robots.RobotModel]) -> Bench:
    """Import every peer and load every robot into it; failures become reasons, never exceptions."""
    bench = Bench()
    for module in pm.DISTRIBUTIONS:
        mod, reason = pm.try_import(module)
        if mod is None:
            bench.problems.update({(module, name): reason for name in models})
        else:
            bench.modules[module] = mod
    for name, robot in models.items():
        for library, (module, adapter) in KINEMATICS.items():
            if module not in bench.modules:
                bench.problems[(library, name)] = bench.status(module, name)
                continue
            try:
                bench.kinematics[(library, name)] = adapter(bench.modules[module], robot)
            except Exception as err:  # any peer failure is a row of the table, not the end of the run
                bench.problems[(library, name)] = _failure(err)
        for library, (base, needs) in QP_LIBRARIES.items():
            missing = [bench.status(m, name) for m in needs if not bench.ok(m, name)]
            if missing:
                bench.problems[(library, name)] = missing[0]
            elif not bench.ok(base, name):
                bench.problems[(library, name)] = f"needs {base}: {bench.status(base, name)}"
    return bench


def random_configurations(robot: robots.RobotModel, count: int, seed: int = 0) -> np.ndarray:
    """(count, n) configurations uniform within the joint limits (clipped to [-pi, pi]), plus q_default."""
    rng = np.random.default_rng(seed)
    lower, upper = np.maximum(robot.lower, -np.pi), np.minimum(robot.upper, np.pi)
    return np.vstack((robot.q_default, rng.uniform(lower, upper, (count, robot.n_dof))))


def check_agreement(bench: Bench, models: dict[str, robots.RobotModel], count: int) -> None:
    """Compare every library's ee pose and Jacobian with ours; refuse the ones beyond ``AGREEMENT_TOL``."""
    for name, robot in models.items():
        reference = ours.Kinematics(robot)
        for q in random_configurations(robot, count):
            reference.compute(q)
            T0, J0 = reference.pose_jacobian()
            for (library, robot_name), kin in bench.kinematics.items():
                if robot_name == name and bench.ok(library, name):
                    _compare(
                        bench, library, name, lambda kin=kin, q=q: (kin.compute(q), kin.pose_jacobian())[1], T0, J0
                    )
            spec = pm.LoopSpec(robot, "pose", fc.StaticPose(T0[:3, 3]), q)
            for library, loop in _qp_loops(bench, name, spec).items():  # body-frame Jacobians
                _compare(bench, library, name, loop.pose_jacobian_local, T0, pm.world_to_local(T0, J0))
        for (library, robot_name), deviation in bench.deviation.items():
            if robot_name == name and deviation > AGREEMENT_TOL and bench.ok(library, name):
                bench.problems[(library, name)] = f"refused: pose/Jacobian differ from ours by {deviation:.1e}"
        for library, (base, _) in QP_LIBRARIES.items():
            if bench.ok(library, name) and not bench.ok(base, name):
                bench.problems[(library, name)] = f"refused: its {base} model ({bench.status(base, name)})"


def _compare(bench: Bench, library: str, robot: str, get: Callable, T0: np.ndarray, J0: np.ndarray) -> None:
    """Record the deviation of ``get() -> (T, J)`` from ``(T0, J0)`` (or why it failed)."""
    try:
        T, J = get()
        # np.maximum propagates NaN (the built-in max would drop it); NaN then fails the check as inf.
        deviation = float(np.maximum(np.abs(T - T0).max(), np.abs(J - J0).max()))
        if not np.isfinite(deviation):
            deviation = np.inf
    except Exception as err:  # a peer that cannot even compute loses its row; the run goes on
        bench.problems[(library, robot)] = _failure(err, "failed")
        return
    key = (library, robot)
    bench.deviation[key] = max(bench.deviation.get(key, 0.0), deviation)


def _failure(err: Exception, what: str = "failed to load") -> str:
    return f"{what}: {type(err).__name__}: {err}".splitlines()[0]


def _qp_loops(bench: Bench, robot: str, spec: pm.LoopSpec) -> dict[str, object]:
    """pink's and mink's one-step loops for ``spec`` (those whose libraries are usable)."""
    builders = {
        "pink": lambda: pm.PinkLoop(
            bench.modules["pink"], bench.modules["pinocchio"], bench.kinematics[("Pinocchio", robot)], spec
        ),
        "mink": lambda: pm.MinkLoop(bench.modules["mink"], bench.kinematics[("MuJoCo", robot)], spec),
    }
    loops = {}
    for library, build in builders.items():
        if bench.ok(library, robot):
            try:
                loops[library] = build()
            except Exception as err:  # a peer that cannot build its loop loses its row; the run goes on
                bench.problems[(library, robot)] = _failure(err)
    return loops


# ---------------------------------------------------------------------- the measurements
def _time_cells(times: dict[str, float], key: str, reference: str, status: str) -> list[str]:
    """``[µs, × reference]`` of one case, or the short reason it has no numbers."""
    if key not in times:
        return [status.split(":")[0] or "failed", ""]
    return [f"{times[key]:.1f}", f"{times[key] / times[reference]:.2f}"]


def fk_rows(bench: Bench, models: dict[str, robots.RobotModel], repeats: int, block: int) -> list[list[str]]:
    """FK + Jacobian of the ee, µs and × fi-demo, per robot."""
    rows = {library: [library] for library in ("fi-demo", *KINEMATICS)}
    for name, robot in models.items():
        q = random_configurations(robot, 1, seed=1)[1]
        cases = {"fi-demo": partial(ours.Kinematics(robot).compute, q)}
        for library in KINEMATICS:
            if bench.ok(library, name):
                cases[library] = partial(bench.kinematics[(library, name)].compute, q)
        times = bench.timed(f"FK + Jacobian {name}", cases, repeats, block)
        for library, row in rows.items():
            row += _time_cells(times, library, "fi-demo", bench.status(library, name))
    return list(rows.values())


def circle_spec(robot: robots.RobotModel, task: str) -> pm.LoopSpec:
    """A 5 cm circle (period 4 s) through the ee's default position, at its default orientation."""
    T0 = robot.fk(robot.q_default)
    radius, start = 0.05, np.array([0.0, 1.0, 0.0])
    circle = fc.Circle(
        center=T0[:3, 3] - radius * start,
        radius=radius,
        period=4.0,
        normal=[1.0, 0.0, 0.0],
        start_direction=start,
        quat=fc.quaternion.from_matrix(T0[:3, :3]),
    )
    return pm.LoopSpec(robot, task, circle, np.array(robot.q_default), dt=DT)


STEP_ROWS = {  # key -> (label, library whose status applies)
    "fi": ("fi-demo `Simulation.step`, FI, γ = 1e4", "fi-demo"),
    "pinv": ("fi-demo `Simulation.step`, pinv", "fi-demo"),
    "dls": ("fi-demo `Simulation.step`, DLS", "fi-demo"),
    "pin-pinv": ("hand-written: Pinocchio FK + Jacobian, NumPy pinv", "Pinocchio"),
    "pin-fi": ("Pinocchio kinematics + fi_core `integrate_theta` + `modified_control`", "Pinocchio"),
    "pink": ("pink (daqp), one `solve_ik` step", "pink"),
    "mink": ("mink (daqp), one `solve_ik` step", "mink"),
}


def step_cases(bench: Bench, name: str, spec: pm.LoopSpec) -> dict[str, Callable[[], object]]:
    """One closed-loop step of every usable row of ``STEP_ROWS``, each on its own fresh state."""
    cases: dict[str, Callable[[], object]] = {}
    for method in ("fi", "pinv", "dls"):
        cases[method] = partial(ours.simulation(spec, method).step, spec.dt)
    if bench.ok("Pinocchio", name):
        kin = bench.kinematics[("Pinocchio", name)]
        cases["pin-pinv"] = PinocchioLoop(kin, spec, "pinv").step
        cases["pin-fi"] = PinocchioLoop(kin, spec, "fi").step
    for library, loop in _qp_loops(bench, name, spec).items():
        cases[library] = loop.step
    return cases


def trajectory_deviation(bench: Bench, name: str, spec: pm.LoopSpec, steps: int) -> dict[str, float]:
    """Max |q| difference between fi-demo and the hand-written Pinocchio loop after ``steps`` steps."""
    if not bench.ok("Pinocchio", name):
        return {}
    deviation = {}
    for method in ("pinv", "fi"):
        sim, loop = ours.simulation(spec, method), PinocchioLoop(bench.kinematics[("Pinocchio", name)], spec, method)
        for _ in range(steps):
            sim.step(spec.dt)
            loop.step()
        deviation[method] = float(np.abs(sim.q - loop.q).max())
    return deviation


def step_rows(bench: Bench, models: dict[str, robots.RobotModel], repeats: int, block: int):
    """One closed-loop step, µs and × fi-demo FI, for each robot and task; plus the trajectory checks."""
    rows = {key: [label] for key, (label, _) in STEP_ROWS.items()}
    headers, checks = ["one closed-loop step"], []
    for name, robot in models.items():
        for task in ("pose", "position"):
            spec = circle_spec(robot, task)
            headers += [f"{name} {task} µs", "× fi-demo"]
            deviation = trajectory_deviation(bench, name, spec, steps=300)
            checks += [
                f"{name} {task} {method} {dev:.0e} rad" + ("" if dev <= TRAJECTORY_TOL else " (DIFFERENT v?)")
                for method, dev in deviation.items()
            ]
            times = bench.timed(f"step {name} {task}", step_cases(bench, name, spec), repeats, block)
            for key, (_, library) in STEP_ROWS.items():
                rows[key] += _time_cells(times, key, "fi", bench.status(library, name))
    return headers, list(rows.values()), checks


def batch_rows(bench: Bench, robot: robots.RobotModel, size: int, repeats: int) -> list[list[str]]:
    """A batch of ``size`` UR5s, robot-steps/s: fi-demo's batched Simulation vs a Python loop over Pinocchio."""
    rng = np.random.default_rng(2)
    q0 = robot.q_default + 0.01 * rng.standard_normal((size, robot.n_dof))
    cases, tasks = {}, ("pose", "position")
    for task in tasks:
        spec = circle_spec(robot, task)
        cases[("fi-demo", task)] = partial(ours.simulation(spec, "fi", q0).step, DT)
        if bench.ok("Pinocchio", robot.name):
            kin = bench.kinematics[("Pinocchio", robot.name)]
            loops = [PinocchioLoop(kin, spec, "pinv", q) for q in q0]
            cases[("Pinocchio", task)] = lambda loops=loops: [loop.step() for loop in loops]
    times = bench.timed("batch", cases, repeats, 1)
    labels = {
        "fi-demo": f"fi-demo batched `Simulation` ({size}, n), FI, γ = 1e4",
        "Pinocchio": "Python loop over Pinocchio FK + Jacobian + NumPy pinv",
    }
    rows = []
    for library, label in labels.items():
        row = [label]
        for task in tasks:
            t = times.get((library, task))
            row.append(f"{size * 1e6 / t:,.0f}" if t else bench.status(library, robot.name).split(":")[0])
        rows.append(row)
    return rows


def ik_solvers(bench: Bench, robot: robots.RobotModel, T_target: np.ndarray) -> dict[str, Callable[[], pm.IkResult]]:
    """Every usable full-IK solver for one target, each from ``q_default``."""

    def error(T: np.ndarray) -> float:
        return pm.pose_error(T_target, T[:3, 3], T[:3, :3])

    solvers = {
        "fi-demo FI": lambda: ours.ik_solve(robot, T_target, "fi", IK_TOL),
        "fi-demo pinv": lambda: ours.ik_solve(robot, T_target, "pinv", IK_TOL),
    }
    if bench.ok("RTB", robot.name):
        rtb_kin = bench.kinematics[("RTB", robot.name)]
        solvers["RTB ik_LM"] = lambda: pm.rtb_ik(rtb_kin, robot, T_target, IK_TOL)
    if bench.ok("pink", robot.name):
        pink, pin, kin = bench.modules["pink"], bench.modules["pinocchio"], bench.kinematics[("Pinocchio", robot.name)]
        solvers["pink"] = lambda: pm.pink_ik(pink, pin, kin, robot, T_target, error, IK_TOL)
    return solvers


IK_LABELS = {
    "fi-demo FI": f"fi-demo FI, Λ = {ours.IK_LAMBDA_P:g}/{ours.IK_LAMBDA_O:g}, γ = {ours.IK_GAMMA:g}, "
    f"dt = {ours.IK_DT * 1e3:g} ms",
    "fi-demo pinv": "fi-demo pinv, same gains (Newton-Raphson)",
    "RTB ik_LM": "RTB `ik_LM` (compiled LM, Chan)",
    "pink": "pink, gain 1, dt = 1 s, iterated",
}


def ik_rows(bench: Bench, models: dict[str, robots.RobotModel], repeats: int):
    """Full IK to ``IK_TOL`` from q_default to the pose at a nearby random configuration, per robot."""
    rows = {key: [label] for key, label in IK_LABELS.items()}
    headers = ["full IK solve to 1e-6"]
    for name, robot in models.items():
        rng = np.random.default_rng(3)
        q_target = np.clip(robot.q_default + rng.uniform(-0.4, 0.4, robot.n_dof), robot.lower, robot.upper)
        T_target = robot.fk(q_target)
        solvers = ik_solvers(bench, robot, T_target)
        times = bench.timed(f"IK {name}", solvers, repeats, 1)
        headers += [f"{name} iterations", f"{name} µs", f"{name} error"]
        for key, row in rows.items():
            if key not in times:
                status = "failed" if key in solvers else bench.status(key.split()[0], name)
                row += [status.split(":")[0] or "n/a", "", ""]
                continue
            result = solvers[key]()
            T = robot.fk(result.q)
            err = pm.pose_error(T_target, T[:3, 3], T[:3, :3])
            flag = "" if result.converged and err <= IK_TOL else " (not converged)"
            note = f" ({result.note})" if result.note else ""
            row += [f"{result.iterations}{note}", f"{times[key]:.0f}", f"{err:.1e}{flag}"]
    return headers, list(rows.values())


# ---------------------------------------------------------------------- printing
def markdown(headers: list[str], rows: list[list[str]]) -> str:
    """A markdown table, padded so that it also reads as plain text (text columns left, numbers right)."""
    widths = [max(len(str(r[i])) for r in [headers, *rows]) for i in range(len(headers))]
    left = [i == 0 or "status" in h for i, h in enumerate(headers)]

    def line(cells):
        padded = [str(c).ljust(w) if lf else str(c).rjust(w) for c, w, lf in zip(cells, widths, left, strict=True)]
        return "| " + " | ".join(padded) + " |"

    rule = (
        "|" + "|".join("-" * (w + 2) if lf else "-" * (w + 1) + ":" for w, lf in zip(widths, left, strict=True)) + "|"
    )
    return "\n".join([line(headers), rule, *(line(r) for r in rows)])


PEERS_NOTE = """\
What the peers do that we do not:
- pink and mink solve each step as a QP (here with daqp): joint position limits are inequalities by default
  (pink also adds the URDF's velocity limits; mink has VelocityLimit and CollisionAvoidanceLimit on MuJoCo
  geoms), several weighted tasks at once (posture, CoM, relative frames, ...), equality-constrained tasks
  (mink) and control barrier functions (pink: position, spherical, self-collision), floating bases.
- RTB's `ik_LM` (compiled) rejects solutions outside the joint limits (`joint_limits=True`) and restarts
  from random configurations (`slimit` searches); it weights Cartesian axes with `mask` and offers three
  damping schemes; its Python `ikine_*` solvers add null-space joint-limit avoidance and manipulability
  maximisation (`kq`, `km`).
- Pinocchio and MuJoCo are full rigid-body libraries: trees, floating bases, dynamics (RNEA, ABA, CRBA)
  and their derivatives, collision geometry; MuJoCo simulates contact physics.
- fi-demo controls one point of a serial chain; joint position limits are opt-in and soft (one more
  augmented row, eqs. 23-25, plus an optional clamp), not QP inequalities; its batch runs many robots of one
  chain under one reference."""


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true", help="a short smoke run (noisy numbers)")
    args = parser.parse_args(argv)
    repeats, block, batch_repeats, ik_repeats, configs = (3, 20, 2, 3, 3) if args.quick else (31, 300, 11, 31, 8)
    start = time.perf_counter()
    models = {name: robots.load(name) for name in ROBOTS}
    bench = load_bench(models)
    check_agreement(bench, models, configs)

    print("\n".join(pm.machine_lines()))
    print(f"\nAgreement with fi-demo's ee pose and Jacobian over {configs + 1} configurations (max |difference|)")
    libraries = ("Pinocchio", "MuJoCo", "RTB", "pink", "mink")
    agreement = []
    for library in libraries:
        row = [library]
        for name in models:
            dev = bench.deviation.get((library, name))
            row += ["" if dev is None else f"{dev:.1e}", bench.status(library, name) or "ok"]
        agreement.append(row)
    print(markdown(["library", *(h for name in models for h in (f"{name} deviation", f"{name} status"))], agreement))

    print("\nFK + Jacobian of the ee, median µs (MuJoCo: mj_kinematics + mj_comPos + mj_jacBody; RTB: ETS)")
    headers = ["FK + Jacobian", *(h for name in models for h in (f"{name} µs", "× fi-demo"))]
    print(markdown(headers, fk_rows(bench, models, repeats, 2 * block)))

    print(f"\nOne closed-loop step, median µs; circle r = 5 cm, period 4 s, dt = {DT * 1e3:g} ms, Λ = 5/s")
    headers, rows, checks = step_rows(bench, models, repeats, block)
    print(markdown(headers, rows))
    print(
        "Hand-written Pinocchio loops vs fi-demo, max |q| difference after 300 steps: "
        + ("; ".join(checks) or "not run")
    )
    print("pink and mink run their FrameTask at gain Λ dt (the same feedback, without our feed-forward r_dot).")

    print("\nBatch of 1,000 UR5s, robot-steps/s (median)")
    print(markdown(["batch of 1,000 UR5s", "pose", "position"], batch_rows(bench, models["ur5"], 1000, batch_repeats)))

    print(f"\nFull IK, pose error max(|e_p| m, angle rad) <= {IK_TOL:g}, from q_default; median µs per solve")
    headers, rows = ik_rows(bench, models, ik_repeats)
    print(markdown(headers, rows))

    if bench.failures:
        print("\nFailed while timed (no number): " + "; ".join(f"{k}: {v}" for k, v in bench.failures.items()))
    print("\n" + PEERS_NOTE)
    print(f"\n({time.perf_counter() - start:.0f} s)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
