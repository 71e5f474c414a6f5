"""The atlas as a picture: σ_min on a log colour scale, the singular cells marked, for the panel and the PNG.

Row 0 of the image is the top: the largest value of joint y (as a plot reads), column 0 the smallest of
joint x. Imports no viser (the session builds the panel's image; the view only shows it).
"""

from __future__ import annotations

import numpy as np

from fi_core.singularity_atlas import Atlas

DECADES = 3.0
"""The colour scale spans this many decades of σ_min below the atlas's largest value."""
MARK = (255, 255, 255)
"""Colour of the cells on a singular curve."""
_VIRIDIS = np.array(
    [(68, 1, 84), (72, 40, 120), (62, 74, 137), (49, 104, 142), (38, 130, 142), (31, 158, 137),
     (53, 183, 121), (109, 205, 89), (180, 222, 44), (253, 231, 37)],
    dtype=float,
)  # fmt: skip
"""Ten stops of matplotlib's viridis (dark: small σ_min, yellow: large), so the session needs no matplotlib."""


def log_scale(atlas: Atlas) -> tuple[np.ndarray, float, float]:
    """(values in [0, 1] (ny, nx), low, high): log10 σ_min between ``high - DECADES`` and the largest."""
    s = np.asarray(atlas.sigma_min, dtype=float)
    high = float(np.log10(max(float(np.max(s)), 1e-300)))
    low = high - DECADES
    with np.errstate(divide="ignore"):
        values = (np.log10(np.maximum(s, 1e-300)) - low) / DECADES
    return np.clip(values, 0.0, 1.0), low, high


def heat_rgb(atlas: Atlas, cell_pixels: int = 1) -> np.ndarray:
    """(ny·p, nx·p, 3) uint8 heat map of the atlas, ``p = cell_pixels`` pixels per cell, singular cells white."""
    values, _, _ = log_scale(atlas)
    x = values * (len(_VIRIDIS) - 1)
    i = np.minimum(x.astype(int), len(_VIRIDIS) - 2)
    t = (x - i)[..., None]
    rgb = (1 - t) * _VIRIDIS[i] + t * _VIRIDIS[i + 1]
    rgb[atlas.singular] = MARK
    image = rgb[::-1].astype(np.uint8)  # row 0: the largest y
    p = int(cell_pixels)
    return np.repeat(np.repeat(image, p, axis=0), p, axis=1) if p > 1 else image
