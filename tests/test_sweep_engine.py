"""The gain-map engine: every cell equals a single-robot Simulation; divergence; score; grid."""

from __future__ import annotations

import subprocess
import sys
import threading

import numpy as np
import pytest

import fi_core as fc
from app.sweep import engine, grid, metrics, scenario


def _single_run(sc: scenario.Scenario, params: fc.SimulationParams) -> dict:
    """A single-robot Simulation of one cell and its statistics, computed here independently of the engine."""
    sim = sc.simulation(params)
    axes = [0, 1, 2] if params.task == "pose" else list(params.position_axes)
    err, u, qd, w, dist, t_fail = [], [], [], [], [], np.nan
    with np.errstate(all="ignore"):  # the diverging gantry overflows before fi_core refuses the step
        for k in range(sc.n_steps):
            try:
                snap = sim.step(sc.dt)
            except fc.FiError:
                t_fail = k * sc.dt
                break
            err.append(np.sqrt(np.sum(np.square(snap.position_error[axes]))))
            u.append(np.max(np.abs(snap.u_command)))
            qd.append(np.max(np.abs(snap.q_dot)))
            w.append(float(snap.manipulability))
            if params.obstacle is not None:
                cp = sc.control_points or fc.ControlPoints((sc.ee_link,), sc.ee_point[None])
                points, _ = sc.chain.point_jacobians(sc.chain.forward(snap.q), cp.links, cp.points)
                dist.append(np.min(np.linalg.norm(points - params.obstacle.center, axis=-1)))
        rms = float(np.sqrt(np.mean(np.square(err))))
    out = {
        "max_position_error": max(err),
        "rms_position_error": rms,
        "max_joint_speed": max(u),
        "max_applied_joint_speed": max(qd),
        "min_manipulability": min(w),
        "q": sim.q,
        "failed_at": t_fail,
    }
    if dist:
        out["min_obstacle_distance"] = min(dist)
    return out


def _check_cells(sc, g, result, cells):
    for cell in cells:
        single = _single_run(sc, engine.cell_params(sc, g, cell))
        for name in result.metrics:
            np.testing.assert_allclose(result.metrics[name][cell], single[name], rtol=1e-9, atol=1e-12, err_msg=name)
        np.testing.assert_allclose(result.final_q[cell], single["q"], rtol=0, atol=1e-9)


@pytest.fixture(scope="module")
def ur5_line():
    return scenario.from_robot("ur5", "line through singularity", duration=0.25)


def test_every_cell_equals_a_single_robot_simulation(ur5_line):
    g = grid.make_grid(ur5_line.params, "gamma", "lambda_p", shape=(3, 2))
    result = engine.run_sweep(ur5_line, g)
    assert result.metrics["max_position_error"].shape == (2, 3)
    assert not result.diverged.any()
    _check_cells(ur5_line, g, result, [(0, 0), (1, 2), (0, 1)])
    # The gains matter: the map is not flat.
    assert np.ptp(result.metrics["max_position_error"]) > 1e-6


def test_lambda_o_cells_and_batches_follow_fi_core(ur5_line):
    g = grid.make_grid(ur5_line.params, "lambda_o", "gamma", shape=(2, 3))
    result = engine.run_sweep(ur5_line, g)
    _check_cells(ur5_line, g, result, [(2, 1), (0, 0)])
    batches = engine.plan_batches(g)
    assert sorted(np.concatenate(batches).tolist()) == list(range(g.size))
    assert grid.is_per_element("lambda_o") and grid.is_per_element("gamma")  # fi_core takes both per robot
    assert len(batches) == 1 and result.runs == 1  # so the whole grid is one batched run


def test_obstacle_sweep_splits_alpha_and_reports_the_closest_approach():
    sc = scenario.from_robot(scenario="case4", duration=0.4)
    g = grid.make_grid(sc.params, "alpha_f", "lambda_p", shape=(2, 2))
    result = engine.run_sweep(sc, g)
    assert "min_obstacle_distance" in result.metrics and result.units["min_obstacle_distance"] == "m"
    _check_cells(sc, g, result, [(0, 0), (1, 1)])
    # alpha_f is one value per Obstacle, lambda_p one per robot: one batched run per alpha_f value.
    assert not grid.is_per_element("alpha_f") and grid.is_per_element("lambda_p")
    assert len(engine.plan_batches(g)) == 2 and result.runs == 2


def _prismatic_scenario() -> scenario.Scenario:
    # An xy gantry: K = I, so with dt = 0.01 s the position error obeys e <- (1 - lambda_p dt) e. Lambda_p =
    # 1000 1/s (lambda_p dt = 10) makes it grow 9x per step until it overflows: fi_core refuses the step.
    joints = [
        fc.Joint("x", "prismatic", "base", "carriage", axis=[1.0, 0.0, 0.0]),
        fc.Joint("y", "prismatic", "carriage", "tool", axis=[0.0, 1.0, 0.0]),
    ]
    chain = fc.Chain(joints)
    params = fc.SimulationParams(method="dls", task="position", position_axes=(0, 1))
    target = fc.StaticPose(np.array([0.1, 0.05, 0.0]), np.array([1.0, 0.0, 0.0, 0.0]))
    return scenario.Scenario(chain, 2, np.zeros(3), np.zeros(2), params, target, 5.0, 0.01, label="gantry")


