"""Paper-style PNG figures of the reproduction (matplotlib, Agg backend, no display needed).

One function per case, each comparing that case's runs like the paper's figure:

* Case I  (Fig. 4): trajectory in the arm's plane, manipulability, position error and joint speeds;
* Case II (Fig. 6): trajectory in the horizontal plane with the workspace boundary, zooms at the
  transition points, errors and joint speeds over time;
* Case III (Figs. 7-8): position and orientation error norms per gain pair, and the flange's path;
* Case IV (Fig. 9): end-effector paths and the objective's level curves, distance to the obstacle.

Every axis says its unit (the runs' ``units``).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # headless: never open a window (CI, SSH)

import matplotlib.pyplot as plt  # after matplotlib.use: the backend must be chosen first
import numpy as np

import fi_core as fc

_AXES = "xyz"
_REF_STYLE = {"color": "black", "linestyle": "--", "linewidth": 1.2, "label": "reference"}
_COLORS = {
    "FI": "tab:blue",
    "FI, Γ = I": "tab:cyan",
    "FI, Γ = 25 I": "tab:blue",
    "DLS": "tab:orange",
    "pinv": "tab:red",
}
_DPI = 110
_CM = {"cm": 1.0, "m": 0.01}
"""One centimetre in each unit."""


def _g(x) -> str:
    """A gain or length for a title: 1, 25, 300, 1e+03, 0.03."""
    return f"{float(np.asarray(x).ravel()[0]):g}"


def _color(label: str, i: int) -> str:
    return _COLORS.get(label, f"C{i}")


def plot_case(name: str, results: Sequence, out: Path) -> list[Path]:
    """Draw the figures of one case into ``out``; returns the files written."""
    plotter = {"case1": plot_case1, "case2": plot_case2, "case3": plot_case3, "case4": plot_case4}[name]
    return plotter(results, Path(out))


def _save(fig, path: Path) -> Path:
    fig.savefig(path, dpi=_DPI)
    plt.close(fig)
    return path


def _plane_labels(plane, units):
    return f"{_AXES[plane[0]]} ({units})", f"{_AXES[plane[1]]} ({units})"


def _mark_divergence(ax, result, y=None):
    if result.diverged and result.stopped_at is not None:
        ax.axvline(result.stopped_at, color=_color(result.label, 0), linestyle=":", linewidth=1)


def _semilogy_positive(ax, t, y, **kw):
    ax.semilogy(t, np.maximum(y, 1e-12), **kw)


def _draw_arm(ax, setup, q, plane, label=None, **kw):
    """The chain's joint origins at q, projected on ``plane``, as a polyline."""
    state = setup.chain.forward(q)
    pts = state.T_world_joint[:, :3, 3]
    T = state.T_world_link[setup.chain.link_index(setup.ee_link)]
    pts = np.vstack((pts, T[:3, :3] @ setup.ee_point + T[:3, 3]))
    style = {"color": "0.5", "marker": "o", "ms": 3, "lw": 2, "alpha": 0.6, **kw}
    ax.plot(pts[:, plane[0]], pts[:, plane[1]], label=label, **style)


