"""fi-demo's ``fi_core.solve_ik`` measured against its peers' IK solvers, in one run on this machine.

Run: ``python benchmarks/ik.py`` (several minutes; ``--quick``: a smoke run with a few targets). The peers
(RTB ``ik_LM``, pink, a hand-written Pinocchio + NumPy DLS loop) are the optional ``bench`` extra
(``pip install -e ".[bench]"``); a missing one is printed as such and fi-demo's rows run anyway
(``--no-peers`` skips them on purpose).

For the UR5, the Panda and the Puma 560, from ``q_default``, to max(‖e_p‖ m, angle rad) ≤ 1e-6:

* reachable: the FK of configurations uniform within the joint limits (clipped to ±π), seeded;
* near-singular: the same, moved along one joint at a time to a configuration where σ_min(J) < 1e-3;
* unreachable: positions beyond the chain's provable reach (``fi_core.ik_problem.reach_bound``, 1.05 to
  1.5 times it from the first joint's origin), random orientations.

Each target is solved by every solver in turn (A B C per target), so a burst of load hits them alike, and
times are CPU time of this process (``time.process_time``): on a shared machine the wall clock mostly
measures the other processes.
Success is recomputed with fi-demo's FK for every solver (and a solver's own claim of success on a target
it did not reach is counted as dishonest). "Honest" on the unreachable set: the solver did not claim
success. "max |q - q0|" is the largest joint displacement from the start to a returned solution. Then the
batched call: all reachable targets in one ``solve_ik`` call against the single calls' total.

BLAS runs with one thread (set below, before NumPy loads), as in ``core_benchmark.py``.
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("MKL_NUM_THREADS", "1")

import argparse  # after the thread settings on purpose
import math
import statistics
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

if __package__ in (None, ""):  # run as a script: make the repository root importable
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import fi_core as fc
import robots
from benchmarks import peer_models as pm
from benchmarks.peers import markdown
from fi_core.ik_problem import reach_bound

TOL = 1e-6  # m and rad
ROBOTS = ("ur5", "panda", "puma560")
SINGULAR_SIGMA = 1e-3  # σ_min(J) below which a target configuration counts as near-singular
PEERS = {"RTB ik_LM": ("roboticstoolbox",), "pink": ("pinocchio", "pink", "daqp"), "Pinocchio DLS": ("pinocchio",)}
"""Peer solver -> the modules it needs."""
DLS_DAMPING = 1e-4  # λ², the hand-written Pinocchio loop's constant damping
DLS_ITERATIONS = 200


# ---------------------------------------------------------------------- targets
def random_configurations(robot: robots.RobotModel, count: int, rng: np.random.Generator) -> np.ndarray:
    """(count, n) uniform within the joint limits, clipped to ±π."""
    lower, upper = np.maximum(robot.lower, -np.pi), np.minimum(robot.upper, np.pi)
    return rng.uniform(lower, upper, (count, robot.n_dof))


def sigma_min(robot: robots.RobotModel, Q: np.ndarray) -> np.ndarray:
    """(...) smallest singular value of the ee Jacobian at each configuration."""
    return np.linalg.svd(robot.jacobian(Q), compute_uv=False)[..., -1]


def near_singular_configurations(robot: robots.RobotModel, count: int, rng: np.random.Generator) -> np.ndarray:
    """(count, n) configurations with σ_min < SINGULAR_SIGMA: coordinate descent of σ_min from random ones.

    Each sweep moves one joint at a time to the minimum of σ_min on a grid over its range, then refines on a
    finer grid around it (the singular set of a 6 x 6 Jacobian has codimension 1, of a 6 x 7 one 2).
    """
    lower, upper = np.maximum(robot.lower, -np.pi), np.minimum(robot.upper, np.pi)
    found = []
    while len(found) < count:
        q = random_configurations(robot, 1, rng)[0]
        for _ in range(4):
            for j in rng.permutation(robot.n_dof):
                grid = np.linspace(lower[j], upper[j], 121)
                for _ in range(3):  # grid, then twice finer around its minimum
                    Q = np.repeat(q[None], len(grid), axis=0)
                    Q[:, j] = grid
                    best = int(np.argmin(sigma_min(robot, Q)))
                    q = Q[best]
                    step = grid[1] - grid[0]
                    grid = np.clip(np.linspace(q[j] - step, q[j] + step, 41), lower[j], upper[j])
            if sigma_min(robot, q) < SINGULAR_SIGMA:
                found.append(q)
                break
    return np.array(found)


def unreachable_targets(robot: robots.RobotModel, count: int, rng: np.random.Generator) -> np.ndarray:
    """(count, 4, 4) poses whose positions lie beyond the chain's provable reach, random orientations."""
    kinematics = fc.PointKinematics(robot.chain, len(robot.chain.link_names) - 1, np.zeros(3))
    shoulder = robot.chain.forward(np.zeros(robot.n_dof)).T_world_joint[0, :3, 3]
    reach = reach_bound(kinematics)
    T = np.tile(np.eye(4), (count, 1, 1))
    for T_i in T:
        direction = rng.standard_normal(3)
        T_i[:3, 3] = shoulder + direction / np.linalg.norm(direction) * reach * rng.uniform(1.05, 1.5)
        T_i[:3, :3] = fc.quaternion.as_matrix(fc.quaternion.normalize(rng.standard_normal(4)))
    return T