def test_a_diverged_element_is_marked_and_the_others_finish():
    sc = _prismatic_scenario()
    g = grid.Grid(
        grid.GainAxis("dls_delta", np.array([0.01, 0.02, 0.03]), 0.03, "m²"),
        grid.GainAxis("lambda_p", np.array([1.0, 1000.0]), 5.0, "1/s"),
    )
    result = engine.run_sweep(sc, g)
    np.testing.assert_array_equal(result.diverged, [[False] * 3, [True] * 3])
    assert result.runs > len(engine.plan_batches(g))  # the failing batch was rerun in parts
    _check_cells(sc, g, result, [(0, 0), (0, 2)])
    single = _single_run(sc, engine.cell_params(sc, g, (1, 1)))
    assert np.isfinite(single["failed_at"])
    np.testing.assert_allclose(result.diverged_at[1], single["failed_at"])
    assert np.all(np.isnan(result.diverged_at[0]))
    assert np.all(np.isinf(result.score[1])) and result.best is not None and result.best[0] == 0
    np.testing.assert_allclose(result.metrics["max_position_error"][1, 1], single["max_position_error"], rtol=1e-9)


def test_score_penalises_speed_beyond_the_limit_and_divergence():
    err = np.array([0.01, 0.01, 0.001])
    speed = np.array([1.0, 4.0, 1.0])
    diverged = np.array([False, False, True])
    score = metrics.compute_score(err, speed, diverged, speed_limit=2.0)
    np.testing.assert_allclose(score[:2], [0.01, 0.02])  # twice the limit: the error counts double
    assert score[2] == np.inf


def test_progress_is_monotone_and_cancel_stops(ur5_line):
    g = grid.make_grid(ur5_line.params, shape=(2, 2))
    seen = []
    engine.run_sweep(ur5_line, g, progress=lambda f, m: seen.append(f))
    assert seen[-1] == 1.0 and all(b >= a for a, b in zip(seen, seen[1:], strict=False))
    cancel = threading.Event()

    def progress(fraction, message):
        if fraction > 0.1:
            cancel.set()

    with pytest.raises(engine.SweepCancelledError, match="cancelled"):
        engine.run_sweep(ur5_line, g, progress=progress, cancel=cancel)


# ---------------------------------------------------------------------------------------------- grid
def test_default_grid_is_log_spaced_around_the_current_gains(ur5_line):
    g = grid.make_grid(ur5_line.params)
    assert g.shape == (12, 12) and (g.x.name, g.y.name) == ("gamma", "lambda_p")
    np.testing.assert_allclose(g.x.values[[0, -1]], [1e2, 1e6])
    np.testing.assert_allclose(np.diff(np.log(g.y.values)), np.log(1e4) / 11)
    assert (g.x.unit, g.y.unit) == ("1/(s·m²)", "1/s")
    odd = grid.log_axis("lambda_p", 5.0, 5)
    assert odd[2] == 5.0
    clipped = grid.log_axis("lambda_p", 100.0, 3)  # x 100 would pass LAMBDA_MAX
    assert clipped[-1] == fc.LAMBDA_MAX and clipped[0] == pytest.approx(1.0)


@pytest.mark.parametrize(
    ("x", "y", "match"),
    [
        ("gamma", "gamma", "two different gains"),
        ("nope", "gamma", "invalid gain='nope'"),
        ("dls_delta", "gamma", "needs method 'dls'"),
        ("alpha_f", "gamma", "needs an obstacle"),
    ],
)
def test_bad_axes_are_refused(ur5_line, x, y, match):
    with pytest.raises(fc.InvalidParameterError, match=match):
        grid.make_grid(ur5_line.params, x, y)


def test_lambda_o_needs_the_pose_task():
    sc = scenario.from_robot("ur5", "circle", task="position", duration=0.1)
    with pytest.raises(fc.InvalidParameterError, match="needs the pose task"):
        grid.make_grid(sc.params, "lambda_o", "gamma")


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"name": "lambda_p", "current": 5.0, "points": 0}, "grid points"),
        ({"name": "lambda_p", "current": 5.0, "points": 65}, "grid points"),
        ({"name": "lambda_p", "current": 5.0, "points": 3, "span": 1.0}, "span"),
        ({"name": "dls_w0", "current": 0.0, "points": 3}, "current dls_w0"),
    ],
)
def test_bad_axis_values_are_refused(kwargs, match):
    with pytest.raises(fc.InvalidParameterError, match=match):
        grid.log_axis(**kwargs)


