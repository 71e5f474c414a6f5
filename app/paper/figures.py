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


def _label_plane(ax, plane, units, title=None, **title_kw):
    ax.set_xlabel(f"{_AXES[plane[0]]} ({units})")
    ax.set_ylabel(f"{_AXES[plane[1]]} ({units})")
    if title is not None:
        ax.set_title(title, **title_kw)


def _plot_xy(ax, points, plane, *fmt, **kw):
    """(T, 3) points projected on ``plane``."""
    return ax.plot(points[..., plane[0]], points[..., plane[1]], *fmt, **kw)


def _plot_paths(ax, results, plane, **kw):
    """Every run's controlled point on ``plane``, in its colour."""
    for i, r in enumerate(results):
        _plot_xy(ax, r.position, plane, color=_color(r.label, i), label=r.label, **kw)


def _mark_divergence(ax, result):
    if result.diverged and result.stopped_at is not None:
        ax.axvline(result.stopped_at, color=_color(result.label, 0), linestyle=":", linewidth=1)


def _semilogy_positive(ax, t, y, **kw):
    ax.semilogy(t, np.maximum(y, 1e-12), **kw)


def _peak_speed(result) -> np.ndarray:
    """(T,) max_i |q_dot_i|, rad/s."""
    return np.max(np.abs(result.q_dot), axis=1)


def _time_panel(ax, results, values, ylabel, title, *, log=False, diverged=False, fontsize=8):
    """One curve per run of ``values(run)`` over time; ``diverged`` marks where a run was stopped."""
    for i, r in enumerate(results):
        style = {"color": _color(r.label, i), "label": r.label, "lw": 1}
        if log:
            _semilogy_positive(ax, r.t, values(r), **style)
        else:
            ax.plot(r.t, values(r), **style)
        if diverged:
            _mark_divergence(ax, r)
    ax.set_xlabel("t (s)")
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    ax.legend(fontsize=fontsize)


def _draw_arm(ax, setup, q, plane, label=None, **kw):
    """The chain's joint origins at q, projected on ``plane``, as a polyline."""
    state = setup.chain.forward(q)
    pts = state.T_world_joint[:, :3, 3]
    T = state.T_world_link[setup.chain.link_index(setup.ee_link)]
    pts = np.vstack((pts, T[:3, :3] @ setup.ee_point + T[:3, 3]))
    style = {"color": "0.5", "marker": "o", "ms": 3, "lw": 2, "alpha": 0.6, **kw}
    _plot_xy(ax, pts, plane, label=label, **style)


def _dls_title(params, units) -> str:
    return f"DLS δ = {_g(params.dls_delta)} {units}², w0 = {_g(params.dls_w0)} {units}³"


# ---------------------------------------------------------------------------------------------- Case I
def plot_case1(results: Sequence, out: Path) -> list[Path]:
    setup = results[0].setup
    u, plane = setup.units, setup.plane
    reach = setup.reach
    fig, axs = plt.subplots(2, 3, figsize=(16, 9))
    fi = next((r.setup.params for r in results if r.setup.params.method == "fi"), setup.params)
    fig.suptitle(
        f"{setup.title} (lengths in {u}; Γ = {_g(fi.gamma)} I, Λ = {_g(setup.params.lambda_p)} I, "
        f"{_dls_title(setup.params, u)})"
    )
    ref = results[0].reference

    ax = axs[0, 0]
    _plot_xy(ax, ref, plane, **_REF_STYLE)
    _plot_paths(ax, results, plane, lw=1)
    ax.axvline(reach.center[plane[0]], color="gray", linestyle=":", linewidth=1, label="shoulder (joint-1) axis")
    _draw_arm(ax, setup, results[0].q[0], plane, label="arm at t = 0")
    ax.set_aspect("equal", adjustable="datalim")
    _label_plane(ax, plane, u, f"(a) wrist centre in the arm's plane ({_AXES[plane[0]]}{_AXES[plane[1]]})")
    ax.legend(loc="lower left", fontsize=8)

    # Top view around the axis: the deviation at the crossings is across the arm's plane.
    ax = axs[0, 1]
    top = tuple(sorted((3 - sum(plane), plane[0])))
    cx, cy = reach.center[top[0]], reach.center[top[1]]
    span = 4.0 * _CM[u]  # a 4 cm neighbourhood of the axis
    _plot_xy(ax, ref, top, **_REF_STYLE)
    _plot_paths(ax, results, top, lw=1)
    ax.plot(cx, cy, "k+", markersize=12, label="shoulder axis")
    ax.set_xlim(cx - span, cx + span)
    ax.set_ylim(cy - span, cy + span)
    ax.set_aspect("equal")
    _label_plane(ax, top, u, "(b) top view near the shoulder axis")
    ax.legend(loc="upper right", fontsize=8)

    _time_panel(axs[0, 2], results, lambda r: r.q[:, 0], "q1 (rad)", "(c) waist joint q1")
    w0 = setup.params.dls_w0
    axs[1, 0].axhline(w0, color="tab:orange", linestyle="--", lw=0.8, label=f"DLS w0 = {w0:g} {u}³")
    _time_panel(
        axs[1, 0], results, lambda r: r.manipulability, f"w = √det(K Kᵀ) ({u}³)", "(d) manipulability", log=True
    )
    _time_panel(
        axs[1, 1],
        results,
        lambda r: r.error_norm,
        f"‖e_p‖ ({u})",
        "(e) norm of the position error",
        log=True,
        diverged=True,
    )
    axs[1, 1].set_ylim(1e-5, None)
    _time_panel(
        axs[1, 2], results, _peak_speed, "max_i |q̇_i| (rad/s)", "(f) largest joint speed", log=True, diverged=True
    )
    axs[1, 2].set_ylim(1e-2, None)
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


