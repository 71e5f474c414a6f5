"""``fi-demo reproduce [case1|case2|case3|case4|all] [--out DIR]``: the paper's section 6, headless.

For every run of the chosen cases (see :data:`app.paper.cases.CASES`) this simulates the closed loop, prints one
line of progress, and writes into DIR:

* ``<case>_<run>.csv``: the run sampled every ``csv_every`` steps (t, q, q_dot, reference, position,
  errors, manipulability w, ||q_dot||, f), with the units in the column names;
* ``<case>.png`` (and ``case3_paths.png``): figures in the spirit of the paper's Figs. 4, 6, 7-8 and 9;
* ``summary.json``: one record per run with the numbers ``docs/reproduction.md`` discusses.

A run whose joint speeds explode (the pseudo-inverse at a singularity) is never hidden: it is stopped
when the core refuses a non-finite step or when max |q_dot_i| exceeds :data:`SPEED_CAP`, and the summary
says so (``diverged``, ``stopped_at``); everything computed up to then is reported.
"""

from __future__ import annotations

import argparse
import contextlib
import csv
import json
import math
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

import fi_core as fc
from app.arg_parser import EXIT_USAGE, OneLineArgumentParser
from app.paper import cases as cases_mod
from app.paper.cases import TRANSIENT, CaseSetup, RunSpec

SPEED_CAP = 1e4
"""rad/s: a run is stopped (and flagged) once a joint speed exceeds this, long before inf/NaN."""

CSV_ROWS = 1000
"""Target number of rows per CSV (the run is subsampled to about this many)."""

TRANSITION_WINDOW = 1.0
"""Seconds after each return of the reference into the workspace that count for the transition error."""

DEFAULT_OUT = "fi-reproduction"


@dataclass
class RunResult:
    """One simulated run: every step's data (arrays over time, leading axis T) and its summary."""

    case: str
    spec: RunSpec
    setup: CaseSetup
    t: np.ndarray  # (T,) s
    q: np.ndarray  # (T, n) rad
    q_dot: np.ndarray  # (T, n) rad/s
    position: np.ndarray  # (T, 3) units
    reference: np.ndarray  # (T, 3) units
    position_error: np.ndarray  # (T, 3) units
    orientation_error: np.ndarray  # (T, 3) eq. (34)
    quat: np.ndarray  # (T, 4) end-effector orientation, wxyz
    manipulability: np.ndarray  # (T,) units^m
    f: np.ndarray  # (T,) obstacle objective
    margin: np.ndarray  # (T,) reference's distance inside the reachable shell (nan when not defined)
    elapsed: float  # wall-clock s
    diverged: bool = False
    stopped_at: float | None = None
    stop_reason: str = ""
    summary: dict = field(default_factory=dict)

    @property
    def error_norm(self) -> np.ndarray:
        return np.linalg.norm(self.position_error, axis=-1)

    @property
    def orientation_error_norm(self) -> np.ndarray:
        return np.linalg.norm(self.orientation_error, axis=-1)

    @property
    def joint_speed_norm(self) -> np.ndarray:
        return np.linalg.norm(self.q_dot, axis=-1)

    @property
    def label(self) -> str:
        return self.spec.label