# ---------------------------------------------------------------------------------------------- Case I
def plot_case1(results: Sequence, out: Path) -> list[Path]:
    setup = results[0].setup
    u, plane = setup.units, setup.plane
    reach = setup.reach
    fig, axs = plt.subplots(2, 3, figsize=(16, 9))
    fi = next((r.setup.params for r in results if r.setup.params.method == "fi"), setup.params)
    fig.suptitle(
        f"{setup.title} (lengths in {u}; Γ = {_g(fi.gamma)} I, Λ = {_g(setup.params.lambda_p)} I, "
        f"DLS δ = {_g(setup.params.dls_delta)} {u}², w0 = {_g(setup.params.dls_w0)} {u}³)"
    )
    ref = results[0].reference

    ax = axs[0, 0]
    ax.plot(ref[:, plane[0]], ref[:, plane[1]], **_REF_STYLE)
    for i, r in enumerate(results):
        ax.plot(r.position[:, plane[0]], r.position[:, plane[1]], color=_color(r.label, i), label=r.label, lw=1)
    ax.axvline(reach.center[plane[0]], color="gray", linestyle=":", linewidth=1, label="shoulder (joint-1) axis")
    _draw_arm(ax, setup, results[0].q[0], plane, label="arm at t = 0")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel(_plane_labels(plane, u)[0])
    ax.set_ylabel(_plane_labels(plane, u)[1])
    ax.set_title(f"(a) wrist centre in the arm's plane ({_AXES[plane[0]]}{_AXES[plane[1]]})")
    ax.legend(loc="lower left", fontsize=8)

    # Top view around the axis: the deviation at the crossings is across the arm's plane.
    ax = axs[0, 1]
    top = tuple(sorted((3 - sum(plane), plane[0])))
    cx, cy = reach.center[top[0]], reach.center[top[1]]
    span = 4.0 * _CM[u]  # a 4 cm neighbourhood of the axis
    ax.plot(ref[:, top[0]], ref[:, top[1]], **_REF_STYLE)
    for i, r in enumerate(results):
        ax.plot(r.position[:, top[0]], r.position[:, top[1]], color=_color(r.label, i), label=r.label, lw=1)
    ax.plot(cx, cy, "k+", markersize=12, label="shoulder axis")
    ax.set_xlim(cx - span, cx + span)
    ax.set_ylim(cy - span, cy + span)
    ax.set_aspect("equal")
    ax.set_xlabel(f"{_AXES[top[0]]} ({u})")
    ax.set_ylabel(f"{_AXES[top[1]]} ({u})")
    ax.set_title("(b) top view near the shoulder axis")
    ax.legend(loc="upper right", fontsize=8)

    ax = axs[0, 2]
    for i, r in enumerate(results):
        ax.plot(r.t, r.q[:, 0], color=_color(r.label, i), label=r.label, lw=1)
    ax.set_xlabel("t (s)")
    ax.set_ylabel("q1 (rad)")
    ax.set_title("(c) waist joint q1")
    ax.legend(fontsize=8)

    ax = axs[1, 0]
    for i, r in enumerate(results):
        _semilogy_positive(ax, r.t, r.manipulability, color=_color(r.label, i), label=r.label, lw=1)
    w0 = setup.params.dls_w0
    ax.axhline(w0, color="tab:orange", linestyle="--", lw=0.8, label=f"DLS w0 = {w0:g} {u}³")
    ax.set_xlabel("t (s)")
    ax.set_ylabel(f"w = √det(K Kᵀ) ({u}³)")
    ax.set_title("(d) manipulability")
    ax.legend(fontsize=8)

    ax = axs[1, 1]
    for i, r in enumerate(results):
        _semilogy_positive(ax, r.t, r.error_norm, color=_color(r.label, i), label=r.label, lw=1)
        _mark_divergence(ax, r)
    ax.set_xlabel("t (s)")
    ax.set_ylabel(f"‖e_p‖ ({u})")
    ax.set_ylim(1e-5, None)
    ax.set_title("(e) norm of the position error")
    ax.legend(fontsize=8)

    ax = axs[1, 2]
    for i, r in enumerate(results):
        _semilogy_positive(ax, r.t, np.max(np.abs(r.q_dot), axis=1), color=_color(r.label, i), label=r.label, lw=1)
        _mark_divergence(ax, r)
    ax.set_xlabel("t (s)")
    ax.set_ylabel("max_i |q̇_i| (rad/s)")
    ax.set_ylim(1e-2, None)
    ax.set_title("(f) largest joint speed")
    ax.legend(fontsize=8)
    fig.tight_layout()
    return [_save(fig, out / "case1.png")]


# ---------------------------------------------------------------------------------------------- Case II
def _shade_outside(ax, result):
    """Shade the intervals where the reference is out of reach."""
    outside = result.margin < 0
    if not np.any(outside):
        return
    t = result.t
    edges = np.flatnonzero(np.diff(np.concatenate(([0], outside.astype(int), [0]))))
    for a, b in zip(edges[::2], edges[1::2], strict=True):
        ax.axvspan(t[a], t[min(b, len(t) - 1)], color="0.9", zorder=0)


def _transition_points(result) -> list[int]:
    m = result.margin
    inside = m >= 0
    return list(np.flatnonzero(inside[:-1] != inside[1:]) + 1)