def _boundary(setup, ref) -> np.ndarray:
    """(400, 3) the workspace boundary at the reference's height: a circle of radius sqrt(R^2 - h^2)."""
    reach, plane = setup.reach, setup.plane
    up = 3 - sum(plane)
    h = float(np.mean(ref[:, up] - reach.center[up]))
    rad = np.sqrt(max(reach.outer**2 - h**2, 0.0))
    a = np.linspace(0, 2 * np.pi, 400)
    circle = np.repeat(reach.center[None], len(a), axis=0)
    circle[:, plane[0]] += rad * np.cos(a)
    circle[:, plane[1]] += rad * np.sin(a)
    return circle


def _case2_overview(ax, results, boundary, transitions):
    """(a) the whole circle, the workspace boundary and the transition points."""
    setup, ref = results[0].setup, results[0].reference
    u, plane = setup.units, setup.plane
    _plot_xy(ax, ref, plane, **_REF_STYLE)
    _plot_xy(ax, boundary, plane, color="gray", lw=1, label="workspace boundary")
    _plot_paths(ax, results, plane, lw=1)
    for k in transitions:
        _plot_xy(ax, ref[k], plane, "ks", markersize=5, markerfacecolor="none")
    ax.set_aspect("equal", adjustable="box")
    ref_lo, ref_hi = ref[:, list(plane)].min(0), ref[:, list(plane)].max(0)
    pad = 0.15 * (ref_hi - ref_lo).max()
    ax.set_xlim(ref_lo[0] - pad, ref_hi[0] + pad)
    ax.set_ylim(ref_lo[1] - pad, ref_hi[1] + pad)
    _label_plane(ax, plane, u, "(a) wrist centre in the horizontal plane")
    ax.legend(fontsize=7, loc="lower left")


def _case2_zoom(ax, results, boundary, k, name):
    """(b)/(c) the neighbourhood of the transition point at step ``k``."""
    base = results[0]
    setup, ref = base.setup, base.reference
    plane = setup.plane
    window = (base.t >= base.t[k] - 0.6) & (base.t <= base.t[k] + 1.2)
    _plot_xy(ax, ref[window], plane, **_REF_STYLE)
    span = np.ptp(ref[window][:, list(plane)], axis=0).max()
    for i, r in enumerate(results):
        if len(r.t) > k:
            _plot_xy(ax, r.position[window[: len(r.t)]], plane, color=_color(r.label, i), label=r.label)
    _plot_xy(ax, boundary, plane, color="gray", lw=1)
    _plot_xy(ax, ref[k], plane, "ks", markerfacecolor="none", label="transition point")
    c = ref[k, list(plane)]
    ax.set_xlim(c[0] - span, c[0] + span)
    ax.set_ylim(c[1] - span, c[1] + span)
    ax.set_aspect("equal", adjustable="box")
    kind = "leaves" if base.margin[k] < 0 else "returns"
    _label_plane(ax, plane, setup.units, f"{name}: reference {kind} at t = {base.t[k]:.2f} s", fontsize=10)
    ax.legend(fontsize=7)