def simulate(setup: CaseSetup, spec: RunSpec | None = None) -> RunResult:
    """Run ``setup`` for its duration and collect every step.

    Never raises on a blow-up: a non-finite step (``fc.NumericalError``) or a joint speed above
    :data:`SPEED_CAP` ends the run early with ``diverged = True``.
    """
    spec = spec or RunSpec(setup.params.method.upper(), setup.params.method)
    sim = setup.simulation()
    N, n = setup.n_steps, setup.chain.n_dof
    buf = {
        "t": np.empty(N),
        "q": np.empty((N, n)),
        "q_dot": np.empty((N, n)),
        "position": np.empty((N, 3)),
        "reference": np.empty((N, 3)),
        "position_error": np.empty((N, 3)),
        "orientation_error": np.empty((N, 3)),
        "quat": np.empty((N, 4)),
        "f": np.empty(N),
    }
    quat_ref = np.empty((N, 4))
    K = np.empty((N, *_task_shape(setup)))
    start = time.perf_counter()
    # A blow-up is caught (the core refuses non-finite steps) and reported; numpy's overflow warnings on
    # the way there would only repeat it.
    with np.errstate(over="ignore", invalid="ignore"):
        done, stopped_at, reason = _loop(sim, setup, buf, K, quat_ref)
    elapsed = time.perf_counter() - start
    arrays = {key: value[:done] for key, value in buf.items()}
    if setup.reach is None:
        arrays["margin"] = np.full(done, np.nan)
    else:
        arrays["margin"] = setup.reach.margins(arrays["reference"], quat_ref[:done])
    result = RunResult(
        case=setup.name,
        spec=spec,
        setup=setup,
        manipulability=fc.manipulability(K[:done]),
        elapsed=elapsed,
        diverged=stopped_at is not None,
        stopped_at=stopped_at,
        stop_reason=reason,
        **arrays,
    )
    result.summary = summarize(result)
    return result


def _loop(
    sim: fc.Simulation, setup: CaseSetup, buf: dict, K: np.ndarray, quat_ref: np.ndarray
) -> tuple[int, float | None, str]:
    """Step and record into ``buf``; returns (steps recorded, time it was stopped at or None, why)."""
    for k in range(len(K)):
        try:
            snap = sim.step(setup.dt)
        except fc.NumericalError as exc:
            return k, sim.t, str(exc)
        buf["t"][k], buf["q"][k], buf["q_dot"][k] = snap.t, snap.q, snap.q_dot
        buf["position"][k], buf["reference"][k], buf["quat"][k] = snap.position, snap.position_ref, snap.quat
        buf["position_error"][k], buf["orientation_error"][k] = snap.position_error, snap.orientation_error
        buf["f"][k], K[k], quat_ref[k] = snap.f, snap.K, snap.quat_ref
        peak = float(np.max(np.abs(snap.q_dot)))
        if peak > SPEED_CAP:
            return (
                k + 1,
                snap.t,
                (f"max |q_dot_i| = {peak:.3g} rad/s exceeded the cap {SPEED_CAP:g} rad/s at t = {snap.t:.3f} s"),
            )
    return len(K), None, ""


def _task_shape(setup: CaseSetup) -> tuple[int, int]:
    n_active = setup.chain.n_dof if setup.joint_mask is None else int(sum(setup.joint_mask))
    return setup.params.task_dim, n_active


# ---------------------------------------------------------------------------------------------- metrics
def _finite_max(x: np.ndarray) -> float | None:
    return float(np.max(x)) if x.size else None


def reentry_times(result: RunResult) -> list[float]:
    """Times at which the reference comes back into the reachable shell (margin crosses 0 upwards)."""
    m = result.margin
    if m.size < 2 or np.all(np.isnan(m)):
        return []
    inside = m >= 0.0
    idx = np.flatnonzero(~inside[:-1] & inside[1:]) + 1
    return [float(result.t[i]) for i in idx]


def exit_times(result: RunResult) -> list[float]:
    """Times at which the reference leaves the reachable shell."""
    m = result.margin
    if m.size < 2 or np.all(np.isnan(m)):
        return []
    inside = m >= 0.0
    idx = np.flatnonzero(inside[:-1] & ~inside[1:]) + 1
    return [float(result.t[i]) for i in idx]


