"""What each teaching and tuning command does to the session: one function per command of
:mod:`app.session.teach_commands`, joined with :data:`app.session.dispatch.HANDLERS` in
:data:`app.session.command_table.HANDLERS`.

As in :mod:`app.session.dispatch`, a bad value raises ``fi_core.InvalidParameterError`` before anything
changes, and :func:`app.session.command_table.apply` shows it on the status line.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

import fi_core as fc
from app.lessons.lesson import PLOTS
from app.session import commands as cmd
from app.session import dispatch, lesson_player, scenario_file, sweep_runner
from app.session import teach_commands as tc
from app.sweep import grid as grid_mod


def _flag(name: str, value: Any) -> bool:
    if not isinstance(value, (bool, np.bool_)):
        raise fc.InvalidParameterError(name, value, "True or False")
    return bool(value)


def _count(name: str, value: Any) -> int:
    """A grid size from a browser's number box (12 or 12.0), validated by the grid."""
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise fc.InvalidParameterError(name, value, f"an integer in [1, {grid_mod.MAX_POINTS}]")
    if isinstance(value, (float, np.floating)) and not (np.isfinite(value) and float(value).is_integer()):
        raise fc.InvalidParameterError(name, value, f"an integer in [1, {grid_mod.MAX_POINTS}]")
    return int(value)


def set_filter_view(s: Any, c: tc.SetFilterView) -> None:
    s.teaching.filter.set_open(_flag("filter view", c.open))


INTRO_TRAJECTORY = "line through singularity"
"""What the first screen plays: every bundled arm's line crosses a singularity within one period."""


def start_intro(s: Any, _: tc.StartIntro) -> None:
    dispatch.set_target_source(s, cmd.SetTargetSource(INTRO_TRAJECTORY))
    s.teaching.begin_intro()


def set_ellipsoids(s: Any, c: tc.SetEllipsoids) -> None:
    s.teaching.ellipsoids.set(c.open, c.kind, c.part)


def compute_atlas(s: Any, c: tc.ComputeAtlas) -> None:
    if s.loading is not None:
        raise fc.InvalidParameterError("atlas", s.loading, "a moment: the robot or case is still loading")
    atlas = s.teaching.atlas
    atlas.compute(s, c.joints, (c.nx, c.ny))
    s.notice = f"atlas: {atlas.frame.text}"


def move_to_atlas_cell(s: Any, c: tc.MoveToAtlasCell) -> None:
    q = s.teaching.atlas.move_to(s, c.cell)
    s.notice = s.leave_case() or s.notice
    s.arms.teleport(q)  # as "Go to preset": every arm there, Theta = 0, the target on the end-effector
    s.target_to_end_effector()
    s.recorder.clear()
    s.notice = f"moved to atlas cell (iy {int(c.cell[0])}, ix {int(c.cell[1])})"


def set_arm_configuration(s: Any, c: tc.SetArmConfiguration) -> None:
    n = s.chain.n_dof
    try:
        q = np.asarray(c.q, dtype=float)
    except (TypeError, ValueError):
        q = np.full(n + 1, np.nan)
    if q.shape != (n,) or not np.all(np.isfinite(q)) or np.any(np.abs(q) > 4 * np.pi):
        raise fc.InvalidParameterError("configuration", c.q, f"{n} finite joint positions within ±4π")
    s.notice = s.leave_case() or s.notice
    s.arms.teleport(q)
    s.target_to_end_effector()
    s.recorder.clear()


def load_scenario(s: Any, c: tc.LoadScenario) -> None:
    import robots

    scenario = scenario_file.parse_scenario(c.content, tuple(robots.available()))
    scenario_file.set_up(s, scenario, _apply_or_raise)
    s.notice = f"scenario: {scenario.data['robot']}" + (" (loading...)" if s.pending else "")


def set_plots(s: Any, c: tc.SetPlots) -> None:
    names = tuple(c.names) if isinstance(c.names, (tuple, list)) else (c.names,)
    for name in names:
        if name not in PLOTS:
            raise fc.InvalidParameterError("plot", name, "one of " + ", ".join(map(repr, PLOTS)))
    s.teaching.choose_plots(names)