def test_gain_axis_validates_its_values():
    with pytest.raises(fc.InvalidParameterError, match="strictly increasing"):
        grid.GainAxis("gamma", np.array([2.0, 1.0]), 1.0, "1/(s·m²)")
    with pytest.raises(fc.InvalidParameterError, match="1 to 64 values"):
        grid.GainAxis("gamma", np.ones((2, 2)), 1.0, "1/(s·m²)")


def test_units_follow_the_task():
    planar = fc.SimulationParams(task="position", position_axes=(0, 1))
    assert grid.gain_unit("dls_w0", planar) == "m²"
    assert grid.gain_unit("dls_w0", fc.SimulationParams(task="pose")) == "m³"
    assert grid.gain_unit("alpha_f", planar) == "1" and grid.gain_unit("dls_delta", planar) == "m²"
    assert metrics.metric_units(planar)["min_manipulability"] == "m²"


# ---------------------------------------------------------------------------------------------- scenario
def test_scenarios_match_the_app_defaults():
    sc = scenario.from_robot("ur5", "line through singularity")
    assert sc.duration == 8.0 and sc.dt == 1e-3 and sc.params.task == "pose"
    assert sc.params.joint_speed_limit == pytest.approx(2 * np.pi)
    planar = scenario.from_robot("planar_3r", "circle")
    assert planar.params.task == "position" and planar.params.position_axes == (0, 1)
    case = scenario.from_robot(scenario="case1")
    assert case.params.joint_mask == (True, True, True, False, False, False) and case.duration == 10.0
    assert scenario.default_duration(fc.StaticPose(np.zeros(3), np.array([1.0, 0, 0, 0]))) == 5.0


@pytest.mark.parametrize(
    ("kwargs", "error", "match"),
    [
        ({"robot": "r2d2"}, KeyError, "r2d2"),
        ({"scenario": "spiral"}, fc.InvalidParameterError, "invalid scenario='spiral'"),
        ({"task": "twist"}, fc.InvalidParameterError, "invalid task='twist'"),
        ({"method": "magic"}, fc.InvalidParameterError, "invalid method='magic'"),
        ({"duration": 0.0}, fc.InvalidParameterError, "duration"),
        ({"duration": 21.0}, fc.InvalidParameterError, "duration"),
        ({"duration": float("nan")}, fc.InvalidParameterError, "duration"),
        ({"robot": "planar_3r", "task": "pose"}, fc.InvalidParameterError, "planar arm"),
        ({"robot": "ur5", "scenario": "case1"}, fc.InvalidParameterError, "'zebra_zero'"),
        ({"scenario": "case3", "task": "position"}, fc.InvalidParameterError, "fixes its task"),
    ],
)
def test_bad_scenarios_are_refused(kwargs, error, match):
    with pytest.raises(error, match=match):
        scenario.from_robot(**kwargs)


def test_scenario_validates_its_fields(ur5_line):
    import dataclasses

    with pytest.raises(fc.InvalidParameterError, match="duration"):
        dataclasses.replace(ur5_line, duration=-1.0)
    with pytest.raises(fc.InvalidParameterError, match="dt"):
        dataclasses.replace(ur5_line, dt=0.5)
    with pytest.raises(fc.ShapeError, match="q0"):
        dataclasses.replace(ur5_line, q0=np.zeros(5))
    with pytest.raises(fc.InvalidParameterError, match="reference"):
        dataclasses.replace(ur5_line, reference=object())
    with pytest.raises(fc.InvalidParameterError, match="chain"):
        dataclasses.replace(ur5_line, chain="ur5")


def test_the_engine_imports_neither_viser_nor_matplotlib():
    code = (
        "import sys; import app.sweep.engine, app.sweep.job, app.sweep.cli; "
        "print(sorted(m for m in ('viser', 'matplotlib', 'app.session.runner') if m in sys.modules))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"


def _axis(name: str, values: np.ndarray) -> grid.GainAxis:
    return grid.GainAxis(name, values, float(values[0]), "1/s")


@pytest.mark.parametrize(
    ("cell", "named"),
    [((5, 11), ["Γ = 1e+06: the optimum may lie beyond"]), ((0, 4), ["Λ_p = 0.01: the optimum may lie below"]),
     ((0, 11), ["Γ = 1e+06", "Λ_p = 0.01"]), ((5, 6), [])],
)  # fmt: skip
def test_a_best_cell_on_the_grid_edge_gets_a_hint_naming_the_gain_and_side(cell, named):
    g = grid.Grid(_axis("gamma", np.geomspace(1.0, 1e6, 12)), _axis("lambda_p", np.geomspace(0.01, 1e2, 12)))
    hint = g.edge_hint(cell)  # (iy, ix)
    if not named:
        assert hint is None
    else:
        assert hint.endswith("extend the range") and all(n in hint for n in named), hint


def test_an_axis_of_one_value_is_no_edge():
    g = grid.Grid(_axis("gamma", np.array([1e4])), _axis("lambda_p", np.geomspace(0.01, 1e2, 5)))
    assert g.edge_hint((2, 0)) is None