def summarize(result: RunResult) -> dict:
    """The ``summary.json`` record of one run (every length in ``result.setup.units``)."""
    setup, prm = result.setup, result.setup.params
    after = result.t >= TRANSIENT
    err = result.error_norm
    err_after = err[after]
    params: dict[str, float | list] = {}
    if prm.method == "fi":
        params["gamma"] = _json_gain(prm.gamma)
    if prm.task == "pose":
        params["lambda_p"], params["lambda_o"] = prm.lambda_p, prm.lambda_o
    else:
        params["lambda"] = prm.lambda_p
    if prm.method == "dls":
        params["dls_delta"], params["dls_w0"] = prm.dls_delta, prm.dls_w0
    u = setup.units
    record: dict = {
        "case": setup.name,
        "run": result.spec.label,
        "key": result.spec.key,
        "method": prm.method,
        "params": params,
        "units": u,
        "param_units": _param_units(setup),
        "duration": setup.duration,
        "dt": setup.dt,
        "transient": TRANSIENT,
        "max_error": _finite_max(err_after),
        "rms_error": float(np.sqrt(np.mean(err_after**2))) if err_after.size else None,
        "max_joint_speed": _finite_max(np.abs(result.q_dot)),
        "max_joint_speed_after_transient": _finite_max(np.abs(result.q_dot[after])),
        "min_manipulability": float(np.min(result.manipulability)) if result.manipulability.size else None,
        "diverged": result.diverged,
        "stopped_at": result.stopped_at,
        "wall_time": round(result.elapsed, 3),
    }
    if result.diverged:
        record["stop_reason"] = result.stop_reason
    if setup.name == "case3":
        record["max_position_error"] = _finite_max(err_after)
        record["max_orientation_error"] = _finite_max(result.orientation_error_norm[after])
        record["rms_orientation_error"] = (
            float(np.sqrt(np.mean(result.orientation_error_norm[after] ** 2))) if err_after.size else None
        )
        record["lambda_p"], record["lambda_o"] = prm.lambda_p, prm.lambda_o
    if setup.name == "case2":
        back = reentry_times(result)
        per_return = []
        for t0 in back:
            window = (result.t >= t0) & (result.t <= t0 + TRANSITION_WINDOW)
            per_return.append(float(np.max(err[window])))
        record["reentry_times"] = back
        record["exit_times"] = exit_times(result)
        record["transition_errors"] = per_return
        record["transition_error"] = max(per_return) if per_return else None
        inside = result.margin >= 0.0
        outside = ~inside
        # How far the end-effector strays while the reference is out of reach (bounded?) versus how far
        # the reference itself is: the best any method can do there is the distance to the shell.
        record["max_error_outside"] = _finite_max(err[outside])
        record["max_reference_excess"] = _finite_max(-result.margin[outside])
    if setup.name == "case4" and setup.obstacle is not None:
        obstacle = setup.obstacle
        dist = fc.distance_to_center(obstacle, result.position)
        record["alpha_f"] = obstacle.alpha
        record["min_obstacle_distance"] = float(np.min(dist)) if dist.size else None
        record["max_f"] = _finite_max(result.f)
    return record


def _json_gain(gamma) -> float | list:
    g = np.asarray(gamma, dtype=float)
    return float(g) if g.ndim == 0 else g.tolist()


def _param_units(setup: CaseSetup) -> dict[str, str]:
    u = setup.units
    w_unit = f"{u}^{_position_rows(setup.params)}"  # DLS's w0 is compared with w: the same unit
    return {
        "gamma": f"1/(s {u}^2)",
        "lambda": "1/s",
        "dls_delta": f"{u}^2",
        "dls_w0": w_unit,
        "manipulability": w_unit,
    }