@dataclass
class Targets:
    """One robot's three target sets, (count, 4, 4) each."""

    reachable: np.ndarray
    singular: np.ndarray
    unreachable: np.ndarray


def make_targets(robot: robots.RobotModel, counts: tuple[int, int, int], seed: int = 0) -> Targets:
    rng = np.random.default_rng(seed)
    reachable = robot.fk(random_configurations(robot, counts[0], rng))
    singular = robot.fk(near_singular_configurations(robot, counts[1], rng))
    return Targets(reachable, singular, unreachable_targets(robot, counts[2], rng))


# ---------------------------------------------------------------------- solvers
# Each solver maps a (4, 4) target to a pm.IkResult; run_all times the call (CPU seconds).
def fi_demo_solver(robot: robots.RobotModel, method: str) -> Callable[[np.ndarray], pm.IkResult]:
    def solve(T: np.ndarray) -> pm.IkResult:
        result = fc.solve_ik(robot.chain, T, robot.q_default, method=method, tol=TOL)
        return pm.IkResult(result.q, int(result.iterations), bool(result.success), str(result.reason))

    return solve


def rtb_solver(robot: robots.RobotModel, kin: pm.RtbKinematics) -> Callable[[np.ndarray], pm.IkResult]:
    def solve(T: np.ndarray) -> pm.IkResult:
        return pm.rtb_ik(kin, robot, T, TOL)

    return solve


def pink_solver(robot, pink, pin, kin: pm.PinocchioKinematics) -> Callable[[np.ndarray], pm.IkResult]:
    def solve(T: np.ndarray) -> pm.IkResult:
        def error(T_now: np.ndarray) -> float:
            return pm.pose_error(T, T_now[:3, 3], T_now[:3, :3])

        return pm.pink_ik(pink, pin, kin, robot, T, error, TOL)

    return solve


def pinocchio_dls_solver(robot: robots.RobotModel, pin, kin: pm.PinocchioKinematics) -> Callable:
    """The hand-written loop: Pinocchio FK + Jacobian, log3 error, constant-damping DLS, 1 rad step cap."""

    def solve(T: np.ndarray) -> pm.IkResult:
        R_t, p_t = T[:3, :3], T[:3, 3]
        q = np.array(robot.q_default, dtype=float)
        converged = False
        updates = 0
        for _ in range(DLS_ITERATIONS):
            J = pin.computeFrameJacobian(kin.model, kin.data, q, kin.frame, pin.LOCAL_WORLD_ALIGNED)
            M = kin.data.oMf[kin.frame]
            e = np.concatenate((p_t - M.translation, pin.log3(R_t @ M.rotation.T)))
            if max(np.linalg.norm(e[:3]), np.linalg.norm(e[3:])) <= TOL:
                converged = True
                break
            dq = J.T @ np.linalg.solve(J @ J.T + DLS_DAMPING * np.eye(6), e)
            largest = np.abs(dq).max()
            q = q + (dq if largest <= 1.0 else dq / largest)
            updates += 1
        return pm.IkResult(q, updates, converged)

    return solve


