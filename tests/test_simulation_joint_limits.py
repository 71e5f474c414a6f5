"""The joint-limit mode of the closed loop (``SimulationParams.joint_limits`` / ``joint_limit_clamp``) on a
bundled robot: validation, Theta's shape, and a target behind the Panda that drives a joint past its limit.
The one-step oracle, the clamp's guarantee and batch = single are in ``test_simulation_oracle.py``."""

from __future__ import annotations

import numpy as np
import pytest

import fi_core as fc
import robots

TOLERANCE = 1e-9  # rad: what the clamp may overshoot by (rounding)


@pytest.fixture(scope="module")
def panda():
    return robots.load("panda")


def _run(model, method, task, seconds=3.0, **limits):
    """Smallest signed distance to a limit over the run (rad) and the final position error (m)."""
    chain = model.chain
    params = fc.SimulationParams(method=method, task=task, gamma=1e4, joint_speed_limit=2 * np.pi, **limits)
    sim = fc.Simulation(chain, params, q0=model.q_default)
    # Behind the robot at shoulder height: the straight way there takes joint 6 below its lower limit.
    sim.set_reference(fc.StaticPose([-0.5, 0.0, 0.3], sim.current_pose().quat))
    margin = np.inf
    for _ in range(round(seconds / 1e-3)):
        snap = sim.step(1e-3)
        margin = min(margin, float(np.min(np.minimum(snap.q - chain.lower, chain.upper - snap.q))))
    return margin, float(snap.position_error_norm)


@pytest.mark.parametrize("method", ["fi", "pinv", "dls"])
def test_without_the_mode_the_panda_crosses_a_limit(panda, method):
    margin, error = _run(panda, method, "position")
    assert margin < -0.5 and error < 1e-3  # it reaches the target by going 0.5 rad past a limit


@pytest.mark.parametrize("method", ["fi", "pinv", "dls"])
def test_the_objective_keeps_the_redundant_panda_inside_its_limits(panda, method):
    # 3 position rows + the limit row on 7 joints: the FI (eq. 24 on K+) and the baselines on K+ find a way
    # that respects the limits.
    margin, _ = _run(panda, method, "position", joint_limits=fc.JointLimits.from_chain(panda.chain))
    assert margin > 0.0


@pytest.mark.parametrize("method", ["fi", "pinv", "dls", "transpose"])
def test_the_clamp_keeps_every_method_within_the_limits_even_for_a_pose_task(panda, method):
    limits = fc.JointLimits.from_chain(panda.chain, gain=1e-3)  # a weak objective: the clamp does the work
    free, _ = _run(panda, method, "pose", seconds=2.0, joint_limits=limits)
    clamped, _ = _run(panda, method, "pose", seconds=2.0, joint_limits=limits, joint_limit_clamp=True)
    if method != "transpose":
        assert free < -0.1  # the weak objective alone does not hold the joint
    assert clamped >= -TOLERANCE


def test_theta_gets_one_more_column_and_restarts_when_the_limit_row_comes_and_goes(panda):
    chain = panda.chain
    sim = fc.Simulation(chain, fc.SimulationParams(task="position", gamma=1e4), q0=panda.q_default)
    sim.set_reference(fc.StaticPose(sim.current_pose().position + 0.02))
    for _ in range(20):
        sim.step(1e-3)
    assert sim.theta.shape == (7, 3) and sim.theta.any()
    limits = fc.JointLimits.from_chain(chain)
    sim.set_params(sim.params.replace(joint_limits=limits))
    assert sim.theta.shape == (7, 4) and not sim.theta.any()
    sim.step(1e-3)
    theta = sim.theta
    sim.set_params(sim.params.replace(joint_limit_clamp=True))  # same shape: Theta carries over
    np.testing.assert_array_equal(sim.theta, theta)
    sim.set_params(sim.params.replace(joint_limits=None, joint_limit_clamp=False))
    assert sim.theta.shape == (7, 3) and not sim.theta.any()


def test_continuous_joints_contribute_nothing():
    # A URDF "continuous" joint is a revolute joint with infinite limits (robots.urdf_loader).
    T_tip = np.eye(4)
    T_tip[0, 3] = 1.0
    joints = [
        fc.Joint("spin", "revolute", "base", "l1", np.eye(4), [0, 0, 1]),
        fc.Joint("tip", "fixed", "l1", "ee", T_tip),
    ]
    chain = fc.Chain(joints)
    limits = fc.JointLimits.from_chain(chain)
    assert limits.lower[0] == -np.inf and limits.upper[0] == np.inf
    params = fc.SimulationParams(method="pinv", position_axes=(0, 1), joint_limits=limits, joint_limit_clamp=True)
    sim = fc.Simulation(chain, params, fc.StaticPose([-1.0, -0.1, 0.0]), q0=[3.0])
    for _ in range(2000):
        snap = sim.step(1e-3)
    assert snap.f_limits == 0.0 and not snap.K_aug[-1].any() and snap.limit_margin == np.inf
    assert sim.q[0] > np.pi + 0.05  # free to turn past pi (to 2 pi - 3.04)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"joint_limits": (0.0, 1.0)}, r"invalid joint_limits=\(0\.0, 1\.0\): expected an fi_core.JointLimits or None"),
        ({"joint_limit_clamp": 1}, r"invalid joint_limit_clamp=1: expected True or False"),
        ({"joint_limit_clamp": True}, r"invalid joint_limit_clamp=True: expected False, or True together with"),
    ],
)
def test_params_validation(kwargs, match):
    with pytest.raises(fc.InvalidParameterError, match=match):
        fc.SimulationParams(**kwargs)


def test_simulation_refuses_limits_of_another_robot(panda):
    limits = fc.JointLimits([-1.0] * 6, [1.0] * 6)
    params = fc.SimulationParams(joint_limits=limits)
    match = r"invalid joint_limits='limits of 6 joints': expected limits of 7 joints, one per joint of panda_joint1"
    with pytest.raises(fc.InvalidParameterError, match=match):
        fc.Simulation(panda.chain, params)
    sim = fc.Simulation(panda.chain, fc.SimulationParams())
    with pytest.raises(fc.InvalidParameterError, match=match):
        sim.set_params(params)
    assert sim.params.joint_limits is None  # a rejected swap changes nothing