# ---------------------------------------------------------------------------------------------- output
def write_csv(result: RunResult, path: Path) -> None:
    """Write the run subsampled to about :data:`CSV_ROWS` rows; units are in the column names."""
    u = result.setup.units
    n = result.q.shape[1]
    every = max(1, math.ceil(len(result.t) / CSV_ROWS))
    idx = np.arange(0, len(result.t), every)
    if len(result.t) and idx[-1] != len(result.t) - 1:
        idx = np.append(idx, len(result.t) - 1)
    w_unit = f"{u}{_position_rows(result.setup.params)}"
    header = (
        ["t_s"]
        + [f"q{i + 1}_rad" for i in range(n)]
        + [f"qdot{i + 1}_rad_s" for i in range(n)]
        + [f"ref_{c}_{u}" for c in "xyz"]
        + [f"p_{c}_{u}" for c in "xyz"]
        + [f"e_{c}_{u}" for c in "xyz"]
        + [f"e_norm_{u}"]
    )
    cols = [
        result.t[idx, None],
        result.q[idx],
        result.q_dot[idx],
        result.reference[idx],
        result.position[idx],
        result.position_error[idx],
        result.error_norm[idx, None],
    ]
    if result.setup.params.task == "pose":
        header += [f"eo_{c}" for c in "xyz"] + ["eo_norm"]
        cols += [result.orientation_error[idx], result.orientation_error_norm[idx, None]]
    header += [f"w_{w_unit}", "qdot_norm_rad_s"]
    cols += [result.manipulability[idx, None], result.joint_speed_norm[idx, None]]
    if result.setup.obstacle is not None:
        header += ["f", f"obstacle_distance_{u}"]
        cols += [result.f[idx, None], fc.distance_to_center(result.setup.obstacle, result.position[idx])[:, None]]
    if result.setup.reach is not None:
        header += [f"reach_margin_{u}"]
        cols += [result.margin[idx, None]]
    table = np.hstack(cols) if len(idx) else np.zeros((0, len(header)))
    with path.open("w", newline="") as fh:
        writer = csv.writer(fh)
        writer.writerow(header)
        for row in table:
            writer.writerow([f"{x:.6g}" for x in row])


def run_case(name: str, units: str | None = None, quick: bool = False, log=print) -> list[RunResult]:
    """Simulate every run of one case, printing one progress line per run."""
    spec = cases_mod.CASES[name]
    results = []
    for run in spec.runs:
        overrides = _quick_overrides(name) if quick else {}
        setup = cases_mod.build_run(name, run, units, **overrides)
        result = simulate(setup, run)
        s = result.summary
        flag = f"  DIVERGED at t = {result.stopped_at:.3f} s" if result.diverged else ""
        log(
            f"{name} {run.label:<18} {len(result.t):>6} steps in {result.elapsed:5.2f} s  "
            f"max|e| = {_g(s['max_error'])} {setup.units}  max|q_dot_i| = {_g(s['max_joint_speed'])} rad/s"
            f"{flag}"
        )
        results.append(result)
    return results


def _quick_overrides(name: str) -> dict[str, float]:
    """Coarser and shorter runs for smoke tests (not the reproduction's numbers)."""
    setup = cases_mod.build(name)
    return {"dt": min(4 * setup.dt, 0.01), "duration": setup.duration}


def _g(x) -> str:
    return "n/a" if x is None else f"{x:.3g}"


def parse_args(argv: list[str]) -> argparse.Namespace:
    parser = OneLineArgumentParser(
        prog="fi-demo reproduce",
        description="Reproduce the case studies of section 6 of the FI paper headless: CSV data, PNG figures "
        "and summary.json.",
    )
    parser.add_argument("case", nargs="?", default="all", help="case1, case2, case3, case4 or all (default: all)")
    parser.add_argument(
        "--out",
        default=DEFAULT_OUT,
        help=f"output directory, created if missing, files in it overwritten (default: ./{DEFAULT_OUT})",
    )
    parser.add_argument(
        "--units",
        default=None,
        choices=cases_mod.UNITS,
        help="length unit (default: the paper's: cm for Cases I-III, m for Case IV)",
    )
    parser.add_argument("--quick", action="store_true", help="coarser step for a smoke test (not the paper's numbers)")
    parser.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    return parser.parse_args(argv)