def load_solvers(robot: robots.RobotModel, use_peers: bool) -> tuple[dict[str, Callable], dict[str, str]]:
    """Every usable solver for the robot, and why each peer is missing."""
    solvers = {f"fi-demo {m}": fi_demo_solver(robot, m) for m in ("fi", "dls", "pinv")}
    missing: dict[str, str] = {}
    modules: dict[str, object] = {}
    for name, needs in PEERS.items():
        if not use_peers:
            missing[name] = "skipped (--no-peers)"
            continue
        for module in needs:
            if module not in modules:
                mod, reason = pm.try_import(module)
                modules[module] = mod if mod is not None else reason
            if isinstance(modules[module], str):
                missing[name] = f"{module} {modules[module]}"
                break
    try:
        if "RTB ik_LM" not in missing:
            solvers["RTB ik_LM"] = rtb_solver(robot, pm.RtbKinematics(modules["roboticstoolbox"], robot))
        if "pink" not in missing or "Pinocchio DLS" not in missing:
            kin = pm.PinocchioKinematics(modules["pinocchio"], robot)
            if "pink" not in missing:
                solvers["pink"] = pink_solver(robot, modules["pink"], modules["pinocchio"], kin)
            if "Pinocchio DLS" not in missing:
                solvers["Pinocchio DLS"] = pinocchio_dls_solver(robot, modules["pinocchio"], kin)
    except Exception as err:  # a peer that cannot load the robot loses its rows; fi-demo's go on
        missing["peers"] = f"failed to load {robot.name}: {type(err).__name__}: {err}".splitlines()[0]
    return solvers, missing


# ---------------------------------------------------------------------- measuring
@dataclass
class Tally:
    """One solver's outcomes on one robot."""

    seconds: list[float] = field(default_factory=list)
    reached: dict[str, list[bool]] = field(default_factory=lambda: {"reachable": [], "singular": [], "unreachable": []})
    claimed: dict[str, list[bool]] = field(default_factory=lambda: {"reachable": [], "singular": [], "unreachable": []})
    reasons: list[str] = field(default_factory=list)
    """fi-demo's reasons on the unreachable set."""
    displacement: float = 0.0


def run_robot(robot: robots.RobotModel, targets: Targets, solvers: dict[str, Callable]) -> dict[str, Tally]:
    """Every solver on every target, solvers in turn per target."""
    tallies = {name: Tally() for name in solvers}
    for kind in ("reachable", "singular", "unreachable"):
        for T in getattr(targets, kind):
            for name, solve in solvers.items():
                t0 = time.process_time()
                try:
                    out = solve(T)
                    seconds = time.process_time() - t0
                except Exception:  # a peer that raises (pink's NoSolutionFound) failed this target; ours must not
                    if name.startswith("fi-demo"):
                        raise
                    out, seconds = pm.IkResult(np.array(robot.q_default), 0, False), math.nan
                T_q = robot.fk(out.q)
                reached = pm.pose_error(T, T_q[:3, 3], T_q[:3, :3]) <= TOL
                tally = tallies[name]
                tally.reached[kind].append(reached)
                tally.claimed[kind].append(out.converged)
                if kind == "reachable" and seconds == seconds:  # NaN: it raised
                    tally.seconds.append(seconds)
                if kind == "unreachable":
                    tally.reasons.append(out.note)
                if reached:
                    tally.displacement = max(tally.displacement, float(np.abs(out.q - robot.q_default).max()))
    return tallies


def percent(values: list[bool]) -> str:
    return f"{100.0 * np.mean(values):.1f} %" if values else "n/a"


def robot_rows(tallies: dict[str, Tally]) -> list[list[str]]:
    rows = []
    for name, t in tallies.items():
        dishonest = sum(
            c and not r for kind in t.claimed for c, r in zip(t.claimed[kind], t.reached[kind], strict=True)
        )
        honest = [not c for c in t.claimed["unreachable"]]
        reach = [r == fc.ik_result.OUT_OF_REACH for r in t.reasons] if name.startswith("fi-demo") else []
        rows.append(
            [
                name,
                percent(t.reached["reachable"]),
                percent(t.reached["singular"]),
                percent(honest),
                percent(reach) if reach else "",
                f"{statistics.median(t.seconds) * 1e6:.0f}",
                f"{np.percentile(t.seconds, 95) * 1e6:.0f}",
                f"{t.displacement:.2f}",
                str(dishonest),
            ]
        )
    return rows


HEADERS = [
    "solver",
    "reachable success",
    "near-singular success",
    "unreachable honest",
    '"out of reach"',
    "median µs",
    "p95 µs",
    "max |q - q0| rad",
    "false successes",
]


