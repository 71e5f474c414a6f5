"""What ``fi-demo sweep`` writes: ``sweep.csv``, ``sweep.png`` and ``summary.json`` for a study's results.

``sweep.csv``: one row per cell of every family (family by family, the first axis varying fastest):
``scenario`` (the family's label), one index column per axis (``ix``, ``iy``, then ``i2``, ``i3``, ...),
one gain column per axis, every metric, ``diverged``, ``diverged_at_s``, ``failed`` and ``score_m`` (units in
the column names). Every family of a study has the same axes and units (the command line checks this).
"""

from __future__ import annotations

import csv
import json
import re
from pathlib import Path

import numpy as np

from app.staged_files import staged_files
from app.sweep.engine import SweepResult
from app.sweep.metrics import DESCRIPTIONS

OUTPUTS = ("sweep.csv", "sweep.png", "summary.json")
"""The files written into the output directory."""
_SLUGS = {"1/(s·m²)": "per_s_m2", "1/s": "per_s", "m²": "m2", "m³": "m3", "m": "m", "rad/s": "rad_s", "1": ""}


def column(name: str, unit: str) -> str:
    """``("gamma", "1/(s·m²)")`` -> ``"gamma_per_s_m2"``."""
    slug = _SLUGS.get(unit, re.sub(r"\W+", "_", unit))
    return f"{name}_{slug}" if slug else name


def index_columns(count: int) -> list[str]:
    return ["ix", "iy", *(f"i{k}" for k in range(2, count))]


def write_csv(results: list[SweepResult], path: Path) -> None:
    """One row per cell of every result, units in the column names."""
    first = results[0]
    axes = first.grid.axes
    names = list(first.metrics)
    header = ["scenario", *index_columns(len(axes)), *(column(a.name, a.unit) for a in axes)]
    header += [column(n, first.units[n]) for n in names] + ["diverged", "diverged_at_s", "failed", "score_m"]
    with path.open("w", newline="") as fh:
        writer = csv.writer(fh)
        writer.writerow(header)
        for result in results:
            g = result.grid
            flat = {n: result.metrics[n].ravel() for n in names}
            diverged, diverged_at = result.diverged.ravel(), result.diverged_at.ravel()
            failed, score = _failed(result).ravel(), result.score.ravel()
            indices = g.axis_indices(np.arange(g.size))
            for c in range(g.size):
                idx = [int(i[c]) for i in indices]
                row = [result.label, *idx, *(f"{a.values[i]:.6g}" for a, i in zip(g.axes, idx, strict=True))]
                row += [f"{flat[n][c]:.9g}" for n in names]
                row += [int(diverged[c]), f"{diverged_at[c]:.6g}", int(failed[c]), f"{score[c]:.9g}"]
                writer.writerow(row)


def _failed(result: SweepResult) -> np.ndarray:
    return np.zeros(result.score.shape, dtype=bool) if result.failed is None else result.failed


def best_overall(results: list[SweepResult]) -> tuple[int, tuple[int, ...]] | None:
    """(family, cell) of the lowest score over every family, or None when no cell has a finite score."""
    candidates = [(float(r.score[r.best]), f, r.best) for f, r in enumerate(results) if r.best is not None]
    if not candidates:
        return None
    _, family, cell = min(candidates, key=lambda c: (c[0], c[1]))
    return family, cell


def _cell_record(result: SweepResult, cell: tuple[int, ...]) -> dict:
    g = result.grid
    index = dict(zip(index_columns(len(g.axes)), reversed(cell), strict=True))
    return {
        "scenario": result.label,
        **index,
        "gains": result.gains_at(cell),
        "score": float(result.score[cell]),
        **{name: float(values[cell]) for name, values in result.metrics.items()},
    }


def _axis(a) -> dict:
    return {"name": a.name, "unit": a.unit, "current": a.current, "values": [float(v) for v in a.values]}


def family_summary(result: SweepResult) -> dict:
    g = result.grid
    record = {
        "scenario": result.label,
        "duration_s": result.duration,
        "dt_s": result.dt,
        "grid": {"shape": list(g.shape), "axes": [_axis(a) for a in g.axes], "x": _axis(g.x), "y": _axis(g.y)},
        "speed_limit_rad_s": result.speed_limit,
        "diverged_cells": int(result.diverged.sum()),
        "failed_cells": int(_failed(result).sum()),
        "failed_tiles": list(result.errors),
        "tiles": result.tiles,
        "tiles_resumed": result.tiles_resumed,
        "batched_runs": result.runs,
        "best": None if result.best is None else _cell_record(result, result.best),
    }
    if len(g.axes) == 2:
        record["grid"]["shape_ny_nx"] = list(g.shape)
    return record


def summary(results: list[SweepResult], args: dict) -> dict:
    """The JSON summary: the arguments, every family, the units, the score's rule and the best cell overall."""
    first = results[0]
    families = [family_summary(r) for r in results]
    best = best_overall(results)
    return {
        "scenario": first.label if len(results) == 1 else [r.label for r in results],
        "arguments": {k: v for k, v in args.items() if k != "out"},
        "grid": families[0]["grid"],
        "units": first.units,
        "metrics": {name: DESCRIPTIONS[name] for name in first.metrics},
        "score": first.score_rule,
        "cells": sum(r.grid.size for r in results),
        "diverged_cells": sum(f["diverged_cells"] for f in families),
        "failed_cells": sum(f["failed_cells"] for f in families),
        "elapsed_s": round(max(r.elapsed for r in results), 3),
        "families": families,
        "best": None if best is None else {"family": best[0], **_cell_record(results[best[0]], best[1])},
    }


def write_outputs(results: list[SweepResult], out: Path, args: dict) -> None:
    """Write sweep.csv, sweep.png and summary.json into ``out`` (created), each under a temporary name first."""
    from app.sweep import figures  # matplotlib only when drawing

    out.mkdir(parents=True, exist_ok=True)
    with staged_files(out, OUTPUTS) as staged:
        write_csv(results, staged["sweep.csv"])
        figures.plot_study(results, staged["sweep.png"])
        text = json.dumps(summary(results, args), indent=2, ensure_ascii=False, allow_nan=False, default=_json_default)
        staged["summary.json"].write_text(text + "\n", encoding="utf-8")


def _json_default(value):
    if isinstance(value, np.generic):
        return value.item()
    raise TypeError(f"not JSON serialisable: {value!r}")
