"""The singularity atlas in the demo: computed on request, over two joints of the main arm, the others where
it is now; a cell chosen moves every arm (and the target) there.

:meth:`AtlasWatch.compute` runs :func:`fi_core.singularity_atlas.compute_atlas` on the runner's thread (one
batched call: ~0.1 s for the panel's 64 x 64 cells of the UR5, see ``benchmarks/atlas.py``), on the robot's
chain in metres, for the main arm's task rows, controlled point and joint locks. The result, with its heat
map (:func:`app.atlas.image.heat_rgb`), is the frame's :class:`AtlasFrame` until the next request or a
robot switch (an atlas of another robot is dropped). :meth:`AtlasWatch.move_to` teleports every arm to a
cell's configuration, Θ = 0, the target on the end-effector, as *Go to preset* does.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

import fi_core as fc
from app.atlas.image import heat_rgb
from fi_core.singularity_atlas import Atlas, compute_atlas

DEFAULT_JOINTS = (1, 2)
"""0-based: the second and third joints (the UR5's shoulder lift and elbow)."""
DEFAULT_CELLS = 64
"""Cells per axis in the panel (the CLI defaults to 128)."""
PANEL_MAX_CELLS = 128
"""Most cells per axis a browser may ask for (the computation blocks the simulation thread meanwhile)."""


@dataclass(frozen=True, eq=False)
class AtlasFrame:
    """The latest atlas, for the view."""

    version: int
    """Increases with every atlas computed."""
    robot_version: int
    """The session's ``model_version`` it was computed for."""
    atlas: Atlas
    """σ_min, w and the singular cells (SI)."""
    joint_names: tuple[str, str]
    """Names of joints x and y."""
    image: np.ndarray
    """(ny, nx, 3) uint8 heat map, row 0 the largest y (:func:`app.atlas.image.heat_rgb`)."""
    text: str
    """What was computed, one line."""


def _count(name: str, value) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise fc.InvalidParameterError(name, value, f"an integer in [2, {PANEL_MAX_CELLS}]")
    if not (np.isfinite(value) and float(value).is_integer() and 2 <= value <= PANEL_MAX_CELLS):
        raise fc.InvalidParameterError(name, value, f"an integer in [2, {PANEL_MAX_CELLS}]")
    return int(value)


class AtlasWatch:
    """The latest atlas of the session (None before the first request)."""

    def __init__(self) -> None:
        self.frame: AtlasFrame | None = None
        self.computed = 0

    def compute(self, s, joints: tuple[int, int], cells: tuple[int, int]) -> None:
        """The atlas of the main arm now over ``joints`` (0-based), ``cells`` = (nx, ny).

        Raises:
            InvalidParameterError: bad joints or cells (the atlas in force stays), every joint locked.
        """
        nx, ny = (_count("atlas cells", c) for c in cells)
        model, main = s.model, s.arms.main
        mask = main.params.joint_mask
        active = None if mask is None else np.array(mask, dtype=bool)
        params = main.params
        atlas = compute_atlas(
            model.chain, main.q, joints, (nx, ny), link=s.arms.ee_index, point=s.units.to_si(s.arms.ee_point),
            task=params.task, position_axes=tuple(params.position_axes), active=active,
        )  # fmt: skip
        names = (model.joint_names[atlas.joints[0]], model.joint_names[atlas.joints[1]])
        jx, jy = atlas.joints
        text = (
            f"σ_min of the {params.task} Jacobian over q{jx + 1} {names[0]} × q{jy + 1} {names[1]}, {nx} × {ny} "
            f"cells, the other joints as they were; {int(atlas.singular.sum())} singular cells (white)"
        )
        self.computed += 1
        self.frame = AtlasFrame(self.computed, s.model_version, atlas, names, heat_rgb(atlas), text)

    def move_to(self, s, cell) -> np.ndarray:
        """Every arm to the configuration of ``cell`` = (iy, ix) of the atlas in force; returns it (n,).

        Raises:
            InvalidParameterError: no atlas, one of another robot, a cell outside the grid.
        """
        f = self.frame
        if f is None:
            raise fc.InvalidParameterError("atlas cell", cell, "a cell of a computed atlas (compute one first)")
        if f.robot_version != s.model_version:
            raise fc.InvalidParameterError("atlas", "of another robot", "an atlas of the robot running now")
        ny, nx = f.atlas.sigma_min.shape
        try:
            iy, ix = (int(i) if float(i).is_integer() else None for i in cell)
        except (TypeError, ValueError):
            iy = ix = None
        if iy is None or ix is None or not (0 <= iy < ny and 0 <= ix < nx):
            valid = f"(iy, ix) with iy in [0, {ny - 1}], ix in [0, {nx - 1}]"
            raise fc.InvalidParameterError("atlas cell", cell, valid)
        return f.atlas.configuration(iy, ix)

    def forget_other_robots(self, model_version: int) -> None:
        """Drop an atlas of another robot (after a switch)."""
        if self.frame is not None and self.frame.robot_version != model_version:
            self.frame = None