def batch_row(robot: robots.RobotModel, targets: np.ndarray, single_seconds: list[float]) -> list[str]:
    """All the reachable targets in one solve_ik call vs the single calls' total (from ``run_robot``)."""
    t0 = time.process_time()
    result = fc.solve_ik(robot.chain, targets, robot.q_default, tol=TOL)
    batch = time.process_time() - t0
    single = float(np.sum(single_seconds))
    return [
        robot.name,
        str(len(targets)),
        f"{100.0 * np.mean(result.success):.1f} %",
        f"{batch * 1e3:.0f}",
        f"{batch / len(targets) * 1e6:.0f}",
        f"{single / len(targets) * 1e6:.0f}",
        f"{single / batch:.1f}",
    ]


def goal_lines(results: dict[str, dict[str, Tally]], batch_ratios: dict[str, float]) -> list[str]:
    """The goals set for solve_ik (docs/ik.md), each met or not, from this run's numbers."""
    lines = []
    for name, tallies in results.items():
        fi = tallies["fi-demo fi"]
        rtb = tallies.get("RTB ik_LM")
        lines.append(f"{name}:")
        success = float(np.mean(fi.reached["reachable"]))
        everywhere = min(success, float(np.mean(fi.reached["singular"])))
        honest = float(np.mean([not c for c in fi.claimed["unreachable"]]))
        if rtb is not None:
            rtb_success = float(np.mean(rtb.reached["reachable"]))
            ratio = statistics.median(fi.seconds) / statistics.median(rtb.seconds)
            lines.append(
                f"  reachable success {100 * success:.1f} % vs RTB's {100 * rtb_success:.1f} %: "
                + ("met" if success >= rtb_success else "NOT met")
            )
            lines.append(
                f"  median single solve {ratio:.2f}x RTB's ik_LM (goal <= 1.5x): "
                + ("met" if ratio <= 1.5 else "NOT met")
            )
        else:
            lines.append("  RTB not run: the goals relative to it are not measured")
        lines.append(
            f"  >= 95 % on reachable and near-singular ({100 * everywhere:.1f} %): "
            + ("met" if everywhere >= 0.95 else "NOT met")
        )
        lines.append(
            f"  honest failures on unreachable {100 * honest:.1f} %: " + ("met" if honest == 1.0 else "NOT met")
        )
        ratio = batch_ratios[name]
        lines.append(
            f"  batched call {ratio:.1f}x faster per target (goal >= 10x): " + ("met" if ratio >= 10 else "NOT met")
        )
    return lines


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true", help="a smoke run: a few targets per set (noisy numbers)")
    parser.add_argument("--no-peers", action="store_true", help="fi-demo's rows only")
    parser.add_argument(
        "--counts", type=int, nargs=3, metavar=("REACHABLE", "SINGULAR", "UNREACHABLE"), help="targets per set"
    )
    args = parser.parse_args(argv)
    counts = tuple(args.counts) if args.counts else (12, 4, 4) if args.quick else (1000, 200, 200)
    start = time.perf_counter()
    print("\n".join(pm.machine_lines()))
    results, batch_ratios, batches = {}, {}, []
    for name in ROBOTS:
        robot = robots.load(name)
        targets = make_targets(robot, counts)
        solvers, missing = load_solvers(robot, not args.no_peers)
        for peer, why in missing.items():
            print(f"{name}: {peer} not run: {why}")
        tallies = run_robot(robot, targets, solvers)
        results[name] = tallies
        print(
            f"\n{name}: {len(targets.reachable)} reachable, {len(targets.singular)} near-singular (σ_min < "
            f"{SINGULAR_SIGMA:g}), {len(targets.unreachable)} unreachable targets; times on the reachable set"
        )
        print(markdown(HEADERS, robot_rows(tallies)))
        row = batch_row(robot, targets.reachable, tallies["fi-demo fi"].seconds)
        batch_ratios[name] = float(row[-1])
        batches.append(row)
    print("\nBatched: every reachable target in one solve_ik call (FI) vs one call per target")
    print(
        markdown(
            ["robot", "targets", "success", "batch ms", "µs per target", "single µs per target", "× faster"], batches
        )
    )
    print("\nGoals (this run):")
    print("\n".join(goal_lines(results, batch_ratios)))
    print(f"\n({time.perf_counter() - start:.0f} s)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
