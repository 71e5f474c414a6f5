"""Around fi_core.solve_ik: the README's example runs, IKVelocity in a user's loop, benchmarks/ik.py smoke."""

import contextlib
import io
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import fi_core as fc
import robots

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def ur5():
    return robots.load("ur5")


# ---------------------------------------------------------------------- the README's example
def readme_example() -> str:
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    section = text.split("## Use the FI in your code", 1)[1].split("\n## ", 1)[0]
    return re.search(r"```python\n(.*?)```", section, re.S).group(1)


def test_the_readme_example_runs_and_prints_what_it_says():
    code = readme_example()
    assert len(code.strip().splitlines()) <= 16  # a short example
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        exec(compile(code, "README.md", "exec"), {})
    lines = out.getvalue().splitlines()
    assert lines[0].startswith("True converged")
    assert lines[1] == "out of reach"
    assert lines[2] == "[ True False] ['converged' 'out of reach']"


# ---------------------------------------------------------------------- IKVelocity
def test_ik_velocity_in_a_users_loop_reaches_the_target(ur5):
    target = ur5.fk(ur5.q_default + 0.2)
    helper = fc.IKVelocity(ur5.chain, lambda_p=20.0, lambda_o=20.0)
    q, dt = ur5.q_default.copy(), 0.01
    for _ in range(300):
        q = q + dt * helper.compute(q, target, dt)
    T = ur5.fk(q)
    assert np.linalg.norm(T[:3, 3] - target[:3, 3]) < 1e-6
    assert helper.theta.shape == (6, 6)


def test_ik_velocity_batch_equals_single(ur5):
    targets = ur5.fk(ur5.q_default + np.array([[0.1], [-0.2], [0.3]]))
    q = np.tile(ur5.q_default, (3, 1))
    batch = fc.IKVelocity(ur5.chain)
    batch_out = batch.compute(q, targets, 1e-3)
    for i in range(3):
        one = fc.IKVelocity(ur5.chain).compute(q[i], targets[i], 1e-3)
        assert batch_out[i] == pytest.approx(one, abs=1e-9)


def test_ik_velocity_keeps_a_joint_within_its_limits(ur5):
    limits = fc.JointLimits(ur5.lower, ur5.upper)
    q = ur5.q_default.copy()
    q[2] = ur5.upper[2] - 1e-4  # the elbow at its limit, asked to bend further
    target = ur5.fk(np.concatenate((q[:2], [q[2] + 0.5], q[3:])))
    helper = fc.IKVelocity(ur5.chain, joint_limits=limits, lambda_p=50.0, lambda_o=50.0)
    dt = 0.01
    for _ in range(50):
        q = q + dt * helper.compute(q, target, dt)
        assert np.all(q <= ur5.upper + 1e-12) and np.all(q >= ur5.lower - 1e-12)


def test_ik_velocity_rejects_bad_inputs(ur5):
    helper = fc.IKVelocity(ur5.chain)
    with pytest.raises(fc.InvalidParameterError, match="dt"):
        helper.compute(ur5.q_default, np.eye(4), 0.0)
    with pytest.raises(fc.ShapeError, match=r"shape of q: got \(2, 6\), expected \(6,\)"):
        helper.compute(np.zeros((2, 6)), np.eye(4), 1e-3)
    with pytest.raises(fc.InvalidParameterError, match=r"target.*rigid"):
        helper.compute(ur5.q_default, 3.0 * np.eye(4), 1e-3)
    with pytest.raises(fc.InvalidParameterError, match="task"):
        fc.IKVelocity(ur5.chain, task="orientation")


def test_ik_velocity_reset_starts_from_zero(ur5):
    helper = fc.IKVelocity(ur5.chain)
    first = helper.compute(ur5.q_default, ur5.fk(ur5.q_default + 0.1), 1e-3)
    helper.compute(ur5.q_default, ur5.fk(ur5.q_default + 0.1), 1e-3)
    helper.reset()
    assert helper.theta is None
    assert helper.compute(ur5.q_default, ur5.fk(ur5.q_default + 0.1), 1e-3) == pytest.approx(first)


# ---------------------------------------------------------------------- benchmarks/ik.py
def test_benchmark_targets_are_what_they_claim(ur5):
    from benchmarks import ik
    from fi_core.ik_problem import reach_bound

    targets = ik.make_targets(ur5, (3, 3, 3), seed=4)
    rng = np.random.default_rng(0)
    configurations = ik.near_singular_configurations(ur5, 2, rng)
    assert np.all(ik.sigma_min(ur5, configurations) < ik.SINGULAR_SIGMA)
    kinematics = fc.PointKinematics(ur5.chain, len(ur5.chain.link_names) - 1, np.zeros(3))
    shoulder = ur5.chain.forward(np.zeros(6)).T_world_joint[0, :3, 3]
    assert np.all(np.linalg.norm(targets.unreachable[:, :3, 3] - shoulder, axis=1) > reach_bound(kinematics))
    assert targets.reachable.shape == (3, 4, 4) and targets.singular.shape == (3, 4, 4)


def test_benchmark_quick_is_runnable_from_the_repository_root():
    # --no-peers: CI installs [test] only, and the peers' timing is not what a smoke test is for.
    result = subprocess.run(
        [sys.executable, "benchmarks/ik.py", "--quick", "--no-peers"],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=900,
    )
    assert result.returncode == 0, result.stderr
    assert "Goals (this run):" in result.stdout
