"""The texts of the panel: the status line and the Simulation folder's readouts, from a frame."""

from __future__ import annotations

import numpy as np

from app.session.frame import Frame

BUSY = "⏳"
"""Starts the status line while something slow is under way (a robot or case loading, meshes being sent)."""


def busy_line(what: str) -> str:
    """The status line's first line while ``what`` is under way."""
    return f"{BUSY} **{what}…** the arms keep running meanwhile"


def loading_text(frame: Frame) -> str | None:
    """What is loading, for the busy line ("Loading the robot 'panda'"), or None."""
    if frame.loading is None:
        return None
    kind, name = frame.loading
    return f"Loading the {kind} {name!r}"


CAPTION_WINDOW = 8.0
"""Seconds of history the caption's speed ratio is taken over: one period of the line at speed 1."""


def speed_ratio(frame: Frame, arm: str, window: float = CAPTION_WINDOW) -> float | None:
    """Peak commanded ‖q̇‖ of ``arm`` over the main arm's in the last ``window`` s (None: nothing to compare)."""
    history = frame.history
    if arm not in frame.arms or arm not in history.buffers:
        return None
    rows = max(2, int(window / history.record_period))
    col = history.column("speed_commanded")
    main, other = history.buffers["main"].last(rows)[:, col], history.buffers[arm].last(rows)[:, col]
    if len(main) < 2 or len(other) < 2 or not (np.all(np.isfinite(main)) and np.all(np.isfinite(other))):
        return None
    return float(np.max(other) / np.max(main)) if np.max(main) > 0.0 else None


def caption(frame: Frame) -> str | None:
    """The first screen's caption (issue 22, item 4): what to watch as the line crosses the singularity, and
    why; None once the user has touched anything."""
    if not frame.intro:
        return None
    main = frame.arms["main"].label.split(" ")[0]
    ratio = speed_ratio(frame, "pinv") if "pinv" in frame.ghosts else None
    if ratio is None or ratio < 10.0:
        seen = "watch pinv (red)" if "pinv" in frame.ghosts else f"{main} stays bounded"
    else:
        seen = f"pinv (red) asks {ratio:,.0f}× {main}'s joint speed"
    return (
        f"**Watch:** at the singularity {seen}: pinv inverts the lost direction (gain 1/σ), {main} filters "
        "it out. _Drag the ball to take over._"
    )


def status_text(frame: Frame) -> str:
    """The status line: a busy line while loading; method, robot, time and RTF; then the near-singular
    warning, the error, a notice."""
    main = frame.arms["main"]
    state = f"RTF {frame.rtf:.2f}" if frame.playing else "paused"
    if frame.playing and frame.resting:
        state = "at rest (waits for a change)"
    loading = loading_text(frame)
    lines = [] if loading is None else [busy_line(loading)]
    lines.append(f"**{main.label}** on {frame.robot.name} · t = {frame.t:.2f} s · {state}")
    intro = caption(frame)
    if intro is not None:
        lines.append(intro)
    if frame.case is not None:
        lines.append(f"Playing the paper's {frame.case}" + (" (simulated in cm)." if frame.units == "cm" else "."))
    if frame.error is not None:
        lines.append(f"**Error:** {frame.error}. Press **Reset** to recover.")
    if frame.warning is not None:
        lines.append(f"**Warning:** {frame.warning}")
    past = frame.joint_limits.margins.get("main", 0.0)
    if past < 0.0:  # a case or a drag can take the arm there: the joint-limit mode is off by default
        fix = "" if frame.joint_limits.enabled else " (Joint limits → Respect joint limits keeps it inside)"
        unit = "rad" if all(j.joint_type != "prismatic" for j in frame.robot.chain.joints) else "rad or m"
        lines.append(f"**Warning:** the main arm is past a joint limit by {-past:.3g} {unit}{fix}")
    diag = main.diagnostics
    if diag is not None:
        limit = frame.params.joint_speed_limit
        clipped = limit is not None and diag.speed_commanded > diag.speed_applied * (1 + 1e-9) + 1e-12
        text = f"‖e_p‖ = {diag.error_position:.3g} m · commanded ‖q̇‖ = {diag.speed_commanded:.3g} rad/s"
        if clipped:
            text += f" (limited to {limit:.3g} per joint)"
        lines.append(text)
    ghosts = [
        f"{frame.arms[g].label} {d.error_position:.3g} m, {d.speed_commanded:.3g} rad/s"
        for g in frame.ghosts
        if (d := frame.arms[g].diagnostics) is not None
    ]
    if ghosts:  # one line for all of them: the panel's last line stays in view at 1280 x 800
        lines.append("ghosts (‖e_p‖, commanded ‖q̇‖): " + " · ".join(ghosts))
    if frame.notice is not None:
        lines.append(f"_{frame.notice}_")
    return "  \n".join(lines)


def rate_text(frame: Frame) -> str:
    """Readouts of the Simulation folder: step rate, real-time factor, cost of a step."""
    if not frame.playing:
        return "paused"
    if frame.resting:
        return "at rest: no steps until the target or a setting changes"
    arms = len(frame.arms)
    slow = " (slower than real time: the machine cannot keep up)" if frame.rtf < 0.98 * frame.time_scale else ""
    return (
        f"{frame.step_rate:.0f} steps/s · RTF {frame.rtf:.2f} (target {frame.time_scale:.2f}){slow}  \n"
        f"{frame.step_cost * 1e6:.0f} µs per step of {arms} arm{'s' if arms > 1 else ''}"
    )
