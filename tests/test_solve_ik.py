"""fi_core.solve_ik: closed forms on the planar 3R, every reason reached, batch = single, bad inputs refused."""

import math

import numpy as np
import pytest

import fi_core as fc
import robots
from fi_core.ik_result import (
    CONVERGED,
    IK_REASONS,
    JOINT_LIMIT,
    MAX_ITERATIONS,
    OUT_OF_REACH,
    SINGULAR,
    TIME_BUDGET,
)


@pytest.fixture(scope="module")
def planar():
    return robots.load("planar_3r")


@pytest.fixture(scope="module")
def ur5():
    return robots.load("ur5")


def random_poses(robot, count, seed):
    rng = np.random.default_rng(seed)
    lower, upper = np.maximum(robot.lower, -np.pi), np.minimum(robot.upper, np.pi)
    return robot.fk(rng.uniform(lower, upper, (count, robot.n_dof)))


def beyond_reach(robot, factor, direction):
    """A position ``factor`` times the chain's reach bound from its first joint, along ``direction``."""
    kinematics = fc.PointKinematics(robot.chain, len(robot.chain.link_names) - 1, np.zeros(3))
    shoulder = robot.chain.forward(np.zeros(robot.n_dof)).T_world_joint[0, :3, 3]
    direction = np.asarray(direction, dtype=float)
    return shoulder + factor * fc.ik_problem.reach_bound(kinematics) * direction / np.linalg.norm(direction)


# ---------------------------------------------------------------------- closed forms on the planar 3R
def test_planar_reachable_target_is_reached_and_the_reason_says_so(planar):
    target = np.array([1.0, 2.0, 0.0])
    result = fc.solve_ik(planar.chain, target, planar.q_default, task="position")
    assert result.success and result.reason == CONVERGED
    assert np.linalg.norm(planar.fk(result.q)[:3, 3] - target) <= 1e-6
    assert result.position_error == pytest.approx(np.linalg.norm(planar.fk(result.q)[:3, 3] - target), abs=1e-12)
    # The arm moves in the plane: z is a direction the FI cannot invert (σ = 0), and says so.
    assert result.sigma_min == 0.0
    assert np.allclose(np.abs(result.filtered_directions[0]), [0.0, 0.0, 1.0])


def test_planar_boundary_target_ends_stretched_towards_it(planar):
    # |p| = ℓ1 + ℓ2 + ℓ3 = 4: the only solution is the stretched arm, q = (atan2(y, x), 0, 0).
    angle = 0.3
    target = 4.0 * np.array([math.cos(angle), math.sin(angle), 0.0])
    result = fc.solve_ik(planar.chain, target, planar.q_default, task="position")
    assert result.success, result
    assert result.q == pytest.approx([angle, 0.0, 0.0], abs=5e-3)
    # Stretched: the radial direction is filtered as well as z.
    radial = np.array([math.cos(angle), math.sin(angle), 0.0])
    assert max(abs(d @ radial) for d in result.filtered_directions) == pytest.approx(1.0, abs=1e-3)


def test_planar_unreachable_target_is_out_of_reach_at_the_closest_point(planar):
    angle = 1.0
    target = 6.0 * np.array([math.cos(angle), math.sin(angle), 0.0])  # the reach is 4
    result = fc.solve_ik(planar.chain, target, planar.q_default, task="position")
    assert not result.success and result.reason == OUT_OF_REACH
    assert result.position_error == pytest.approx(2.0, abs=1e-3)  # 6 - 4: the closest the arm gets
    assert result.q == pytest.approx([angle, 0.0, 0.0], abs=2e-2)


def test_reach_bound_of_the_planar_arm_is_its_length(planar):
    kinematics = fc.PointKinematics(planar.chain, len(planar.chain.link_names) - 1, np.zeros(3))
    assert fc.ik_problem.reach_bound(kinematics) == pytest.approx(4.0)


def test_reach_bound_holds_over_random_configurations(ur5):
    kinematics = fc.PointKinematics(ur5.chain, len(ur5.chain.link_names) - 1, np.zeros(3))
    bound = fc.ik_problem.reach_bound(kinematics)
    shoulder = ur5.chain.forward(np.zeros(6)).T_world_joint[0, :3, 3]
    reached = np.linalg.norm(random_poses(ur5, 2000, 1)[:, :3, 3] - shoulder, axis=1)
    assert reached.max() <= bound


# ---------------------------------------------------------------------- every reason
def test_every_reason_is_documented():
    assert set(IK_REASONS) == {CONVERGED, MAX_ITERATIONS, TIME_BUDGET, OUT_OF_REACH, SINGULAR, JOINT_LIMIT}
    assert fc.IK_REASONS == IK_REASONS