def plot_case2(results: Sequence, out: Path) -> list[Path]:
    setup = results[0].setup
    u, plane = setup.units, setup.plane
    base = results[0]
    fig = plt.figure(figsize=(15, 9))
    gs = fig.add_gridspec(2, 3)
    fig.suptitle(
        f"{setup.title} (lengths in {u}; Λ = {_g(setup.params.lambda_p)} I; DLS δ = {_g(setup.params.dls_delta)} "
        f"{u}², w0 = {_g(setup.params.dls_w0)} {u}³; shaded: reference outside the workspace)"
    )
    ax = fig.add_subplot(gs[0, 0])
    ref = base.reference
    ax.plot(ref[:, plane[0]], ref[:, plane[1]], **_REF_STYLE)
    # The workspace boundary at the reference's height: a circle of radius sqrt(R^2 - h^2) about the axis.
    reach = setup.reach
    h = float(np.mean(ref[:, 3 - sum(plane)] - reach.center[3 - sum(plane)]))
    rad = np.sqrt(max(reach.outer**2 - h**2, 0.0))
    a = np.linspace(0, 2 * np.pi, 400)
    cx, cy = reach.center[plane[0]], reach.center[plane[1]]
    ax.plot(cx + rad * np.cos(a), cy + rad * np.sin(a), color="gray", lw=1, label="workspace boundary")
    for i, r in enumerate(results):
        ax.plot(r.position[:, plane[0]], r.position[:, plane[1]], color=_color(r.label, i), label=r.label, lw=1)
    transitions = _transition_points(base)
    for k in transitions:
        ax.plot(ref[k, plane[0]], ref[k, plane[1]], "ks", markersize=5, markerfacecolor="none")
    ax.set_aspect("equal", adjustable="box")
    ref_lo, ref_hi = ref[:, list(plane)].min(0), ref[:, list(plane)].max(0)
    pad = 0.15 * (ref_hi - ref_lo).max()
    ax.set_xlim(ref_lo[0] - pad, ref_hi[0] + pad)
    ax.set_ylim(ref_lo[1] - pad, ref_hi[1] + pad)
    ax.set_xlabel(_plane_labels(plane, u)[0])
    ax.set_ylabel(_plane_labels(plane, u)[1])
    ax.set_title("(a) wrist centre in the horizontal plane")
    ax.legend(fontsize=7, loc="lower left")

    names = {0: "(b) leaving the workspace", 1: "(c) coming back"}
    for j, k in enumerate(transitions[:2]):
        ax = fig.add_subplot(gs[0, 1 + j])
        window = (base.t >= base.t[k] - 0.6) & (base.t <= base.t[k] + 1.2)
        ax.plot(ref[window, plane[0]], ref[window, plane[1]], **_REF_STYLE)
        span = np.ptp(ref[window][:, list(plane)], axis=0).max()
        for i, r in enumerate(results):
            if len(r.t) <= k:
                continue
            wr = window[: len(r.t)]
            ax.plot(r.position[wr, plane[0]], r.position[wr, plane[1]], color=_color(r.label, i), label=r.label)
        ax.plot(cx + rad * np.cos(a), cy + rad * np.sin(a), color="gray", lw=1)
        ax.plot(ref[k, plane[0]], ref[k, plane[1]], "ks", markerfacecolor="none", label="transition point")
        c = ref[k, list(plane)]
        ax.set_xlim(c[0] - span, c[0] + span)
        ax.set_ylim(c[1] - span, c[1] + span)
        ax.set_aspect("equal", adjustable="box")
        ax.set_xlabel(_plane_labels(plane, u)[0])
        ax.set_ylabel(_plane_labels(plane, u)[1])
        kind = "leaves" if base.margin[k] < 0 else "returns"
        ax.set_title(f"{names.get(j, '')}: reference {kind} at t = {base.t[k]:.2f} s", fontsize=10)
        ax.legend(fontsize=7)

    ax = fig.add_subplot(gs[1, 0])
    _shade_outside(ax, base)
    excess = np.where(base.margin < 0, -base.margin, 0.0)
    ax.plot(base.t, excess, color="gray", lw=1, label="distance of the reference beyond reach")
    for i, r in enumerate(results):
        ax.plot(r.t, r.error_norm, color=_color(r.label, i), label=r.label, lw=1)
        _mark_divergence(ax, r)
    ax.set_ylim(0, 2.0 * max(float(np.max(excess)), 1e-9))
    ax.set_xlabel("t (s)")
    ax.set_ylabel(f"‖e_p‖ ({u})")
    ax.set_title("(d) norm of the position error (pinv clipped)")
    ax.legend(fontsize=7)

    ax = fig.add_subplot(gs[1, 1])
    _shade_outside(ax, base)
    for i, r in enumerate(results):
        _semilogy_positive(ax, r.t, np.max(np.abs(r.q_dot), axis=1), color=_color(r.label, i), label=r.label, lw=1)
        _mark_divergence(ax, r)
    ax.set_xlabel("t (s)")
    ax.set_ylabel("max_i |q̇_i| (rad/s)")
    ax.set_title("(e) largest joint speed")
    ax.legend(fontsize=7)

    ax = fig.add_subplot(gs[1, 2])
    _shade_outside(ax, base)
    for i, r in enumerate(results):
        _semilogy_positive(ax, r.t, r.manipulability, color=_color(r.label, i), label=r.label, lw=1)
    ax.set_xlabel("t (s)")
    ax.set_ylabel(f"w ({u}³)")
    ax.set_title("(f) manipulability")
    ax.legend(fontsize=7)
    fig.tight_layout()
    return [_save(fig, out / "case2.png")]


