"""``fi-demo atlas``: the singularity atlas, headless.

``fi-demo atlas [--robot R] [--joints 2,3] [--grid 128x128] [--task pose|position] [--preset P] --out DIR``
computes σ_min and w of the task Jacobian over the two joints (counted from 1 along the chain, as the panel
lists them; each over its limits, at most ±π), the other joints at the preset, in one batched call
(:func:`fi_core.singularity_atlas.compute_atlas`), and writes into DIR:

* ``atlas.png``: σ_min on a log colour scale, the singular cells marked;
* ``atlas.csv``: one row per cell: the two joint values (rad), then σ_min and w (units in the names);
* ``atlas.json``: robot, joints, ranges, grid, task, the configuration, the singular cells and timings.

Every argument is checked before anything is computed: a bad one gets one line on stderr and exit code 2.
The files are written under temporary names, then renamed.
"""

from __future__ import annotations

import argparse
import csv
import json
import re
import sys
import time
from pathlib import Path

import numpy as np

import fi_core as fc
from app.staged_files import staged_files
from fi_core.singularity_atlas import MAX_CELLS, Atlas, compute_atlas, joint_range

DEFAULT_ROBOT = "ur5"
DEFAULT_JOINTS = "2,3"
"""The UR5's shoulder lift and elbow: the elbow and shoulder singular curves."""
DEFAULT_GRID = "128x128"
FILES = ("atlas.png", "atlas.csv", "atlas.json")


class AtlasUsageError(fc.FiError, ValueError):
    """A bad ``fi-demo atlas`` command line (printed as one line, exit 2)."""


class _Parser(argparse.ArgumentParser):
    def error(self, message: str):  # one line, not argparse's usage block
        raise AtlasUsageError(message)


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="fi-demo atlas", description="Map σ_min and w over two joints.")
    parser.add_argument("--robot", default=DEFAULT_ROBOT, help=f"bundled robot (default {DEFAULT_ROBOT})")
    parser.add_argument("--joints", default=DEFAULT_JOINTS, help="two joints, counted from 1, e.g. 2,3 (default)")
    parser.add_argument("--grid", default=DEFAULT_GRID, help=f"NXxNY cells, each 2..{MAX_CELLS} (default 128x128)")
    parser.add_argument("--task", default=None, help="pose or position (default pose; planar arms: position)")
    parser.add_argument("--preset", default="default", help="configuration of the other joints (default: default)")
    parser.add_argument("--out", required=True, help="output directory (created if missing)")
    return parser


def parse_grid(text: str) -> tuple[int, int]:
    """ "128x128" -> (128, 128), each in [2, MAX_CELLS]."""
    match = re.fullmatch(r"\s*(\d+)\s*[xX×]\s*(\d+)\s*", str(text))
    if not match or not all(2 <= int(g) <= MAX_CELLS for g in match.groups()):
        raise AtlasUsageError(f"invalid --grid {text!r}: expected NXxNY with 2 <= NX, NY <= {MAX_CELLS}, e.g. 128x128")
    return int(match.group(1)), int(match.group(2))


def parse_joints(text: str, names: tuple[str, ...]) -> tuple[int, int]:
    """ "2,3" -> (1, 2): two different joints counted from 1, returned 0-based."""
    valid = ", ".join(f"{i + 1} ({name})" for i, name in enumerate(names))
    match = re.fullmatch(r"\s*(\d+)\s*,\s*(\d+)\s*", str(text))
    if not match or not all(1 <= int(j) <= len(names) for j in match.groups()) or match.group(1) == match.group(2):
        raise AtlasUsageError(f"invalid --joints {text!r}: expected two different joints among {valid}, e.g. 2,3")
    return int(match.group(1)) - 1, int(match.group(2)) - 1


def _prepare(args: argparse.Namespace):
    import robots

    shape = parse_grid(args.grid)
    try:
        model = robots.load(args.robot)
    except fc.FiError as exc:
        raise AtlasUsageError(f"invalid --robot {args.robot!r}: {exc}") from None
    joints = parse_joints(args.joints, tuple(model.joint_names))
    planar = getattr(model, "planar_axes", None)
    task = args.task or ("position" if planar else "pose")
    if task not in fc.TASKS:
        raise AtlasUsageError(f"invalid --task {task!r}: expected one of {', '.join(fc.TASKS)}")
    presets = {"default": np.asarray(model.q_default, dtype=float), **dict(model.presets)}
    if args.preset not in presets:
        raise AtlasUsageError(f"invalid --preset {args.preset!r}: expected one of {', '.join(map(repr, presets))}")
    out = Path(args.out).expanduser()
    if not str(args.out).strip() or (out.exists() and not out.is_dir()):
        raise AtlasUsageError(f"invalid --out {args.out!r}: expected a directory path")
    return model, joints, shape, task, np.asarray(presets[args.preset], dtype=float), out