def test_reason_max_iterations(ur5):
    target = random_poses(ur5, 1, 3)[0]
    result = fc.solve_ik(ur5.chain, target, ur5.q_default, max_iterations=2)
    assert not result.success and result.reason == MAX_ITERATIONS and result.iterations == 2


class StepClock:
    """A clock that advances by one second each time it is read."""

    def __init__(self):
        self.now = 0.0

    def __call__(self):
        self.now += 1.0
        return self.now


def test_reason_time_budget_with_an_injected_clock(ur5):
    target = random_poses(ur5, 1, 3)[0]
    result = fc.solve_ik(ur5.chain, target, ur5.q_default, time_budget=2.5, clock=StepClock())
    # Read once to start (t = 1, deadline 3.5), then once per iteration: t = 2, 3 pass, t = 4 stops.
    assert not result.success and result.reason == TIME_BUDGET and result.iterations == 2


def test_reason_time_budget_in_a_batch(ur5):
    targets = random_poses(ur5, 12, 3)
    result = fc.solve_ik(ur5.chain, targets, ur5.q_default, time_budget=2.5, clock=StepClock())
    assert set(result.reason) == {TIME_BUDGET} and not result.success.any()


def test_reason_out_of_reach_for_a_pose_beyond_reach(ur5):
    T = np.eye(4)
    T[:3, 3] = beyond_reach(ur5, 1.3, [1.0, 0.5, 0.2])
    result = fc.solve_ik(ur5.chain, T, ur5.q_default)
    assert not result.success and result.reason == OUT_OF_REACH
    assert result.searches < 20  # the proof ends the solve: it does not run every search


def test_reason_out_of_reach_for_a_position_at_the_rim_needs_two_searches_that_agree(ur5):
    # Beyond the UR5's true reach (~0.95 m from its first joint) but inside the provable bound (1.24 m): the
    # rim stall must be reproduced by a second search before the verdict.
    shoulder = ur5.chain.forward(np.zeros(6)).T_world_joint[0, :3, 3]
    target = shoulder + 1.1 * np.array([0.6, 0.0, 0.8])
    result = fc.solve_ik(ur5.chain, target, ur5.q_default, task="position")
    assert result.reason == OUT_OF_REACH and result.searches >= 2 and not result.success


def test_reason_singular_when_no_other_search_may_confirm(ur5):
    shoulder = ur5.chain.forward(np.zeros(6)).T_world_joint[0, :3, 3]
    target = shoulder + 1.1 * np.array([0.6, 0.0, 0.8])
    result = fc.solve_ik(ur5.chain, target, ur5.q_default, task="position", searches=1)
    assert result.reason == SINGULAR and not result.success
    # The FI knows why: the remaining error lies along the directions it filters.
    error = target - ur5.fk(result.q)[:3, 3]
    along = sum((d @ error) ** 2 for d in result.filtered_directions)
    assert along >= 0.5 * (error @ error)


def test_reason_joint_limit_and_the_limits_hold(planar):
    limits = fc.JointLimits([-np.pi, -0.1, -0.1], [np.pi, 0.1, 0.1])  # elbows nearly locked straight
    target = np.array([2.0, 1.5, 0.0])  # needs a bent arm
    result = fc.solve_ik(planar.chain, target, planar.q_default, task="position", joint_limits=limits)
    assert not result.success and result.reason == JOINT_LIMIT
    assert np.all(result.q >= limits.lower) and np.all(result.q <= limits.upper)


def test_joint_limits_from_the_chain_are_respected_and_a_reachable_target_is_reached(ur5):
    target = random_poses(ur5, 1, 5)[0]
    result = fc.solve_ik(ur5.chain, target, ur5.q_default, joint_limits=True)
    assert result.success
    assert np.all(result.q >= ur5.lower) and np.all(result.q <= ur5.upper)


# ---------------------------------------------------------------------- success is honest
@pytest.mark.parametrize("tol", [1e-6, (1e-3, 1e-9), (1e-9, 1e-2)])
def test_success_exactly_when_both_tolerances_hold(ur5, tol):
    tol_p, tol_o = (tol, tol) if np.ndim(tol) == 0 else tol
    targets = random_poses(ur5, 6, 7)
    for T in targets:
        result = fc.solve_ik(ur5.chain, T, ur5.q_default, tol=tol, max_iterations=40)
        T_q = ur5.fk(result.q)
        position = np.linalg.norm(T[:3, 3] - T_q[:3, 3])
        R = T[:3, :3] @ T_q[:3, :3].T
        # atan2 of the skew and symmetric parts: acos of the trace alone rounds small angles to ~1e-8 rad
        sine = 0.5 * np.linalg.norm([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])
        angle = math.atan2(sine, (np.trace(R) - 1.0) / 2.0)
        assert result.position_error == pytest.approx(position, abs=1e-12)
        assert result.orientation_error == pytest.approx(angle, abs=1e-12)
        assert result.success == (position <= tol_p and angle <= tol_o)
        assert (result.reason == CONVERGED) == result.success


