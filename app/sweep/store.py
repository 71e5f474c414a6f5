"""Finished tiles on disk, as they finish, so that an interrupted study resumes (``fi-demo sweep --resume``).

``OUT/tiles/study.json`` describes the study (every family's scenario, duration, dt, start pose, parameters
and axes, and the tile size); ``OUT/tiles/fFF-tTTTTTT.npz`` is tile TTTTTT of family FF (its cells,
metrics, divergence, final configurations, runs). Each file is written under a temporary name and renamed,
so a tile file is complete or absent. A resumed study must be the same study: a different description is
refused, naming what differs.
"""

from __future__ import annotations

import contextlib
import io
import json
import os
from collections.abc import Sequence
from pathlib import Path

import numpy as np

import fi_core as fc
from app.sweep.grid import Grid
from app.sweep.scenario import Scenario
from app.sweep.tiles import TileResult

DIRECTORY = "tiles"
"""Name of the tile directory inside the output directory."""
_FIELDS = ("cells", "diverged", "diverged_at", "final_q", "runs", "robot_steps", "cpu_s")


def describe_study(families: Sequence[tuple[Scenario, Grid]], tile_cells: int) -> dict:
    """A JSON-able description of everything that decides a study's numbers."""

    def family(sc: Scenario, g: Grid) -> dict:
        return {
            "label": sc.label,
            "duration_s": sc.duration,
            "dt_s": sc.dt,
            "q0": [float(v) for v in sc.q0],
            "params": repr(sc.params),
            "axes": {a.name: [float(v) for v in a.values] for a in g.axes},
        }

    return {"tile_cells": int(tile_cells), "families": [family(sc, g) for sc, g in families]}


class TileStore:
    """The tile directory of one study.

    Args:
        directory: ``OUT/tiles`` (created).
        study: :func:`describe_study` of the study.
        resume: Keep the tiles of a previous run of the same study (else they are removed).

    Raises:
        fi_core.InvalidParameterError: ``resume`` and the directory holds another study.
    """

    def __init__(self, directory: Path, study: dict, resume: bool) -> None:
        self.directory = Path(directory)
        self.directory.mkdir(parents=True, exist_ok=True)
        manifest = self.directory / "study.json"
        previous = None
        if manifest.is_file():
            with contextlib.suppress(OSError, ValueError):
                previous = json.loads(manifest.read_text(encoding="utf-8"))
        if resume and previous is not None and previous != study:
            raise fc.InvalidParameterError(
                "--resume", str(self.directory), "a directory of the same study " + _differs(previous, study)
            )
        self.resumable = resume and previous == study
        if not self.resumable:
            for old in self.directory.glob("f*-t*.npz"):
                old.unlink()
            _write_atomic(manifest, (json.dumps(study, indent=1) + "\n").encode("utf-8"))

    def path(self, family: int, tile: int) -> Path:
        return self.directory / f"f{family:02d}-t{tile:06d}.npz"

    def load(self, family: int, tile: int, cells: np.ndarray) -> TileResult | None:
        """The stored tile, or None when absent, unreadable or of other cells (it is then run again)."""
        path = self.path(family, tile)
        if not self.resumable or not path.is_file():
            return None
        try:
            with np.load(path, allow_pickle=False) as data:
                if not np.array_equal(data["cells"], cells):
                    return None
                metrics = {k[len("metric_") :]: data[k] for k in data.files if k.startswith("metric_")}
                return TileResult(
                    data["cells"],
                    metrics,
                    data["diverged"],
                    data["diverged_at"],
                    data["final_q"],
                    int(data["runs"]),
                    int(data["robot_steps"]),
                    float(data["cpu_s"]),
                )
        except (OSError, ValueError, KeyError):
            return None

    def save(self, family: int, tile: int, result: TileResult) -> None:
        buffer = io.BytesIO()
        arrays = {name: getattr(result, name) for name in _FIELDS}
        arrays.update({f"metric_{k}": v for k, v in result.metrics.items()})
        np.savez(buffer, **arrays)
        _write_atomic(self.path(family, tile), buffer.getvalue())


def _write_atomic(path: Path, data: bytes) -> None:
    partial = path.with_name(f".{path.name}.partial")
    try:
        with open(partial, "wb") as fh:
            fh.write(data)
        os.replace(partial, path)
    finally:
        partial.unlink(missing_ok=True)


def _differs(old: dict, new: dict) -> str:
    if old.get("tile_cells") != new.get("tile_cells"):
        return f"(it was run with --tile-cells {old.get('tile_cells')})"
    if len(old.get("families", ())) != len(new["families"]):
        return "(it has another number of scenarios)"
    for a, b in zip(old["families"], new["families"], strict=True):
        for key in b:
            if a.get(key) != b[key]:
                return f"(its {b['label']} has another {key})"
    return "(it differs)"