def compute(model, q, joints, shape, task) -> Atlas:
    """The atlas of a robot model (its end-effector link, its planar axes for a position task)."""
    axes = tuple(getattr(model, "planar_axes", None) or (0, 1, 2))
    return compute_atlas(model.chain, q, joints, shape, link=model.ee_link, task=task, position_axes=axes)


def main(argv: list[str] | None = None) -> int:
    """Entry point of ``fi-demo atlas``; returns the exit code (2 for any bad argument)."""
    argv = list(sys.argv[1:] if argv is None else argv)
    try:
        args = build_parser().parse_args(argv)
        model, joints, shape, task, q, out = _prepare(args)
    except SystemExit as exc:  # --help
        return int(exc.code or 0)
    except AtlasUsageError as exc:
        print(f"fi-demo atlas: error: {exc}", file=sys.stderr)
        return 2
    start = time.perf_counter()
    atlas = compute(model, q, joints, shape, task)
    elapsed = time.perf_counter() - start
    try:
        write_outputs(atlas, model, out, elapsed)
    except OSError as exc:
        print(f"fi-demo atlas: error: cannot write into {str(out)!r}: {exc.strerror or exc}", file=sys.stderr)
        return 2
    names = [model.joint_names[j] for j in joints]
    print(
        f"atlas of {model.name}, joints {joints[0] + 1} ({names[0]}) x {joints[1] + 1} ({names[1]}), "
        f"{shape[0]}x{shape[1]} cells, {task} task: computed in {elapsed:.3f} s, {int(atlas.singular.sum())} "
        f"singular cells; wrote {out}/{', '.join(FILES)}"
    )
    return 0


def summary(atlas: Atlas, model, elapsed: float) -> dict:
    """The JSON summary of an atlas."""
    jx, jy = atlas.joints
    chain = model.chain

    def axis(j: int, values: np.ndarray) -> dict:
        lo, hi = joint_range(chain, j)
        return {"joint": j + 1, "name": model.joint_names[j], "range_rad": [lo, hi], "cells": len(values)}

    iy, ix = np.unravel_index(int(np.argmin(atlas.sigma_min)), atlas.sigma_min.shape)
    return {
        "robot": model.name,
        "task": atlas.task,
        "x": axis(jx, atlas.x),
        "y": axis(jy, atlas.y),
        "q_rad": [float(v) for v in atlas.q],
        "units": {"sigma_min": "m/rad (position rows)", "w": "m^3 (position), m^3 rad^3 (pose)"},
        "singular_cells": int(atlas.singular.sum()),
        "sigma_min_range": [float(atlas.sigma_min.min()), float(atlas.sigma_min.max())],
        "most_singular_cell": {"q_x_rad": float(atlas.x[ix]), "q_y_rad": float(atlas.y[iy])},
        "elapsed_s": round(elapsed, 4),
    }


def write_outputs(atlas: Atlas, model, out: Path, elapsed: float) -> None:
    """atlas.png, atlas.csv and atlas.json into ``out`` (created), each under a temporary name first."""
    from app.atlas import figure  # matplotlib only when drawing

    out.mkdir(parents=True, exist_ok=True)
    jx, jy = atlas.joints
    with staged_files(out, FILES) as staged:
        with staged["atlas.csv"].open("w", newline="") as fh:
            writer = csv.writer(fh)
            writer.writerow([f"{model.joint_names[jx]}_rad", f"{model.joint_names[jy]}_rad", "sigma_min", "w"])
            X, Y = np.meshgrid(atlas.x, atlas.y)
            for row in zip(X.ravel(), Y.ravel(), atlas.sigma_min.ravel(), atlas.w.ravel(), strict=True):
                writer.writerow([f"{v:.9g}" for v in row])
        figure.plot_atlas(atlas, model.name, tuple(model.joint_names), staged["atlas.png"])
        text = json.dumps(summary(atlas, model, elapsed), indent=2, ensure_ascii=False, allow_nan=False)
        staged["atlas.json"].write_text(text + "\n", encoding="utf-8")