def start_sweep(s: Any, c: tc.StartSweep) -> None:
    sweeps = s.teaching.sweeps
    if sweeps.running:
        s.notice = f"a sweep is already running ({sweeps.frame.message}): cancel it or wait"
        return
    if s.loading is not None:
        raise fc.InvalidParameterError("sweep", s.loading, "a moment: the robot or case is still loading")
    duration = None if c.duration is None else dispatch.check_range("sweep duration", c.duration, 1e-3, 20.0)
    scenario = sweep_runner.scenario_from_session(s, duration)
    nx, ny = _count("sweep grid x", c.nx), _count("sweep grid y", c.ny)
    grid = grid_mod.make_grid(scenario.params, str(c.x), str(c.y), shape=(nx, ny))
    sweeps.start(scenario, grid, s.model_version)
    s.notice = f"gain map: {grid_mod.GAINS[grid.x.name].label} x {grid_mod.GAINS[grid.y.name].label}, {nx} x {ny}"


def cancel_sweep(s: Any, _: tc.CancelSweep) -> None:
    s.teaching.sweeps.cancel()


def apply_sweep_cell(s: Any, c: tc.ApplySweepCell) -> None:
    frame = s.teaching.sweeps.frame
    result = frame.result
    if result is None:
        raise fc.InvalidParameterError("gain map cell", c.cell, "a cell of a finished gain map (run one first)")
    if frame.robot_version != s.model_version:
        raise fc.InvalidParameterError("gain map", "of another robot", "a gain map of the robot running now")
    ny, nx = result.grid.shape
    cell = result.best if c.cell is None else c.cell
    if cell is None:
        raise fc.InvalidParameterError("gain map cell", "best", "a map with a cell that did not diverge")
    try:
        iy, ix = (int(i) if float(i).is_integer() else None for i in cell)
    except (TypeError, ValueError):
        iy = ix = None
    if iy is None or ix is None or not (0 <= iy < ny and 0 <= ix < nx):
        raise fc.InvalidParameterError("gain map cell", cell, f"(iy, ix) with iy in [0, {ny - 1}], ix in [0, {nx - 1}]")
    gains = result.gains_at((iy, ix))
    alpha = gains.pop("alpha_f", None)
    if gains:
        dispatch.update_params(s, cmd.UpdateParams(tuple(gains.items())))
    if alpha is not None:
        dispatch.update_obstacle(s, cmd.UpdateObstacle(alpha=alpha))
    shown = ", ".join(f"{grid_mod.GAINS[k].label} = {v:.3g}" for k, v in result.gains_at((iy, ix)).items())
    s.notice = f"applied gain map cell (ix {ix}, iy {iy}): {shown}"


def select_lesson(s: Any, c: tc.SelectLesson) -> None:
    s.teaching.lessons.select(c.lesson, c.step)


def set_up_lesson_step(s: Any, _: tc.SetUpLessonStep) -> None:
    cursor = s.teaching.lessons
    title = cursor.frame.title
    lesson_player.set_up(s, cursor.scene, _apply_or_raise)
    s.notice = f"lesson: {title}" + (" (loading...)" if s.pending else "")
    s.reframe()  # the step's robot, target, path and arrow in view
    if s.pending:  # once its robot or case is installed, the status line says the step is set up

        def done() -> None:
            s.notice = f"lesson: {title}"
            s.reframe()

        lesson_player.after_load(s, done)


def _apply_or_raise(s: Any, command: Any) -> None:
    """Apply one command, letting a rejection raise (a lesson's step either sets up or says why)."""
    handler = HANDLERS.get(type(command)) or dispatch.HANDLERS[type(command)]  # a lesson sets plots too
    handler(s, command)


HANDLERS: dict[type, Callable[[Any, Any], None]] = {
    tc.StartIntro: start_intro,
    tc.SetFilterView: set_filter_view,
    tc.SetPlots: set_plots,
    tc.SetEllipsoids: set_ellipsoids,
    tc.ComputeAtlas: compute_atlas,
    tc.MoveToAtlasCell: move_to_atlas_cell,
    tc.SetArmConfiguration: set_arm_configuration,
    tc.LoadScenario: load_scenario,
    tc.StartSweep: start_sweep,
    tc.CancelSweep: cancel_sweep,
    tc.ApplySweepCell: apply_sweep_cell,
    tc.SelectLesson: select_lesson,
    tc.SetUpLessonStep: set_up_lesson_step,
}
"""Teaching command type -> what it does."""
