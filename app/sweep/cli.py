"""``fi-demo sweep``: the gain map, headless, in this process or on a Dask cluster.

``fi-demo sweep [--robot R ...] [--scenario S ...] [--task position|pose] [--method M]
[--x gamma --y lambda_p --grid 12x12 | --axis NAME=LOW:HIGH:N[:log|lin] ...] [--duration T] [--quick]
[--workers N | --scheduler tcp://HOST:8786] [--tile-cells C] [--resume] [--quiet] --out DIR`` sweeps every
robot x scenario over the grid, tile by tile (each tile one batched simulation), and writes into DIR:

* ``sweep.csv``, ``sweep.png``, ``summary.json`` (:mod:`app.sweep.outputs`);
* ``tiles/``: every finished tile as it finishes (:mod:`app.sweep.store`), so that ``--resume`` continues an
  interrupted study without running its finished tiles again.

Every argument, and that the outputs can be written, is checked before anything runs: a bad one gets one
line on stderr and exit code 2, and nothing is written. Ctrl-C stops the work (a local cluster's processes
too) and exits 130.
"""

from __future__ import annotations

import argparse
import contextlib
import os
import re
import sys
import tempfile
import time
from pathlib import Path

import fi_core as fc
from app.sweep import grid as grid_mod
from app.sweep import scenario as scenario_mod
from app.sweep.engine import SweepCancelledError, run_study
from app.sweep.outputs import OUTPUTS, best_overall, write_outputs
from app.sweep.progress import ProgressBar
from app.sweep.store import DIRECTORY, TileStore, describe_study
from app.sweep.tiles import DEFAULT_TILE_CELLS, MAX_TILE_CELLS

QUICK_SHAPE = (5, 5)
"""``--quick``: the grid, unless ``--grid`` is given."""
QUICK_DURATION = 1.0
"""``--quick``: the duration, s, unless ``--duration`` is given."""
MAX_FAMILIES = 16
"""Most robot x scenario combinations in one study."""
EXIT_INTERRUPTED = 130


class _UsageError(Exception):
    """A bad command line (printed as one line, exit 2)."""


class _Parser(argparse.ArgumentParser):
    def error(self, message: str):  # one line, not argparse's usage block
        raise _UsageError(message)


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="fi-demo sweep", description="Sweep scenarios over a grid of gains.")
    parser.add_argument(
        "--robot", action="append", default=None, help="bundled robot, repeatable (default ur5; a paper case its own)"
    )
    parser.add_argument(
        "--scenario",
        action="append",
        default=None,
        help="repeatable; one of: " + ", ".join(scenario_mod.SCENARIOS) + " (default: line through singularity)",
    )
    parser.add_argument("--task", default=None, help="position or pose (default pose; planar arms: position)")
    parser.add_argument("--method", default=None, help="fi, pinv, dls or transpose (default: fi)")
    parser.add_argument("--x", default=None, help="gain on the x axis: " + ", ".join(grid_mod.GAINS) + " (gamma)")
    parser.add_argument("--y", default=None, help="gain on the y axis (default lambda_p)")
    parser.add_argument("--grid", default=None, help="NXxNY values per axis, each 1..64 (default 12x12)")
    parser.add_argument(
        "--axis",
        action="append",
        default=None,
        metavar="NAME=LOW:HIGH:N[:log|lin]",
        help="an axis of the grid (or NAME=V1,V2,...), repeatable, 2 to 6 of them; instead of --x/--y/--grid",
    )
    parser.add_argument("--duration", default=None, help="simulated seconds, (0, 20] (default: one period)")
    parser.add_argument("--quick", action="store_true", help="a 5x5 grid over 1 s (a smoke test)")
    parser.add_argument("--workers", default=None, help="run the tiles on a local Dask cluster of N processes")
    parser.add_argument("--scheduler", default=None, help="run the tiles on the Dask cluster at tcp://HOST:PORT")
    parser.add_argument(
        "--tile-cells", default=None, help=f"most cells per tile, 1..{MAX_TILE_CELLS} (default {DEFAULT_TILE_CELLS})"
    )
    parser.add_argument("--resume", action="store_true", help="keep the finished tiles of an interrupted run in --out")
    parser.add_argument("--quiet", action="store_true", help="no progress bar (it is drawn only on a terminal)")
    parser.add_argument("--out", required=True, help="output directory (created if missing)")
    return parser