# ---------------------------------------------------------------------------------------------- Case III
def plot_case3(results: Sequence, out: Path) -> list[Path]:
    setup = results[0].setup
    u = setup.units
    fig, axs = plt.subplots(len(results), 1, figsize=(10, 3.0 * len(results)), sharex=True)
    axs = np.atleast_1d(axs)
    fig.suptitle(
        f"{setup.title}: error norms (Γ = {_g(setup.params.gamma)} I, lengths in {u}; shaded: pose unreachable)"
    )
    emax = max(float(np.max(r.error_norm[r.t >= 1.0], initial=0.0)) for r in results)
    omax = max(float(np.max(r.orientation_error_norm[r.t >= 1.0], initial=0.0)) for r in results)
    for j, (ax, r) in enumerate(zip(axs, results, strict=True)):
        _shade_outside(ax, r)
        ax.plot(r.t, r.error_norm, color="tab:blue", label=f"‖e_p‖ ({u})")
        ax.set_ylabel(f"‖e_p‖ ({u})", color="tab:blue")
        ax.set_ylim(0, 1.1 * emax if emax > 0 else 1)
        ax2 = ax.twinx()
        ax2.plot(r.t, r.orientation_error_norm, color="tab:red", label="‖e_o‖")
        ax2.set_ylabel("‖e_o‖ (eq. 34)", color="tab:red")
        ax2.set_ylim(0, 1.1 * omax if omax > 0 else 1)
        ax.set_title(f"({'abc'[j]}) {r.label}", fontsize=10)
    axs[-1].set_xlabel("t (s)")
    fig.tight_layout()
    paths = [_save(fig, out / "case3.png")]

    # Fig. 8: the unreachable section with position priority and with orientation priority: the flange's
    # path and its tool axis (projected on the horizontal plane; a vertical axis projects to a point).
    plane = setup.plane
    fig, axs = plt.subplots(1, 2, figsize=(13, 6))
    fig.suptitle(
        f"{setup.title}: the section where the pose is unreachable (top view, lengths in {u}); arrows: tool axis tilt"
    )
    picks = [results[0], results[-1]]
    for ax, r, what in zip(axs, picks, ("position priority", "orientation priority"), strict=True):
        outside = r.margin < 0
        if np.any(outside):
            idx = np.flatnonzero(outside)
            pad = int(0.4 / setup.dt)
            sel = np.arange(max(idx[0] - pad, 0), min(idx[-1] + pad, len(r.t) - 1) + 1)
        else:
            sel = np.arange(len(r.t))
        ref = r.reference[sel]
        pos = r.position[sel]
        ax.plot(ref[:, plane[0]], ref[:, plane[1]], **_REF_STYLE)
        ax.plot(pos[:, plane[0]], pos[:, plane[1]], color="tab:blue", label="flange")
        ax.plot(
            r.reference[outside, plane[0]],
            r.reference[outside, plane[1]],
            ".",
            color="0.6",
            ms=2,
            label="pose unreachable",
        )
        # The tool axis (z of the end-effector frame) at a few instants, scaled to 5 cm.
        every = max(1, len(sel) // 14)
        R = fc.quaternion.as_matrix(r.quat[sel[::every]])
        axis = R[:, :, 2] * 5.0 * _CM[u]
        p = pos[::every]
        ax.quiver(
            p[:, plane[0]],
            p[:, plane[1]],
            axis[:, plane[0]],
            axis[:, plane[1]],
            angles="xy",
            scale_units="xy",
            scale=1.0,
            color="tab:red",
            width=0.004,
            label="tool axis (5 cm), horizontal part",
        )
        ax.set_aspect("equal", adjustable="datalim")
        ax.set_xlabel(_plane_labels(plane, u)[0])
        ax.set_ylabel(_plane_labels(plane, u)[1])
        ax.set_title(
            f"{r.label}: {what}\nmax ‖e_p‖ = {r.summary['max_position_error']:.3g} {u}, "
            f"max ‖e_o‖ = {r.summary['max_orientation_error']:.3g}",
            fontsize=10,
        )
        ax.legend(fontsize=8, loc="lower center")
    fig.tight_layout()
    paths.append(_save(fig, out / "case3_paths.png"))
    return paths


# ---------------------------------------------------------------------------------------------- Case IV
def plot_case4(results: Sequence, out: Path) -> list[Path]:
    setup = results[0].setup
    u = setup.units
    obstacle = setup.obstacle
    fig, axs = plt.subplots(2, 2, figsize=(13, 10))
    mu, rad = obstacle.center, obstacle.radii[0]
    metre = 100 * _CM[u]
    fig.suptitle(
        f"{setup.title} (3R planar, l = {_g(2 * metre)}, {_g(metre)}, {_g(metre)} {u}; "
        f"Γ = {_g(setup.params.gamma)} I, Λ = {_g(setup.params.lambda_p)} I; "
        f"obstacle μ = ({_g(mu[0])}, {_g(mu[1])}) {u}, D_f = {_g(rad)}² I {u}²)"
    )
    ref = results[0].reference
    levels = [0.05, 0.2, 0.4, 0.6, 0.8]

    def contours(ax, lo, hi):
        gx, gy = np.meshgrid(np.linspace(lo[0], hi[0], 240), np.linspace(lo[1], hi[1], 240))
        d = np.stack((gx, gy, np.zeros_like(gx)), axis=-1) - obstacle.center
        level = np.exp(-np.sum(d * (d @ obstacle.M), axis=-1))  # f / alpha_f at the end-effector
        cs = ax.contour(gx, gy, level, levels=levels, colors="0.55", linewidths=0.8)
        ax.clabel(cs, fontsize=7, fmt="%.2g")

    # (a) the whole arm, stroboscopic, for the largest alpha_f.
    ax = axs[0, 0]
    r = results[-1]
    contours(ax, obstacle.center - 0.7 * metre, obstacle.center + 0.7 * metre)
    ax.plot(ref[:, 0], ref[:, 1], **_REF_STYLE)
    half = len(r.t) // 2
    for k in np.linspace(0, half, 9).astype(int):
        _draw_arm(ax, setup, r.q[k], (0, 1), alpha=0.35, lw=1.5)
    ax.plot(r.position[:, 0], r.position[:, 1], color=f"C{len(results) - 1}", label=f"end-effector, {r.label}")
    ax.plot(*obstacle.center[:2], "kx", label="μ")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel(f"x ({u})")
    ax.set_ylabel(f"y ({u})")
    ax.set_title(f"(a) the arm during the first pass ({r.label})")
    ax.legend(fontsize=8, loc="lower left")

    # (b) zoom on the obstacle, every alpha_f.
    ax = axs[0, 1]
    lo, hi = obstacle.center[:2] - 0.6 * metre, obstacle.center[:2] + 0.6 * metre
    contours(ax, lo, hi)
    ax.plot(ref[:, 0], ref[:, 1], **_REF_STYLE)
    for i, r in enumerate(results):
        ax.plot(r.position[:, 0], r.position[:, 1], color=f"C{i}", label=r.label, lw=1.2)
    ax.plot(*obstacle.center[:2], "kx")
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_aspect("equal", adjustable="box")
    ax.set_xlabel(f"x ({u})")
    ax.set_ylabel(f"y ({u})")
    ax.set_title("(b) end-effector paths and level curves of f / α_f")
    ax.legend(fontsize=8, loc="lower left")

    ax = axs[1, 0]
    for i, r in enumerate(results):
        ax.plot(r.t, fc.distance_to_center(obstacle, r.position), color=f"C{i}", label=r.label)
    ax.axhline(obstacle.radii[0], color="0.6", linestyle=":", label=f"√D_f = {obstacle.radii[0]:g} {u}")
    ax.set_xlabel("t (s)")
    ax.set_ylabel(f"‖p − μ‖ ({u})")
    ax.set_title("(c) distance of the end-effector to μ")
    ax.legend(fontsize=8)

    ax = axs[1, 1]
    for i, r in enumerate(results):
        ax.plot(r.t, r.error_norm, color=f"C{i}", label=r.label)
    ax.set_xlabel("t (s)")
    ax.set_ylabel(f"‖e_p‖ ({u})")
    ax.set_title("(d) tracking error (the price of the avoidance)")
    ax.legend(fontsize=8)
    fig.tight_layout()
    return [_save(fig, out / "case4.png")]