@pytest.mark.parametrize("method", fc.IK_METHODS)
def test_every_method_reaches_a_nearby_pose(ur5, method):
    q_target = ur5.q_default + 0.3
    result = fc.solve_ik(ur5.chain, ur5.fk(q_target), ur5.q_default, method=method)
    assert result.success and result.reason == CONVERGED


@pytest.mark.parametrize("method", ["dls", "pinv"])
def test_the_baselines_never_claim_an_unreachable_target(ur5, method):
    T = np.eye(4)
    T[:3, 3] = beyond_reach(ur5, 1.3, [0.0, 1.0, 0.3])
    result = fc.solve_ik(ur5.chain, T, ur5.q_default, method=method, max_iterations=200)
    assert not result.success and result.reason in IK_REASONS and result.reason != CONVERGED


def test_ee_point_moves_the_controlled_point(ur5):
    point = np.array([0.0, 0.0, 0.1])
    q_target = ur5.q_default + 0.2
    T = ur5.fk(q_target)
    T_point = T.copy()
    T_point[:3, 3] = T[:3, :3] @ point + T[:3, 3]
    result = fc.solve_ik(ur5.chain, T_point, ur5.q_default, ee_point=point)
    assert result.success
    T_q = ur5.fk(result.q)
    assert np.linalg.norm(T_q[:3, :3] @ point + T_q[:3, 3] - T_point[:3, 3]) <= 1e-6


def test_the_same_call_gives_the_same_answer(ur5):
    target = random_poses(ur5, 1, 11)[0]
    a = fc.solve_ik(ur5.chain, target, ur5.q_default)
    b = fc.solve_ik(ur5.chain, target, ur5.q_default)
    assert np.array_equal(a.q, b.q) and a.iterations == b.iterations


# ---------------------------------------------------------------------- batch = single
def assert_batch_equals_single(robot, targets, **kwargs):
    batch = fc.solve_ik(robot.chain, targets, robot.q_default, **kwargs)
    assert batch.q.shape == (len(targets), robot.n_dof)
    m = 6 if kwargs.get("task", "pose") == "pose" else 3
    assert batch.filtered_directions.shape == (len(targets), m, m)
    for i, target in enumerate(targets):
        one = fc.solve_ik(robot.chain, target, robot.q_default, **kwargs)
        assert batch.reason[i] == one.reason, i
        assert batch.success[i] == one.success
        assert batch.iterations[i] == one.iterations and batch.searches[i] == one.searches
        assert batch.q[i] == pytest.approx(one.q, abs=1e-7)
        assert batch.position_error[i] == pytest.approx(one.position_error, abs=1e-9)
        assert batch.sigma_min[i] == pytest.approx(one.sigma_min, abs=1e-9)
    return batch


def test_batch_of_poses_equals_single_solves(ur5):
    unreachable = np.tile(np.eye(4), (3, 1, 1))
    for T, direction in zip(unreachable, ([1, 0, 0], [0, 1, 1], [-1, 0.2, 0.5]), strict=True):
        T[:3, 3] = beyond_reach(ur5, 1.2, direction)
    targets = np.concatenate((random_poses(ur5, 21, 13), unreachable))  # more than the single-path handoff
    batch = assert_batch_equals_single(ur5, targets)
    assert OUT_OF_REACH in set(batch.reason) and CONVERGED in set(batch.reason)


def test_batch_of_positions_with_limits_equals_single_solves(planar):
    limits = fc.JointLimits([-np.pi, -2.0, -2.0], [np.pi, 2.0, 2.0])
    rng = np.random.default_rng(17)
    targets = np.column_stack((rng.uniform(-4.5, 4.5, (16, 2)), np.zeros(16)))
    batch = assert_batch_equals_single(planar, targets, task="position", joint_limits=limits)
    assert len(set(batch.reason)) >= 2


@pytest.mark.parametrize("method", ["dls", "pinv"])
def test_batch_of_a_baseline_equals_single_solves(ur5, method):
    assert_batch_equals_single(ur5, random_poses(ur5, 10, 19), method=method, max_iterations=60)