def plot_case2(results: Sequence, out: Path) -> list[Path]:
    setup = results[0].setup
    u = setup.units
    base = results[0]
    fig = plt.figure(figsize=(15, 9))
    gs = fig.add_gridspec(2, 3)
    fig.suptitle(
        f"{setup.title} (lengths in {u}; Λ = {_g(setup.params.lambda_p)} I; {_dls_title(setup.params, u)}; "
        "shaded: reference outside the workspace)"
    )
    boundary = _boundary(setup, base.reference)
    transitions = _transition_points(base)
    _case2_overview(fig.add_subplot(gs[0, 0]), results, boundary, transitions)
    names = ("(b) leaving the workspace", "(c) coming back")
    for j, (k, name) in enumerate(zip(transitions, names, strict=False)):  # a run may cross fewer than twice
        _case2_zoom(fig.add_subplot(gs[0, 1 + j]), results, boundary, k, name)

    ax = fig.add_subplot(gs[1, 0])
    _shade_outside(ax, base)
    excess = np.where(base.margin < 0, -base.margin, 0.0)
    ax.plot(base.t, excess, color="gray", lw=1, label="distance of the reference beyond reach")
    _time_panel(
        ax,
        results,
        lambda r: r.error_norm,
        f"‖e_p‖ ({u})",
        "(d) norm of the position error (pinv clipped)",
        diverged=True,
        fontsize=7,
    )
    ax.set_ylim(0, 2.0 * max(float(np.max(excess)), 1e-9))
    panels = (
        (_peak_speed, "max_i |q̇_i| (rad/s)", "(e) largest joint speed", True),
        (lambda r: r.manipulability, f"w ({u}³)", "(f) manipulability", False),
    )
    for col, (values, ylabel, title, diverged) in enumerate(panels, start=1):
        ax = fig.add_subplot(gs[1, col])
        _shade_outside(ax, base)
        _time_panel(ax, results, values, ylabel, title, log=True, diverged=diverged, fontsize=7)
    fig.tight_layout()
    return [_save(fig, out / "case2.png")]


# ---------------------------------------------------------------------------------------------- Case III
def plot_case3(results: Sequence, out: Path) -> list[Path]:
    """Fig. 7 (error norms per gain pair) and Fig. 8 (the flange's path where the pose is unreachable)."""
    return [_plot_case3_errors(results, out), _plot_case3_paths(results, out)]


def _plot_case3_errors(results: Sequence, out: Path) -> Path:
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
    return _save(fig, out / "case3.png")


def _plot_case3_paths(results: Sequence, out: Path) -> Path:
    # Fig. 8: the unreachable section with position priority and with orientation priority: the flange's
    # path and its tool axis (projected on the horizontal plane; a vertical axis projects to a point).
    setup = results[0].setup
    u, plane = setup.units, setup.plane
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
        pos = r.position[sel]
        _plot_xy(ax, r.reference[sel], plane, **_REF_STYLE)
        _plot_xy(ax, pos, plane, color="tab:blue", label="flange")
        _plot_xy(ax, r.reference[outside], plane, ".", color="0.6", ms=2, label="pose unreachable")
        # The tool axis (z of the end-effector frame) at a few instants, scaled to 5 cm.
        every = max(1, len(sel) // 14)
        axis = fc.quaternion.as_matrix(r.quat[sel[::every]])[:, :, 2] * 5.0 * _CM[u]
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
        title = (
            f"{r.label}: {what}\nmax ‖e_p‖ = {r.summary['max_position_error']:.3g} {u}, "
            f"max ‖e_o‖ = {r.summary['max_orientation_error']:.3g}"
        )
        _label_plane(ax, plane, u, title, fontsize=10)
        ax.legend(fontsize=8, loc="lower center")
    fig.tight_layout()
    return _save(fig, out / "case3_paths.png")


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
    _plot_xy(ax, ref, (0, 1), **_REF_STYLE)
    half = len(r.t) // 2
    for k in np.linspace(0, half, 9).astype(int):
        _draw_arm(ax, setup, r.q[k], (0, 1), alpha=0.35, lw=1.5)
    _plot_xy(ax, r.position, (0, 1), color=_color(r.label, len(results) - 1), label=f"end-effector, {r.label}")
    ax.plot(*obstacle.center[:2], "kx", label="μ")
    ax.set_aspect("equal", adjustable="datalim")
    _label_plane(ax, (0, 1), u, f"(a) the arm during the first pass ({r.label})")
    ax.legend(fontsize=8, loc="lower left")

    # (b) zoom on the obstacle, every alpha_f.
    ax = axs[0, 1]
    lo, hi = obstacle.center[:2] - 0.6 * metre, obstacle.center[:2] + 0.6 * metre
    contours(ax, lo, hi)
    _plot_xy(ax, ref, (0, 1), **_REF_STYLE)
    _plot_paths(ax, results, (0, 1), lw=1.2)
    ax.plot(*obstacle.center[:2], "kx")
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_aspect("equal", adjustable="box")
    _label_plane(ax, (0, 1), u, "(b) end-effector paths and level curves of f / α_f")
    ax.legend(fontsize=8, loc="lower left")

    axs[1, 0].axhline(obstacle.radii[0], color="0.6", linestyle=":", label=f"√D_f = {obstacle.radii[0]:g} {u}")
    _time_panel(
        axs[1, 0],
        results,
        lambda r: fc.distance_to_center(obstacle, r.position),
        f"‖p − μ‖ ({u})",
        "(c) distance of the end-effector to μ",
    )
    _time_panel(
        axs[1, 1], results, lambda r: r.error_norm, f"‖e_p‖ ({u})", "(d) tracking error (the price of the avoidance)"
    )
    fig.tight_layout()
    return [_save(fig, out / "case4.png")]
