"""The plot board: the position error and the commanded joint speed of the last seconds, drawn as an image in
the 3D scene while a demonstration is recorded, so that a replay's timeline moves the plots with the arm.

Drawn with NumPy (no figure library on the render thread), at most ``RATE`` times a second of wall time, on
the other side of the robot from the atlas board. Each chart (``CHARTS``): one line per displayed arm in its
colour, time on x (the last ``SECONDS``), the value on a log scale on y (grey lines at each decade); a band
above each chart holds the arms' colour keys. The Record folder's status line states the axes.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np
import viser

import fi_core as fc
from app.session.frame import Frame
from app.view.atlas_panel import board_pose

SECONDS = 10.0
RATE = 2.0
"""Board updates per second while recording."""
WIDTH, HEIGHT = 320, 140
"""One chart, px."""
CHARTS = (
    ("error_position", "‖e_p‖ [m], 1e-5 .. 1", -5.0, 0.0),
    ("speed_commanded", "commanded ‖q̇‖ [rad/s], 1e-2 .. 1e3", -2.0, 3.0),
)
"""(history column, caption, log10 low, log10 high)."""
BACKGROUND = (250, 250, 250)
GRID = (215, 215, 215)


def chart(frame: Frame, column: str, low: float, high: float, colors: dict[str, tuple[int, int, int]]) -> np.ndarray:
    """(HEIGHT, WIDTH, 3) uint8: a line per displayed arm of ``column`` over the last SECONDS, log10 in [low, high]."""
    image = np.empty((HEIGHT, WIDTH, 3), dtype=np.uint8)
    image[:] = BACKGROUND
    for decade in range(int(np.ceil(low)), int(np.floor(high)) + 1):
        row = round((high - decade) / (high - low) * (HEIGHT - 1))
        image[row, :] = GRID
    history = frame.history
    t_col, v_col = history.column("t"), history.column(column)
    rows = int(SECONDS / history.record_period)
    for name in frame.arms:
        data = history.buffers[name].last(rows)
        if len(data) < 2:
            continue
        t, v = data[:, t_col], data[:, v_col]
        ok = np.isfinite(t) & np.isfinite(v)
        t, v = t[ok], v[ok]
        if len(t) < 2:
            continue
        x = (t - (frame.t - SECONDS)) / SECONDS * (WIDTH - 1)
        with np.errstate(divide="ignore"):
            y = (high - np.clip(np.log10(np.maximum(v, 1e-300)), low, high)) / (high - low) * (HEIGHT - 1)
        columns = np.arange(max(0, int(np.ceil(x[0]))), min(WIDTH, int(x[-1]) + 1))
        if len(columns) < 2:
            continue
        ys = np.interp(columns, x, y).round().astype(int)
        for c, y0, y1 in zip(columns[1:], ys[:-1], ys[1:], strict=True):  # a continuous line: column by column
            a, b = sorted((int(y0), int(y1)))
            image[a : b + 1, c] = colors[name]
    return image


def board_image(frame: Frame, colors: dict[str, tuple[int, int, int]]) -> np.ndarray:
    """(2 HEIGHT + 2 bands, WIDTH, 3) uint8: both charts, each under a grey caption band of its colour keys."""
    parts = []
    for column, _, low, high in CHARTS:
        band = np.full((8, WIDTH, 3), 120, dtype=np.uint8)
        for k, name in enumerate(frame.arms):
            band[2:6, 4 + 20 * k : 16 + 20 * k] = colors[name]
        parts += [band, chart(frame, column, low, high, colors)]
    return np.vstack(parts)


class PlotBoard:
    """The board in the 3D view (hidden unless recording).

    Args:
        server: The viser server.
        colors: Arm name -> RGB.
    """

    def __init__(self, server: viser.ViserServer, colors: dict[str, tuple[int, int, int]]) -> None:
        self.server = server
        self.colors = colors
        self.handle: Any = None
        self._robot: object | None = None
        self._last = -np.inf
        self.renders = 0

    def show(self, frame: Frame) -> None:
        """Draw the board now (placed for the frame's robot) and show it."""
        image = board_image(frame, self.colors)
        if self.handle is None or frame.robot is not self._robot:
            if self.handle is not None:
                self.handle.remove()
            pose = board_pose(frame)
            g = frame.robot.geometry
            mirrored = 2 * g.shoulder - pose.center  # the other side of the robot from the atlas board
            mirrored[2] = pose.center[2]
            side = pose.side
            h, w = image.shape[:2]
            self.handle = self.server.scene.add_image(
                "/plot_board", image, side, side * h / w, format="png",
                wxyz=fc.quaternion.from_matrix(pose.R_world_board), position=mirrored,
                cast_shadow=False, receive_shadow=False,
            )  # fmt: skip
            self._robot = frame.robot
        else:
            self.handle.image = image
            self.handle.visible = True
        self._last = time.monotonic()
        self.renders += 1

    def render(self, frame: Frame) -> None:
        """Redraw at most RATE times a second."""
        if time.monotonic() - self._last >= 1.0 / RATE:
            self.show(frame)

    def hide(self) -> None:
        if self.handle is not None:
            self.handle.visible = False