def _shown(text: str) -> str:
    text = str(text)
    return repr(text if len(text) <= 60 else text[:57] + "...")


def parse_grid(text: str) -> tuple[int, int]:
    """ "12x12" -> (12, 12): values of x, values of y, each in [1, MAX_POINTS]."""
    match = re.fullmatch(r"\s*(\d{1,3})\s*[xX×]\s*(\d{1,3})\s*", str(text))  # \d{1,3}: never a 5000-digit int
    limit = grid_mod.MAX_POINTS
    if not match or not all(1 <= int(g) <= limit for g in match.groups()):
        raise _UsageError(f"invalid --grid {_shown(text)}: expected NXxNY with 1 <= NX, NY <= {limit}, e.g. 12x12")
    return int(match.group(1)), int(match.group(2))


def parse_count(flag: str, text: str, high: int) -> int:
    """A positive integer option (``--workers``, ``--tile-cells``) in [1, high]."""
    if not re.fullmatch(r"\s*\d{1,7}\s*", str(text)) or not 1 <= int(text) <= high:
        raise _UsageError(f"invalid {flag} {_shown(text)}: expected an integer from 1 to {high}")
    return int(text)


def parse_duration(text: str) -> float:
    try:
        value = float(text) if len(str(text)) <= 40 else float("nan")
    except ValueError:
        value = float("nan")
    if not (value == value and 0.0 < value <= scenario_mod.MAX_DURATION):
        raise _UsageError(f"invalid --duration {_shown(text)}: expected seconds in (0, {scenario_mod.MAX_DURATION:g}]")
    return value


def check_out(text: str) -> Path:
    """The output directory, if it is or can be made a writable directory holding writable outputs (nothing is
    created here): every name fits the file system, no output name is taken by a directory, ``tiles`` by a file.
    """
    if not str(text).strip():
        raise _UsageError("invalid --out '': expected a directory path")
    shown = _shown(text)
    out = Path(text).expanduser()
    probe = out
    while not _exists(probe):  # the nearest existing ancestor must be a writable directory
        if probe.parent == probe:
            break
        probe = probe.parent
    if _exists(probe) and not probe.is_dir():
        what = "is a file" if probe == out else f"lies under the file {probe}"
        raise _UsageError(f"invalid --out {shown}: {what}; expected a directory")
    try:
        name_max, path_max = os.pathconf(probe, "PC_NAME_MAX"), os.pathconf(probe, "PC_PATH_MAX")
    except (OSError, ValueError):
        name_max, path_max = 255, 4096
    longest = max((len(os.fsencode(part)) for part in out.parts), default=0)
    if longest > name_max:
        raise _UsageError(f"invalid --out {shown}: a name of {longest} bytes, the file system allows {name_max}")
    deepest = len(os.fsencode(str(out.absolute() / DIRECTORY / ".f00-t000000.npz.partial")))
    if deepest >= path_max:
        raise _UsageError(
            f"invalid --out {shown}: the path is too long ({deepest} bytes with its files, max {path_max})"
        )
    try:  # asked of the file system itself: os.access says yes to root even in /proc
        os.rmdir(tempfile.mkdtemp(prefix=".fi-sweep-probe-", dir=probe))
    except OSError as exc:
        raise _UsageError(f"invalid --out {shown}: {probe} is not writable ({exc.strerror})") from None
    for name in OUTPUTS:
        target = out / name
        if _exists(target) and (target.is_dir() or not os.access(target, os.W_OK)):
            what = "is a directory" if target.is_dir() else "is not writable"
            raise _UsageError(f"invalid --out {shown}: {target} {what}; expected a file it can replace")
    tiles = out / DIRECTORY
    if _exists(tiles) and (not tiles.is_dir() or not os.access(tiles, os.W_OK | os.X_OK)):
        raise _UsageError(f"invalid --out {shown}: {tiles} is not a writable directory (it holds the finished tiles)")
    return out