def test_batch_takes_one_start_per_target(ur5):
    targets = random_poses(ur5, 10, 23)
    starts = ur5.q_default + np.linspace(-0.1, 0.1, 10)[:, None]
    batch = fc.solve_ik(ur5.chain, targets, starts)
    one = fc.solve_ik(ur5.chain, targets[4], starts[4])
    assert batch.q[4] == pytest.approx(one.q, abs=1e-7) and batch.iterations[4] == one.iterations


# ---------------------------------------------------------------------- bad inputs
@pytest.mark.parametrize(
    ("kwargs", "error", "match"),
    [
        ({"target": np.eye(3)}, fc.ShapeError, r"target.*\(4, 4\)"),
        ({"target": np.zeros((2, 2, 4, 4))}, fc.ShapeError, r"target.*\(B, 4, 4\)"),
        ({"target": np.full((4, 4), np.nan)}, fc.InvalidParameterError, r"target.*finite"),
        ({"target": 2.0 * np.eye(4)}, fc.InvalidParameterError, r"target.*rigid transform"),
        ({"target": np.diag([1.0, 1.0, -1.0, 1.0])}, fc.InvalidParameterError, r"target.*det R = \+1"),
        ({"target": np.zeros(3)}, fc.ShapeError, r"target"),
        ({"task": "orientation"}, fc.InvalidParameterError, r"task.*'position', 'pose'"),
        ({"method": "newton"}, fc.InvalidParameterError, r"method.*'fi', 'dls', 'pinv'"),
        ({"ee_link": "no_such_link"}, fc.InvalidParameterError, r"ee_link.*'no_such_link'.*one of .*ee_link"),
        ({"ee_point": [0.0, 1.0]}, fc.ShapeError, r"ee_point"),
        ({"q0": np.zeros(5)}, fc.ShapeError, r"q0"),
        ({"q0": np.zeros((2, 6))}, fc.ShapeError, r"q0"),
        ({"q0": [np.nan] * 6}, fc.InvalidParameterError, r"q0.*finite"),
        ({"tol": -1.0}, fc.InvalidParameterError, r"tol"),
        ({"tol": (1e-6, 1e-6, 1e-6)}, fc.InvalidParameterError, r"tol.*pair"),
        ({"max_iterations": 0}, fc.InvalidParameterError, r"max_iterations.*>= 1"),
        ({"searches": 1.5}, fc.InvalidParameterError, r"searches"),
        ({"search_iterations": 0}, fc.InvalidParameterError, r"search_iterations"),
        ({"seed": -1}, fc.InvalidParameterError, r"seed"),
        ({"time_budget": 0.0}, fc.InvalidParameterError, r"time_budget"),
        ({"joint_limits": "yes"}, fc.InvalidParameterError, r"joint_limits.*JointLimits of 6 joints"),
        ({"clock": 3.0}, fc.InvalidParameterError, r"clock.*callable"),
        ({"lambda_q": 1.0}, fc.InvalidParameterError, r"gain.*'lambda_q'.*'lambda_p'"),
        ({"gamma": -1.0}, fc.InvalidParameterError, r"gamma"),
        ({"max_step": math.inf}, fc.InvalidParameterError, r"max_step"),
    ],
)
def test_bad_inputs_raise_the_projects_errors_naming_the_argument(ur5, kwargs, error, match):
    args = {"target": ur5.fk(ur5.q_default), "q0": ur5.q_default, **kwargs}
    with pytest.raises(error, match=match):
        fc.solve_ik(ur5.chain, **args)


def test_a_non_rigid_target_in_a_batch_is_named_by_its_index(ur5):
    targets = random_poses(ur5, 3, 29)
    targets[1, :3, :3] *= 1.01
    with pytest.raises(fc.InvalidParameterError, match=r"target\[1\].*rigid"):
        fc.solve_ik(ur5.chain, targets, ur5.q_default)


def test_the_chain_must_be_a_chain(ur5):
    with pytest.raises(fc.InvalidParameterError, match=r"chain.*fi_core.Chain"):
        fc.solve_ik(ur5, ur5.fk(ur5.q_default))


def test_the_errors_are_value_errors_too(ur5):
    with pytest.raises(ValueError):
        fc.solve_ik(ur5.chain, np.eye(3))


# ---------------------------------------------------------------------- the package exports
def test_the_api_is_exported_and_all_is_true():
    for name in ("solve_ik", "IKResult", "IKGains", "IKVelocity", "IK_REASONS", "IK_METHODS"):
        assert name in fc.__all__
    assert all(hasattr(fc, name) for name in fc.__all__)


def test_the_result_is_frozen(ur5):
    result = fc.solve_ik(ur5.chain, ur5.fk(ur5.q_default), ur5.q_default)
    assert result.success and result.iterations == 0  # already there
    with pytest.raises(AttributeError):
        result.success = False
    assert "converged" in repr(result)
