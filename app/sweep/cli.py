"""``fi-demo sweep``: the gain map, headless.

``fi-demo sweep [--robot R] [--scenario S] [--task position|pose] [--method M] [--x gamma] [--y lambda_p]
[--grid 12x12] [--duration T] [--quick] --out DIR`` sweeps the scenario over the grid, printing its progress,
and writes into DIR:

* ``sweep.csv``: one row per cell: both gains, every metric of :mod:`app.sweep.metrics`, diverged, score
  (units in the column names);
* ``sweep.png``: the heat maps (:mod:`app.sweep.figures`);
* ``summary.json``: scenario, grid, units, the score's rule, the best cell and its score.

Every argument is checked before anything runs: a bad one gets one line on stderr and exit code 2, and
nothing is written. The three files are written side by side under temporary names, then renamed.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import os
import re
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

import fi_core as fc
from app.sweep import grid as grid_mod
from app.sweep import scenario as scenario_mod
from app.sweep.engine import SweepCancelledError, SweepResult, run_sweep
from app.sweep.metrics import DESCRIPTIONS

QUICK_SHAPE = (5, 5)
"""``--quick``: the grid, unless ``--grid`` is given."""
QUICK_DURATION = 1.0
"""``--quick``: the duration, s, unless ``--duration`` is given."""
PRINT_PERIOD = 1.0
"""Seconds between two printed progress lines."""
_SLUGS = {"1/(s·m²)": "per_s_m2", "1/s": "per_s", "m²": "m2", "m³": "m3", "m": "m", "rad/s": "rad_s", "1": ""}


class _UsageError(Exception):
    """A bad command line (printed as one line, exit 2)."""


class _Parser(argparse.ArgumentParser):
    def error(self, message: str):  # one line, not argparse's usage block
        raise _UsageError(message)


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="fi-demo sweep", description="Sweep a scenario over a grid of two gains (issue 10).")
    parser.add_argument("--robot", default=None, help="bundled robot (default ur5; a paper case fixes its own)")
    parser.add_argument(
        "--scenario",
        default="line through singularity",
        help="one of: " + ", ".join(scenario_mod.SCENARIOS) + " (default: line through singularity)",
    )
    parser.add_argument("--task", default=None, help="position or pose (default pose; planar arms: position)")
    parser.add_argument("--method", default=None, help="fi, pinv, dls or transpose (default: fi)")
    parser.add_argument("--x", default="gamma", help="gain on the x axis: " + ", ".join(grid_mod.GAINS))
    parser.add_argument("--y", default="lambda_p", help="gain on the y axis (default lambda_p)")
    parser.add_argument("--grid", default=None, help="NXxNY values per axis, each 1..64 (default 12x12)")
    parser.add_argument("--duration", default=None, help="simulated seconds, (0, 20] (default: one period)")
    parser.add_argument("--quick", action="store_true", help="a 5x5 grid over 1 s (a smoke test)")
    parser.add_argument("--out", required=True, help="output directory (created if missing)")
    return parser


def parse_grid(text: str) -> tuple[int, int]:
    """ "12x12" -> (12, 12): values of x, values of y, each in [1, MAX_POINTS]."""
    match = re.fullmatch(r"\s*(\d+)\s*[xX×]\s*(\d+)\s*", str(text))
    limit = grid_mod.MAX_POINTS
    if not match or not all(1 <= int(g) <= limit for g in match.groups()):
        raise _UsageError(f"invalid --grid {text!r}: expected NXxNY with 1 <= NX, NY <= {limit}, e.g. 12x12")
    return int(match.group(1)), int(match.group(2))


def parse_duration(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not (math.isfinite(value) and 0.0 < value <= scenario_mod.MAX_DURATION):
        raise _UsageError(f"invalid --duration {text!r}: expected seconds in (0, {scenario_mod.MAX_DURATION:g}]")
    return value


def check_out(text: str) -> Path:
    """The output directory, if it is or can be made a writable directory (nothing is created here)."""
    if not str(text).strip():
        raise _UsageError("invalid --out '': expected a directory path")
    out = Path(text).expanduser()
    probe = out
    while not probe.exists():  # the nearest existing ancestor must be a writable directory
        if probe.parent == probe:
            break
        probe = probe.parent
    if probe.exists() and not probe.is_dir():
        what = "is a file" if probe == out else f"lies under the file {probe}"
        raise _UsageError(f"invalid --out {text!r}: {what}; expected a directory")
    try:
        os.rmdir(tempfile.mkdtemp(prefix=".fi-sweep-probe-", dir=probe))
    except OSError as exc:
        raise _UsageError(f"invalid --out {text!r}: {probe} is not writable ({exc.strerror})") from None
    return out


def _prepare(args: argparse.Namespace):
    shape = parse_grid(args.grid) if args.grid is not None else (QUICK_SHAPE if args.quick else grid_mod.DEFAULT_SHAPE)
    duration = parse_duration(args.duration) if args.duration is not None else (QUICK_DURATION if args.quick else None)
    out = check_out(args.out)
    try:
        scenario = scenario_mod.from_robot(args.robot, args.scenario, args.task, duration, args.method)
        grid = grid_mod.make_grid(scenario.params, args.x, args.y, shape)
    except fc.FiError as exc:
        raise _UsageError(str(exc).strip("'\"")) from None
    return scenario, grid, out


def main(argv: list[str] | None = None) -> int:
    """Entry point of ``fi-demo sweep``; returns the exit code (2 for any bad argument)."""
    argv = list(sys.argv[1:] if argv is None else argv)
    try:
        args = build_parser().parse_args(argv)
        scenario, grid, out = _prepare(args)
    except SystemExit as exc:  # --help
        return int(exc.code or 0)
    except _UsageError as exc:
        print(f"fi-demo sweep: error: {exc}", file=sys.stderr)
        return 2
    per_element = [a.name for a in (grid.x, grid.y) if grid_mod.is_per_element(a.name)]
    print(
        f"sweep {scenario.label}: {grid.x.name} x {grid.y.name}, {len(grid.x.values)}x{len(grid.y.values)} cells, "
        f"{scenario.n_steps * scenario.dt:g} s at dt = {scenario.dt:g} s (per-robot gains: "
        f"{', '.join(per_element) or 'none'})",
        flush=True,
    )
    start = time.perf_counter()
    try:
        result = run_sweep(scenario, grid, _printer(start))
    except (KeyboardInterrupt, SweepCancelledError):
        print("fi-demo sweep: interrupted; nothing written", file=sys.stderr)
        return 130
    write_outputs(result, out, vars(args) | {"per_element_gains": per_element})
    best = result.best
    told = "every cell diverged" if best is None else f"best {result.gains_at(best)} score {result.score[best]:.4g}"
    print(f"wrote {out}/sweep.csv, sweep.png, summary.json in {time.perf_counter() - start:.1f} s; {told}")
    return 0


def _printer(start: float):
    last = [-math.inf]

    def progress(fraction: float, message: str) -> None:
        now = time.perf_counter()
        if now - last[0] >= PRINT_PERIOD or fraction >= 1.0:
            last[0] = now
            print(f"  {100 * fraction:5.1f}%  {message}  ({now - start:.1f} s)", flush=True)

    return progress


def _column(name: str, unit: str) -> str:
    slug = _SLUGS.get(unit, re.sub(r"\W+", "_", unit))
    return f"{name}_{slug}" if slug else name


def write_csv(result: SweepResult, path: Path) -> None:
    """One row per cell (iy, ix), units in the column names."""
    g = result.grid
    names = list(result.metrics)
    header = ["ix", "iy", _column(g.x.name, g.x.unit), _column(g.y.name, g.y.unit)]
    header += [_column(n, result.units[n]) for n in names] + ["diverged", "diverged_at_s", "score_m"]
    with path.open("w", newline="") as fh:
        writer = csv.writer(fh)
        writer.writerow(header)
        ny, nx = g.shape
        for iy in range(ny):
            for ix in range(nx):
                row = [ix, iy, f"{g.x.values[ix]:.6g}", f"{g.y.values[iy]:.6g}"]
                row += [f"{result.metrics[n][iy, ix]:.9g}" for n in names]
                row += [
                    int(result.diverged[iy, ix]),
                    f"{result.diverged_at[iy, ix]:.6g}",
                    f"{result.score[iy, ix]:.9g}",
                ]
                writer.writerow(row)


def summary(result: SweepResult, args: dict) -> dict:
    """The JSON summary: the command's arguments, the grid, the units, the score's rule and the best cell."""
    g, best = result.grid, result.best

    def axis(a):
        return {"name": a.name, "unit": a.unit, "current": a.current, "values": [float(v) for v in a.values]}

    record = {
        "scenario": result.label,
        "arguments": {k: v for k, v in args.items() if k != "out"},
        "duration_s": result.duration,
        "dt_s": result.dt,
        "grid": {"shape_ny_nx": list(g.shape), "x": axis(g.x), "y": axis(g.y)},
        "units": result.units,
        "metrics": {name: DESCRIPTIONS[name] for name in result.metrics},
        "speed_limit_rad_s": result.speed_limit,
        "score": result.score_rule,
        "diverged_cells": int(result.diverged.sum()),
        "batched_runs": result.runs,
        "elapsed_s": round(result.elapsed, 3),
        "best": None,
    }
    if best is not None:
        record["best"] = {
            "ix": best[1],
            "iy": best[0],
            "gains": result.gains_at(best),
            "score": float(result.score[best]),
            **{name: float(values[best]) for name, values in result.metrics.items()},
        }
    return record


def write_outputs(result: SweepResult, out: Path, args: dict) -> None:
    """Write sweep.csv, sweep.png and summary.json into ``out`` (created), each under a temporary name first."""
    from app.sweep import figures  # matplotlib only when drawing

    out.mkdir(parents=True, exist_ok=True)
    staged = {name: out / f".{name}.partial" for name in ("sweep.csv", "sweep.png", "summary.json")}
    try:
        write_csv(result, staged["sweep.csv"])
        figures.plot_sweep(result, staged["sweep.png"])
        text = json.dumps(summary(result, args), indent=2, ensure_ascii=False, allow_nan=False, default=_json_default)
        staged["summary.json"].write_text(text + "\n", encoding="utf-8")
        for name, path in staged.items():
            path.replace(out / name)
    finally:
        for path in staged.values():
            path.unlink(missing_ok=True)


def _json_default(value):
    if isinstance(value, np.generic):
        return value.item()
    raise TypeError(f"not JSON serialisable: {value!r}")
