"""``atlas.png``: the singularity atlas as a heat map of log10 σ_min with the singular cells marked."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from app.atlas.image import log_scale
from fi_core.singularity_atlas import Atlas


def plot_atlas(atlas: Atlas, robot: str, joint_names: tuple[str, ...], path: Path) -> None:
    """Draw the atlas into ``path`` (PNG)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    _, low, high = log_scale(atlas)
    jx, jy = atlas.joints
    fig, ax = plt.subplots(figsize=(6.4, 5.2), dpi=110)
    with np.errstate(divide="ignore"):
        shown = np.clip(np.log10(np.maximum(atlas.sigma_min, 1e-300)), low, high)
    extent = (atlas.x[0], atlas.x[-1], atlas.y[0], atlas.y[-1])
    image = ax.imshow(shown, origin="lower", extent=extent, aspect="auto", cmap="viridis", interpolation="nearest")
    iy, ix = np.nonzero(atlas.singular)
    ax.scatter(atlas.x[ix], atlas.y[iy], s=2, c="white", marker="s", linewidths=0, label="singular (σ_min → 0)")
    ax.set_xlabel(f"q{jx + 1} {joint_names[jx]} [rad]")
    ax.set_ylabel(f"q{jy + 1} {joint_names[jy]} [rad]")
    ax.set_title(f"{robot}: σ_min of the {atlas.task} Jacobian, {len(atlas.x)} × {len(atlas.y)} cells")
    fig.colorbar(image, ax=ax, label="log10 σ_min [m/rad on position rows]")
    ax.legend(loc="upper right", fontsize=8, framealpha=0.7)
    fig.tight_layout()
    fig.savefig(path, format="png")
    plt.close(fig)