class OutputDirError(fc.FiError, ValueError):
    """``--out`` cannot hold the results (empty, a file, under a file, not writable)."""

    def __init__(self, out: str, problem: str) -> None:
        self.out = out
        super().__init__(f"--out {out!r} {problem}")


def prepare_output_dir(text: str) -> Path:
    """Create the ``--out`` directory (and missing parents) and check a file can be written in it.

    Runs before any simulation, so a bad ``--out`` fails at once; on failure, the directories it created
    are removed again (nothing is left half-written).

    Raises:
        OutputDirError: ``text`` is empty, an existing non-directory, under a file, or not writable.
    """
    if not text.strip():
        raise OutputDirError(text, f"is empty: give a directory (default ./{DEFAULT_OUT})")
    out = Path(text).expanduser()
    created: list[Path] = []
    try:
        for directory in [*reversed(out.parents), out]:
            if directory.is_dir():
                continue
            if directory == out and (directory.exists() or directory.is_symlink()):
                raise OutputDirError(text, "exists and is not a directory")
            if directory.exists() or directory.is_symlink():
                raise OutputDirError(text, f"is under {str(directory)!r}, which is not a directory")
            directory.mkdir()
            created.append(directory)
        with tempfile.TemporaryFile(dir=out, prefix=".fi-write-check-") as probe:
            probe.write(b"ok")
    except OSError as exc:
        _remove(created)
        raise OutputDirError(text, f"cannot be written: {exc.strerror or exc}") from None
    except OutputDirError:
        _remove(created)
        raise
    return out


def _remove(directories: list[Path]) -> None:
    for directory in reversed(directories):
        with contextlib.suppress(OSError):
            directory.rmdir()


def main(argv: list[str] | None = None) -> int:
    """Entry point of ``fi-demo reproduce``; returns the exit code.

    2 for a bad argument (case name, ``--out``...), printed as one line before any run starts; 1 if
    writing the results fails midway.
    """
    try:
        args = parse_args(list(sys.argv[1:] if argv is None else argv))
    except SystemExit as exc:  # argparse: --help (0) or a usage error (2), already printed
        return int(exc.code or 0)
    valid = [*cases_mod.CASES, "all"]
    if args.case not in valid:
        print(
            f"fi-demo reproduce: error: unknown case {args.case!r}; expected one of {', '.join(valid)}",
            file=sys.stderr,
        )
        return EXIT_USAGE
    try:
        out = prepare_output_dir(args.out)
    except OutputDirError as exc:
        print(f"fi-demo reproduce: error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    names = list(cases_mod.CASES) if args.case == "all" else [args.case]
    try:
        _reproduce(names, args, out)
    except OSError as exc:  # e.g. the disk filled up while writing
        print(f"fi-demo reproduce: error: writing into {str(out)!r} failed: {exc.strerror or exc}", file=sys.stderr)
        return 1
    return 0


def _reproduce(names: list[str], args: argparse.Namespace, out: Path) -> None:
    total = time.perf_counter()
    records = []
    for name in names:
        results = run_case(name, args.units, quick=args.quick)
        for result in results:
            write_csv(result, out / f"{name}_{result.spec.key}.csv")
            records.append(result.summary)
        if not args.no_figures:
            from app.paper import figures

            for path in figures.plot_case(name, results, out):
                print(f"{name} figure {path}")
    (out / "summary.json").write_text(json.dumps(records, indent=2) + "\n")
    print(f"wrote {len(records)} runs to {out}/ (summary.json) in {time.perf_counter() - total:.1f} s")


def _position_rows(params) -> int:
    """The power of the length unit in w = sqrt(det(K K^T)) of the task rows (and so in DLS's w0).

    One length per position row; the orientation rows of a pose task are unitless (a pose task w is in
    cm^3, not cm^6), and the obstacle row is not part of K.
    """
    return 3 if params.task == "pose" else len(params.position_axes)