def _exists(path: Path) -> bool:
    try:  # pathlib raises on a name the file system refuses (ENAMETOOLONG): that is checked by name
        return path.exists()
    except OSError:
        return False


def _cluster(args: argparse.Namespace):
    """The cluster asked for (None: this process); Dask must be installed."""
    if args.workers is None and args.scheduler is None:
        return None
    if args.workers is not None and args.scheduler is not None:
        raise _UsageError("--workers and --scheduler: give one (a local cluster, or an existing one)")
    from app.sweep import cluster  # no Dask import here: it is checked below

    if args.workers is not None:
        spec = cluster.ClusterSpec(workers=parse_count("--workers", args.workers, cluster.MAX_WORKERS))
    else:
        try:
            spec = cluster.ClusterSpec(scheduler=str(args.scheduler).strip())
        except fc.FiError as exc:
            reason = str(exc).split(": expected ", 1)[-1]
            raise _UsageError(f"invalid --scheduler {_shown(args.scheduler)}: expected {reason}") from None
    try:
        cluster.require_dask()
    except cluster.ClusterError as exc:
        raise _UsageError(f"{'--workers' if spec.workers else '--scheduler'}: {exc}") from None
    return spec


def _grids(args: argparse.Namespace, scenario: scenario_mod.Scenario) -> grid_mod.Grid:
    if args.axis:
        if args.x is not None or args.y is not None or args.grid is not None:
            raise _UsageError("--axis replaces --x, --y and --grid: give either")
        if not 2 <= len(args.axis) <= grid_mod.MAX_AXES:
            raise _UsageError(f"--axis given {len(args.axis)} times: a grid has 2 to {grid_mod.MAX_AXES} axes")
        try:
            axes = [grid_mod.parse_axis(text, scenario.params) for text in args.axis]
        except fc.FiError as exc:
            raise _UsageError(f"--axis: {str(exc).strip(chr(39) + chr(34))}") from None
        return grid_mod.Grid(*axes)
    shape = parse_grid(args.grid) if args.grid is not None else (QUICK_SHAPE if args.quick else grid_mod.DEFAULT_SHAPE)
    return grid_mod.make_grid(scenario.params, args.x or "gamma", args.y or "lambda_p", shape)


def _families(args: argparse.Namespace, duration: float | None) -> list[tuple[scenario_mod.Scenario, grid_mod.Grid]]:
    robots = list(dict.fromkeys(args.robot or [None]))
    names = list(dict.fromkeys(args.scenario or ["line through singularity"]))
    if len(robots) * len(names) > MAX_FAMILIES:
        raise _UsageError(f"{len(robots)} robots x {len(names)} scenarios: at most {MAX_FAMILIES} in one study")
    families = []
    for robot in robots:
        for name in names:
            sc = scenario_mod.from_robot(robot, name, args.task, duration, args.method)
            families.append((sc, _grids(args, sc)))
    _check_same_units(families)
    return families


def _check_same_units(families) -> None:
    from app.sweep.metrics import metric_units

    def units(sc, g):
        return [(a.name, a.unit) for a in g.axes], metric_units(sc.params), sc.params.obstacle is not None

    first = units(*families[0])
    for sc, g in families[1:]:
        if units(sc, g) != first:
            raise _UsageError(
                f"{families[0][0].label!r} and {sc.label!r} differ in units or metrics (task, planar arm or obstacle): "
                "one CSV needs the same columns; sweep them separately"
            )


