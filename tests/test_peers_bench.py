"""The side-by-side benchmark's own machinery (benchmarks/peers.py), without any peer library installed.

The peers are the optional ``bench`` extra; these tests use only fi-demo's dependencies: fake adapters
stand in for a peer that disagrees, a module name that cannot exist stands in for one that is missing.
"""

import xml.etree.ElementTree as ET

import numpy as np
import pytest

import robots
from benchmarks import peer_fi_demo as ours
from benchmarks import peer_models as pm
from benchmarks import peers

MISSING = "fi_demo_no_such_peer_library"


@pytest.fixture(scope="module")
def ur5():
    return robots.load("ur5")


class FakeClock:
    """A clock that advances only when a case runs, by that case's cost."""

    def __init__(self):
        self.now = 0.0
        self.calls = []

    def case(self, name, cost):
        def run():
            self.calls.append(name)
            self.now += cost

        return run


def test_interleaved_medians_alternates_blocks_and_reports_per_call_medians():
    clock = FakeClock()
    cases = {"A": clock.case("A", 2e-6), "B": clock.case("B", 5e-6)}
    times = peers.interleaved_medians(cases, repeats=3, block=2, clock=lambda: clock.now)
    assert times == pytest.approx({"A": 2.0, "B": 5.0})  # µs per call
    assert clock.calls == ["A", "A", "B", "B"] * 4  # one warm-up round, then three timed rounds, interleaved


def test_interleaved_medians_drops_a_case_that_raises_and_keeps_the_others():
    clock = FakeClock()

    def broken():
        raise RuntimeError("solver exploded")

    failures = {}
    times = peers.interleaved_medians(
        {"ok": clock.case("ok", 1e-6), "broken": broken}, 2, 1, clock=lambda: clock.now, failures=failures
    )
    assert times == pytest.approx({"ok": 1.0})
    assert failures == {"broken": "failed: RuntimeError: solver exploded"}


def test_try_import_turns_a_missing_library_into_a_reason():
    module, reason = pm.try_import(MISSING)
    assert module is None
    assert reason.startswith("not installed: ModuleNotFoundError") and MISSING in reason


def test_a_missing_library_becomes_a_table_row(monkeypatch, ur5):
    monkeypatch.setattr(pm, "DISTRIBUTIONS", {MISSING: "no-such-dist"})
    monkeypatch.setattr(peers, "KINEMATICS", {"Ghost": (MISSING, None)})
    monkeypatch.setattr(peers, "QP_LIBRARIES", {"GhostQP": ("Ghost", (MISSING,))})
    bench = peers.load_bench({"ur5": ur5})
    assert bench.status("Ghost", "ur5").startswith("not installed: ModuleNotFoundError")
    assert bench.status("GhostQP", "ur5").startswith("not installed")
    rows = peers.fk_rows(bench, {"ur5": ur5}, repeats=1, block=1)
    assert rows[1][:3] == ["Ghost", "not installed", ""]
    assert rows[0][0] == "fi-demo" and float(rows[0][2]) == 1.0


class Distorted(ours.Kinematics):
    """fi-demo's kinematics with one deliberate convention error."""

    def __init__(self, robot, how):
        super().__init__(robot)
        self.how = how

    def pose_jacobian(self):
        T, J = super().pose_jacobian()
        if self.how == "local":  # a body-frame Jacobian reported as world-aligned
            return T, pm.world_to_local(T, J)
        if self.how == "angular first":
            return T, np.vstack((J[3:], J[:3]))
        if self.how == "joint order":
            return T, J[:, ::-1]
        if self.how == "nan":
            return T, J * np.nan
        if self.how == "tiny":
            return T, J + 1e-9
        return T, J


@pytest.mark.parametrize("how", ["local", "angular first", "joint order", "nan", "tiny"])
def test_check_agreement_refuses_a_library_that_disagrees(ur5, how):
    bench = peers.Bench(
        kinematics={("Good", "ur5"): ours.Kinematics(ur5), ("Bad", "ur5"): Distorted(ur5, how)},
        problems={("pink", "ur5"): "not installed", ("mink", "ur5"): "not installed"},
    )
    peers.check_agreement(bench, {"ur5": ur5}, count=3)
    assert bench.ok("Good", "ur5") and bench.deviation[("Good", "ur5")] == 0.0
    assert bench.status("Bad", "ur5").startswith("refused: pose/Jacobian differ from ours by")


def test_check_agreement_refuses_a_qp_peer_whose_kinematics_library_disagrees(ur5):
    bench = peers.Bench(kinematics={("Pinocchio", "ur5"): Distorted(ur5, "tiny")}, problems={("mink", "ur5"): "x"})
    bench.modules.update(pink=None, pinocchio=None)  # never reached: the loop cannot be built and says so
    peers.check_agreement(bench, {"ur5": ur5}, count=1)
    assert bench.status("Pinocchio", "ur5").startswith("refused")
    assert not bench.ok("pink", "ur5")


def test_peer_urdf_keeps_our_chain_and_nothing_else_that_moves(tmp_path):
    panda = robots.load("panda")
    text = pm.peer_urdf_xml(panda.urdf_path, panda.joint_names, mujoco=True)
    root = ET.fromstring(text)
    assert not root.findall(".//visual") and not root.findall(".//collision") and not root.findall(".//mimic")
    movable = [j.get("name") for j in root.iter("joint") if j.get("type") != "fixed"]
    assert tuple(movable) == panda.joint_names  # the fingers became fixed joints
    assert root.find("mujoco/compiler").get("fusestatic") == "false"
    # The same robot: our loader reads the peers' copy into the same chain.
    path = tmp_path / "panda_peer.urdf"
    path.write_text(text)
    copy = robots.load(path, ee_link=panda.ee_link)
    q = panda.q_default + 0.1
    assert copy.joint_names == panda.joint_names
    np.testing.assert_allclose(copy.fk(q), panda.fk(q), atol=1e-15)


def test_pose_error_resolves_tiny_angles_and_takes_the_worse_of_position_and_angle():
    T = np.eye(4)
    angle = 3e-9  # arccos((tr R - 1) / 2) would round this to 0 or to ~1e-8
    c, s = np.cos(angle), np.sin(angle)
    R = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    assert pm.pose_error(T, np.zeros(3), R) == pytest.approx(angle, rel=1e-12)
    assert pm.pose_error(T, np.array([0.0, 3e-6, 4e-6]), R) == pytest.approx(5e-6, rel=1e-12)


def test_fi_demo_ik_reaches_the_tolerance_it_reports(ur5):
    q_target = ur5.q_default + np.array([0.3, -0.2, 0.25, 0.1, -0.3, 0.2])
    T_target = ur5.fk(q_target)
    result = ours.ik_solve(ur5, T_target, "fi", tol=1e-9)
    T = ur5.fk(result.q)
    assert result.converged and 1 <= result.iterations < 20
    assert pm.pose_error(T_target, T[:3, 3], T[:3, :3]) <= 1e-9


def test_markdown_pads_every_line_to_the_same_width():
    text = peers.markdown(["name", "µs"], [["fi-demo", "51.8"], ["a longer name", "7"]])
    lines = text.splitlines()
    assert len({len(line) for line in lines}) == 1
    assert lines[1].startswith("|---") and lines[1].endswith(":|")
    assert lines[3].startswith("| a longer name |")