def _prepare(args: argparse.Namespace):
    duration = parse_duration(args.duration) if args.duration is not None else (QUICK_DURATION if args.quick else None)
    tile_cells = (
        DEFAULT_TILE_CELLS if args.tile_cells is None else parse_count("--tile-cells", args.tile_cells, MAX_TILE_CELLS)
    )
    if args.grid is not None and not args.axis:
        parse_grid(args.grid)  # its own message before any robot loads
    spec = _cluster(args)
    out = check_out(args.out)
    try:
        families = _families(args, duration)
    except fc.FiError as exc:
        raise _UsageError(str(exc).strip("'\"")) from None
    return families, out, spec, tile_cells


def main(argv: list[str] | None = None) -> int:
    """Entry point of ``fi-demo sweep``; returns the exit code (2 for any bad argument, 130 on Ctrl-C)."""
    argv = list(sys.argv[1:] if argv is None else argv)
    try:
        args = build_parser().parse_args(argv)
        families, out, spec, tile_cells = _prepare(args)
        study = describe_study(families, tile_cells)
    except SystemExit as exc:  # --help
        return int(exc.code or 0)
    except _UsageError as exc:
        print(f"fi-demo sweep: error: {exc}", file=sys.stderr)
        return 2
    first = families[0][1]
    per_element = [a.name for a in first.axes if grid_mod.is_per_element(a.name)]
    cells = sum(g.size for _, g in families)
    shape = "x".join(str(len(a.values)) for a in first.axes)
    where = "this process" if spec is None else spec.describe()
    for sc, g in families:
        print(
            f"sweep {sc.label}: {' x '.join(a.name for a in g.axes)}, {shape} cells, {sc.n_steps * sc.dt:g} s at "
            f"dt = {sc.dt:g} s (per-robot gains: {', '.join(per_element) or 'none'})",
            flush=True,
        )
    start = time.perf_counter()
    bar = ProgressBar(cells, enabled=False if args.quiet else None)
    try:
        with contextlib.ExitStack() as stack:
            executor = None
            if spec is not None:  # connect (or start the local cluster) before anything is written
                from app.sweep import cluster

                try:
                    executor = stack.enter_context(cluster.open_executor(spec))
                except cluster.ClusterError as exc:
                    print(f"fi-demo sweep: error: {exc}", file=sys.stderr)
                    return 2
            try:
                store = TileStore(out / DIRECTORY, study, resume=args.resume)
            except fc.FiError as exc:
                print(f"fi-demo sweep: error: {str(exc).strip(chr(39) + chr(34))}", file=sys.stderr)
                return 2
            print(
                f"{cells} cells on {where}, tiles of at most {tile_cells} cells, kept in {store.directory}", flush=True
            )
            results = run_study(families, bar, executor=executor, tile_cells=tile_cells, store=store)
        bar.close()
        args_record = vars(args) | {"per_element_gains": per_element, "executor": where, "tile_cells": tile_cells}
        write_outputs(results, out, args_record)  # under temporary names, renamed at the end
    except (KeyboardInterrupt, SweepCancelledError):
        bar.close()
        print(
            f"fi-demo sweep: interrupted; finished tiles kept in {out / DIRECTORY} (--resume continues)",
            file=sys.stderr,
        )
        return EXIT_INTERRUPTED
    except Exception as exc:  # e.g. the cluster went away: one line, not a traceback
        bar.close()
        print(f"fi-demo sweep: error: {type(exc).__name__}: {exc}", file=sys.stderr)
        return 1
    best = best_overall(results)
    resumed = sum(r.tiles_resumed for r in results)
    failed = [e for r in results for e in r.errors]
    for line in failed:
        print(f"fi-demo sweep: warning: {line}", file=sys.stderr)
    if best is None:
        told = "every cell diverged or failed"
    else:
        r = results[best[0]]
        told = f"best {r.label}: {r.gains_at(best[1])} score {r.score[best[1]]:.4g}"
        hint = r.grid.edge_hint(best[1])
        told += "" if hint is None else f"; {hint}"
    print(
        f"wrote {out}/sweep.csv, sweep.png, summary.json in {time.perf_counter() - start:.1f} s "
        f"({sum(r.tiles for r in results) - resumed} tiles run, {resumed} resumed); {told}"
    )
    return 0
