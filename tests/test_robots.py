"""robots: bundled models and user URDFs against yourdfpy, Jacobians against finite differences, errors."""

from __future__ import annotations

import math
import warnings
from pathlib import Path

import numpy as np
import pytest
import yourdfpy

import fi_core as fc
import robots
from robots import build_models, planar_3r, zebra_zero

BUNDLED = robots.available()


@pytest.fixture(scope="module", params=BUNDLED)
def model(request) -> robots.RobotModel:
    return robots.load(request.param)


@pytest.fixture(scope="module")
def reference_urdfs() -> dict[Path, yourdfpy.URDF]:
    return {}


def reference(cache: dict, path: Path) -> yourdfpy.URDF:
    """An independent yourdfpy parse of the file (scene graph for FK, no meshes)."""
    if path not in cache:
        cache[path] = yourdfpy.URDF.load(str(path), build_scene_graph=True, load_meshes=False)
    return cache[path]


def random_q(model: robots.RobotModel, rng: np.random.Generator, size: int) -> np.ndarray:
    lower = np.where(np.isfinite(model.lower), model.lower, -math.pi)
    upper = np.where(np.isfinite(model.upper), model.upper, math.pi)
    return rng.uniform(lower, upper, size=(size, model.n_dof))


def assert_fk_matches_yourdfpy(model: robots.RobotModel, urdf: yourdfpy.URDF, qs: np.ndarray) -> None:
    for q in qs:
        urdf.update_cfg(dict(zip(model.joint_names, q, strict=True)))
        state = model.chain.forward(q)
        for i, link in enumerate(model.chain.link_names):
            expected = urdf.get_transform(link, urdf.base_link)
            np.testing.assert_allclose(state.T_world_link[i], expected, atol=1e-9, err_msg=link)
        np.testing.assert_allclose(model.fk(q), urdf.get_transform(model.ee_link, urdf.base_link), atol=1e-9)


def rotation_log(R: np.ndarray) -> np.ndarray:
    """Rotation vector of R (angle < pi)."""
    angle = math.acos(np.clip((np.trace(R) - 1) / 2, -1.0, 1.0))
    if angle < 1e-12:
        return np.zeros(3)
    return angle / (2 * math.sin(angle)) * np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])


def finite_difference_jacobian(model: robots.RobotModel, q: np.ndarray, h: float = 1e-6) -> np.ndarray:
    J = np.zeros((6, model.n_dof))
    for k in range(model.n_dof):
        dq = np.zeros(model.n_dof)
        dq[k] = h
        Tp, Tm = model.fk(q + dq), model.fk(q - dq)
        J[:3, k] = (Tp[:3, 3] - Tm[:3, 3]) / (2 * h)
        J[3:, k] = rotation_log(Tp[:3, :3] @ Tm[:3, :3].T) / (2 * h)
    return J


# ---------------------------------------------------------------------- package surface
def test_all_lists_exactly_the_public_names():
    public = {name for name in dir(robots) if not name.startswith("_")}
    modules = {
        "exceptions", "registry", "robot_model", "urdf_checks", "urdf_loader", "urdf_writer", "zebra_zero", "planar_3r"
    }  # fmt: skip
    assert set(robots.__all__) == public - modules - {"build_models"}
    for name in robots.__all__:
        assert getattr(robots, name) is not None


def test_available_lists_the_bundled_robots():
    assert BUNDLED == list(robots.BUNDLED)
    assert {"zebra_zero", "planar_3r", "ur5", "panda", "puma560"} <= set(BUNDLED)


def test_committed_primitive_urdfs_match_their_generators():
    for name, build in build_models.GENERATED.items():
        committed = (robots.MODELS_DIR / name / f"{name}.urdf").read_text(encoding="utf-8")
        assert committed == build(), f"run `python -m robots.build_models` to regenerate {name}"


# ---------------------------------------------------------------------- every bundled robot
def test_fk_matches_yourdfpy(model, reference_urdfs):
    urdf = reference(reference_urdfs, model.urdf_path)
    rng = np.random.default_rng(1)
    qs = np.vstack([random_q(model, rng, 8), model.q_default, *model.presets.values()])
    assert_fk_matches_yourdfpy(model, urdf, qs)


def test_batched_fk_equals_one_by_one(model):
    qs = random_q(model, np.random.default_rng(2), 5)
    batch = model.fk(qs)
    for q, T in zip(qs, batch, strict=True):
        np.testing.assert_allclose(T, model.fk(q), atol=1e-12)


def test_jacobian_matches_finite_differences(model):
    rng = np.random.default_rng(3)
    for q in np.vstack([random_q(model, rng, 4), model.q_default]):
        np.testing.assert_allclose(model.jacobian(q), finite_difference_jacobian(model, q), atol=1e-6)


def test_joint_names_and_limits_match_the_urdf(model, reference_urdfs):
    urdf = reference(reference_urdfs, model.urdf_path)
    # The chain's joints are the URDF's joints from the root to ee_link, in order.
    link, expected = model.ee_link, []
    child_to_joint = {j.child: j for j in urdf.robot.joints}
    while link in child_to_joint:
        expected.append(child_to_joint[link])
        link = child_to_joint[link].parent
    actuated = [j for j in reversed(expected) if j.type != "fixed"]
    assert model.joint_names == tuple(j.name for j in actuated)
    assert link == model.base_link
    for j, lower, upper in zip(actuated, model.lower, model.upper, strict=True):
        if j.type == "continuous":
            assert (lower, upper) == (-np.inf, np.inf)
        else:
            assert (lower, upper) == (j.limit.lower, j.limit.upper), j.name


def test_default_and_presets_are_within_limits(model):
    assert model.presets["default"] is not None
    np.testing.assert_array_equal(model.presets["default"], model.q_default)
    for key, q in model.presets.items():
        assert q.shape == (model.n_dof,), key
        assert np.all(q >= model.lower - 1e-12) and np.all(q <= model.upper + 1e-12), key


def test_default_is_regular_and_singular_presets_are_singular(model):
    task_rows = [0, 1] if model.planar_axes is not None else list(range(6))

    def sigma_min(q):
        return np.linalg.svd(model.jacobian(q)[task_rows], compute_uv=False)[-1]

    assert sigma_min(model.q_default) > 0.05
    for key, q in model.presets.items():
        if "singular" in key:
            assert sigma_min(q) < 1e-8, key


def test_new_urdf_is_fresh_and_has_meshes(model):
    a, b = model.new_urdf(), model.new_urdf()
    assert a is not b and a.robot is not b.robot
    assert len(a.scene.geometry) > 0
    # Mutating one display copy leaves the other and the chain alone.
    a.update_cfg(np.full(len(a.actuated_joint_names), 0.3))
    np.testing.assert_allclose(b.cfg, 0.0)
    T = b.get_transform(model.ee_link, b.base_link)
    np.testing.assert_allclose(T, model.fk(np.zeros(model.n_dof)), atol=1e-9)


def test_arrays_are_read_only_copies(model):
    with pytest.raises(ValueError, match="read-only"):
        model.q_default[0] = 1.0
    lower = model.lower
    lower[0] = 123.0
    assert model.lower[0] != 123.0


# ---------------------------------------------------------------------- the paper's arms
def test_zebra_zero_dimensions_and_zero_convention():
    m = robots.load("zebra_zero", ee_link="wrist_center")
    assert m.n_dof == 3
    rng = np.random.default_rng(4)
    shoulder = m.chain.link_transform(np.zeros(3), "upper_arm_link")[:3, 3]
    for q in random_q(m, rng, 10):
        q[0] = 0.0
        elbow = m.chain.link_transform(q, "forearm_link")[:3, 3]
        wrist = m.fk(q)[:3, 3]
        # At q1 = 0 the arm moves in the world yz plane.
        assert abs(elbow[0]) < 1e-12 and abs(wrist[0]) < 1e-12
        assert np.linalg.norm(elbow - shoulder) == pytest.approx(zebra_zero.UPPER_ARM, abs=1e-12)
        assert np.linalg.norm(wrist - elbow) == pytest.approx(zebra_zero.FOREARM, abs=1e-12)
    # Paper's q(0): upper arm vertical, forearm forward horizontal, elbow bent 90 degrees.
    q0 = np.array(zebra_zero.Q0_3DOF)
    elbow, wrist = m.chain.link_transform(q0, "forearm_link")[:3, 3], m.fk(q0)[:3, 3]
    np.testing.assert_allclose(elbow - shoulder, [0, 0, zebra_zero.UPPER_ARM], atol=1e-12)
    np.testing.assert_allclose(wrist - elbow, [0, zebra_zero.FOREARM, 0], atol=1e-12)
    assert shoulder[2] == pytest.approx(zebra_zero.SHOULDER_HEIGHT)


def test_zebra_zero_q0_manipulability_matches_closed_form():
    m3 = robots.load("zebra_zero", ee_link="wrist_center")
    l1, l2 = zebra_zero.UPPER_ARM, zebra_zero.FOREARM
    q0 = m3.presets["paper q0 (3-DoF)"]
    # w = l1 l2 |sin(bend)| r, bend 90 degrees, wrist at r = l2 from the joint-1 axis.
    assert fc.manipulability(m3.jacobian(q0)[:3]) == pytest.approx(l1 * l2 * l2, rel=1e-12)
    assert fc.manipulability(m3.chain.scaled(100.0).jacobian(q0, "wrist_center")[:3]) == pytest.approx(1e6 * l1 * l2**2)
    m6 = robots.load("zebra_zero")
    q6 = m6.presets["paper q0 (6-DoF)"]
    np.testing.assert_allclose(q6, zebra_zero.Q0_6DOF)
    # Spherical wrist: det J = det(arm) * sin(q5) (here sin = 1); the tool points straight down.
    assert abs(np.linalg.det(m6.jacobian(q6))) == pytest.approx(l1 * l2 * l2, rel=1e-9)
    np.testing.assert_allclose(m6.fk(q6)[:3, 2], [0, 0, -1], atol=1e-12)
    tool = m6.fk(q6)[:3, 3]
    wrist = m3.fk(q0)[:3, 3]
    np.testing.assert_allclose(tool, wrist - [0, 0, zebra_zero.TOOL_LENGTH], atol=1e-12)


def test_bundled_robot_with_another_ee_link_keeps_sensible_defaults():
    ur5 = robots.load("ur5")
    flange = robots.load("ur5", ee_link="wrist_3_link")  # same joints, end effector 8 cm closer
    np.testing.assert_array_equal(flange.q_default, ur5.q_default)
    assert flange.presets.keys() == ur5.presets.keys()
    for key, q in flange.presets.items():
        if "singular" in key:
            assert np.linalg.svd(flange.jacobian(q), compute_uv=False)[-1] < 1e-8, key
    forearm = robots.load("ur5", ee_link="forearm_link")  # a shorter chain: values by joint name, no presets
    np.testing.assert_array_equal(forearm.q_default, ur5.q_default[:3])
    assert list(forearm.presets) == ["default"]


def test_planar_3r_moves_in_the_xy_plane():
    m = robots.load("planar_3r")
    assert m.planar_axes == (0, 1)
    np.testing.assert_allclose(m.fk(np.zeros(3))[:3, 3], [sum(planar_3r.LINK_LENGTHS), 0, 0], atol=1e-12)
    for q in random_q(m, np.random.default_rng(5), 10):
        T = m.fk(q)
        assert abs(T[2, 3]) < 1e-12
        # Planar closed form: p = sum l_i (cos, sin)(q_1 + ... + q_i).
        angles = np.cumsum(q)
        lengths = np.array(planar_3r.LINK_LENGTHS)
        np.testing.assert_allclose(T[:2, 3], [lengths @ np.cos(angles), lengths @ np.sin(angles)], atol=1e-12)
        np.testing.assert_allclose(m.jacobian(q)[[2, 3, 4]], 0.0, atol=1e-12)


# ---------------------------------------------------------------------- user URDFs
def rpy_matrix(r: float, p: float, y: float) -> np.ndarray:
    """URDF rpy: R = Rz(y) Ry(p) Rx(r), written out independently of yourdfpy and trimesh."""
    cr, sr, cp, sp, cy, sy = math.cos(r), math.sin(r), math.cos(p), math.sin(p), math.cos(y), math.sin(y)
    Rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    Ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    Rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    return Rz @ Ry @ Rx


def axis_angle(axis: np.ndarray, angle: float) -> np.ndarray:
    a = np.asarray(axis, float) / np.linalg.norm(axis)
    K = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    return np.eye(3) + math.sin(angle) * K + (1 - math.cos(angle)) * K @ K


# (name, type, parent, child, xyz, rpy, axis, limits)
CUSTOM_JOINTS = [
    ("slide", "prismatic", "world", "carriage", (0.1, -0.2, 0.05), (0.3, -0.2, 0.7), (0.0, 0.6, 0.8), (-0.3, 0.4)),
    ("mount", "fixed", "carriage", "shoulder", (0.0, 0.05, 0.1), (1.2, 0.0, -0.4), None, None),
    ("pan", "revolute", "shoulder", "arm", (0.02, 0.0, 0.3), (0.0, 1.5707963, 0.1), (0.0, 0.0, 2.0), (-2.0, 2.5)),
    ("spin", "continuous", "arm", "forearm", (0.4, 0.01, -0.02), (-0.5, 0.25, 3.0), (1.0, -2.0, 0.5), None),
    ("tilt", "revolute", "forearm", "hand", (0.0, 0.35, 0.0), (0.0, 0.0, 0.0), (-1.0, 0.0, 0.0), (-1.0, 1.0)),
    ("tip", "fixed", "hand", "tip_link", (0.05, 0.0, 0.0), (0.1, 0.2, 0.3), None, None),
    # A branch off the arm: a camera mount and a gripper finger (shorter than the main chain).
    ("camera_mount", "fixed", "arm", "camera", (0.0, 0.1, 0.1), (0.0, 0.0, 1.0), None, None),
    ("finger", "prismatic", "hand", "finger_link", (0.0, 0.02, 0.0), (0.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.04)),
    ("finger_tip", "fixed", "finger_link", "finger_tip_link", (0.01, 0.0, 0.0), (0.0, 0.0, 0.0), None, None),
]


def write_urdf(
    path: Path, joints=CUSTOM_JOINTS, extra_links: str = "", extra_joints: str = "", visual_mesh: str | None = None
) -> Path:
    links = {"world"} | {j[3] for j in joints}
    parts = ['<?xml version="1.0"?>', '<robot name="custom">']
    for link in sorted(links):
        if visual_mesh is not None and link == "arm":
            parts.append(
                f'<link name="{link}"><visual><geometry><mesh filename="{visual_mesh}"/></geometry></visual></link>'
            )
        else:
            parts.append(f'<link name="{link}"/>')
    parts.append(extra_links)
    for name, jtype, parent, child, xyz, rpy, axis, limits in joints:
        body = f'<parent link="{parent}"/><child link="{child}"/>'
        body += f'<origin xyz="{" ".join(map(str, xyz))}" rpy="{" ".join(map(str, rpy))}"/>'
        if axis is not None:
            body += f'<axis xyz="{" ".join(map(str, axis))}"/>'
        if limits is not None:
            body += f'<limit lower="{limits[0]}" upper="{limits[1]}" effort="1" velocity="1"/>'
        parts.append(f'<joint name="{name}" type="{jtype}">{body}</joint>')
    parts += [extra_joints, "</robot>"]
    path.write_text("\n".join(parts), encoding="utf-8")
    return path


def hand_fk(joints, names, q_by_name, ee_link):
    """FK of CUSTOM_JOINTS written from the URDF definition, independent of robots and yourdfpy."""
    by_child = {j[3]: j for j in joints}
    path, link = [], ee_link
    while link in by_child:
        path.append(by_child[link])
        link = by_child[link][2]
    T = np.eye(4)
    for name, jtype, _, _, xyz, rpy, axis, _ in reversed(path):
        origin = np.eye(4)
        origin[:3, :3], origin[:3, 3] = rpy_matrix(*rpy), xyz
        motion = np.eye(4)
        if jtype in ("revolute", "continuous"):
            motion[:3, :3] = axis_angle(axis, q_by_name[name])
        elif jtype == "prismatic":
            motion[:3, 3] = np.asarray(axis) / np.linalg.norm(axis) * q_by_name[name]
        T = T @ origin @ motion
    return T


def test_custom_urdf_loads_the_longest_chain_and_matches_yourdfpy(tmp_path):
    path = write_urdf(tmp_path / "custom.urdf")
    m = robots.load(path)
    # Longest chain by actuated joints: world -> ... -> hand -> finger_link -> finger_tip_link.
    assert m.ee_link == "finger_tip_link"
    m = robots.load(str(path), ee_link="tip_link")
    assert m.name == "custom" and m.urdf_path == path.resolve()
    assert m.joint_names == ("slide", "pan", "spin", "tilt")
    np.testing.assert_allclose(m.lower, [-0.3, -2.0, -np.inf, -1.0])
    np.testing.assert_allclose(m.upper, [0.4, 2.5, np.inf, 1.0])
    assert [j.joint_type for j in m.chain.joints] == ["prismatic", "fixed", "revolute", "revolute", "revolute", "fixed"]
    rng = np.random.default_rng(6)
    qs = random_q(m, rng, 10)
    assert_fk_matches_yourdfpy(m, yourdfpy.URDF.load(str(path), load_meshes=False), qs)
    for q in qs:
        expected = hand_fk(CUSTOM_JOINTS, m.joint_names, dict(zip(m.joint_names, q, strict=True)), "tip_link")
        np.testing.assert_allclose(m.fk(q), expected, atol=1e-12)
        np.testing.assert_allclose(m.jacobian(q), finite_difference_jacobian(m, q), atol=1e-6)
    # q_default: zero wherever the limits allow it.
    np.testing.assert_array_equal(m.q_default, np.zeros(4))


def test_declared_tool_link_wins_over_the_longest_chain(tmp_path):
    tool = '<joint name="tool_joint" type="fixed"><parent link="hand"/><child link="tool0"/></joint>'
    path = write_urdf(tmp_path / "tooled.urdf", extra_links='<link name="tool0"/>', extra_joints=tool)
    m = robots.load(path)
    assert m.ee_link == "tool0"
    assert m.joint_names == ("slide", "pan", "spin", "tilt")


def test_non_unit_prismatic_axis_is_normalised_in_chain_and_display(tmp_path):
    joints = [("slide", "prismatic", "world", "carriage", (0, 0, 0), (0, 0, 0), (0.0, 3.0, 4.0), (-1.0, 1.0))]
    m = robots.load(write_urdf(tmp_path / "slide.urdf", joints))
    np.testing.assert_allclose(m.fk(np.array([0.5]))[:3, 3], [0, 0.3, 0.4], atol=1e-12)
    display = m.new_urdf()
    display.update_cfg({"slide": 0.5})
    np.testing.assert_allclose(display.get_transform("carriage", "world")[:3, 3], [0, 0.3, 0.4], atol=1e-12)


def test_default_configuration_respects_limits(tmp_path):
    joints = [
        ("a", "revolute", "world", "l1", (0, 0, 0), (0, 0, 0), (0, 0, 1), (0.5, 1.5)),
        ("b", "revolute", "l1", "l2", (0, 0, 0), (0, 0, 0), (0, 0, 1), (-3.0, -1.0)),
        ("c", "revolute", "l2", "l3", (0, 0, 0), (0, 0, 0), (0, 0, 1), (-1.0, 2.0)),
    ]
    m = robots.load(write_urdf(tmp_path / "limits.urdf", joints))
    np.testing.assert_allclose(m.q_default, [1.0, -2.0, 0.0])


def test_missing_mesh_warns_with_its_name_and_shows_a_placeholder(tmp_path):
    path = write_urdf(tmp_path / "meshy.urdf", visual_mesh="package://nowhere_pkg/meshes/ghost_arm.stl")
    with pytest.warns(robots.MeshNotFoundWarning, match=r"ghost_arm\.stl.*link 'arm'"):
        m = robots.load(path)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        display = m.new_urdf()
    assert len(display.scene.geometry) == 1  # the placeholder sphere


def test_unreadable_mesh_format_warns_and_shows_a_placeholder(tmp_path):
    (tmp_path / "arm.foo").write_text("not a mesh", encoding="utf-8")
    path = write_urdf(tmp_path / "foo.urdf", visual_mesh="arm.foo")
    with pytest.warns(robots.MeshNotFoundWarning, match=r"arm\.foo.*format trimesh cannot read") as record:
        m = robots.load(path)
    assert record[0].filename == __file__  # the warning points at the caller of robots.load
    assert len(m.new_urdf().scene.geometry) == 1


def test_relative_and_package_meshes_resolve(tmp_path):
    import trimesh

    package = tmp_path / "my_pkg"
    (package / "meshes").mkdir(parents=True)
    (package / "urdf").mkdir()
    trimesh.creation.box(extents=(0.1, 0.1, 0.1)).export(package / "meshes" / "box.stl")
    for mesh in ("package://my_pkg/meshes/box.stl", "../meshes/box.stl"):
        path = write_urdf(package / "urdf" / "arm.urdf", visual_mesh=mesh)
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            m = robots.load(path)
        assert len(m.new_urdf().scene.geometry) == 1


# ---------------------------------------------------------------------- errors
def test_unknown_robot_name_lists_the_bundled_ones():
    with pytest.raises(robots.UnknownRobotError, match=r"unknown robot 'ur6'.*zebra_zero.*planar_3r.*puma560") as err:
        robots.load("ur6")
    assert isinstance(err.value, KeyError) and isinstance(err.value, fc.FiError)
    assert str(err.value).startswith("unknown robot")  # no KeyError quoting


def test_missing_urdf_file(tmp_path):
    missing = tmp_path / "nope.urdf"
    with pytest.raises(robots.UrdfNotFoundError, match=r"nope\.urdf.*no such file") as err:
        robots.load(missing)
    assert isinstance(err.value, FileNotFoundError) and isinstance(err.value, ValueError)


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ('<robot name="x"><link name="a">', r"malformed XML: .*line"),
        ("<notarobot/>", r"root element is <notarobot>, expected <robot>"),
        ('<robot><link name="a"/></robot>', r"<robot> element has no name attribute"),
        ('<robot name="x"></robot>', r"it defines no link"),
        ('<robot name="x"><link name="a"/><link name="b"/></robot>', r"exactly one root link, found a, b"),
        (
            '<robot name="x"><link name="a"/><joint name="j" type="revolute"><parent link="a"/>'
            '<child link="ghost"/></joint></robot>',
            r"joint 'j' has child link 'ghost', which is not defined",
        ),
        (
            '<robot name="x"><link name="a"/><link name="b"/><joint name="j" type="revolute"><parent link="a"/>'
            '<child link="b"/><axis xyz="0 0 0"/><limit lower="-1" upper="1"/></joint></robot>',
            r"joint 'j'.*axis",
        ),
        (
            '<robot name="x"><link name="a"/><link name="b"/><joint name="j" type="revolute">'
            '<child link="b"/></joint></robot>',
            r'joint \'j\' has no <parent link="..."/>',
        ),
        (
            '<robot name="x"><link name="a"/><link name="b"/><joint name="j" type="revolute"><parent link="a"/>'
            '<child link="b"/><limit lower="1" upper="-1"/></joint></robot>',
            r"joint 'j'.*lower <= upper",
        ),
    ],
)
def test_malformed_urdf_names_the_file_and_the_problem(tmp_path, text, match):
    path = tmp_path / "bad.urdf"
    path.write_text(text, encoding="utf-8")
    with pytest.raises(robots.UrdfError, match=match) as err:
        robots.load(path)
    assert str(path) in str(err.value) and isinstance(err.value, ValueError)


def test_unknown_ee_link_lists_the_links():
    with pytest.raises(robots.UnknownLinkError, match=r"unknown ee_link 'hand'.*base_link.*upper_arm_link.*tool"):
        robots.load("zebra_zero", ee_link="hand")


@pytest.mark.parametrize("joint_type", ["floating", "planar"])
def test_unsupported_joint_type_on_the_chain_raises(tmp_path, joint_type):
    joints = [
        ("free", joint_type, "world", "body", (0, 0, 0), (0, 0, 0), None, None),
        ("hinge", "revolute", "body", "arm", (0, 0, 0), (0, 0, 0), (0, 0, 1), (-1, 1)),
    ]
    path = write_urdf(tmp_path / "free.urdf", joints)
    with pytest.raises(
        robots.UnsupportedJointError, match=rf"joint 'free' has unsupported type '{joint_type}'.*revolute, continuous"
    ):
        robots.load(path, ee_link="arm")


def test_mimic_joint_on_the_chain_raises():
    with pytest.raises(robots.UnsupportedJointError, match=r"panda_finger_joint2.*mimic"):
        robots.load("panda", ee_link="panda_rightfinger")


def test_chain_without_actuated_joint_raises(tmp_path):
    path = write_urdf(tmp_path / "custom.urdf")
    with pytest.raises(robots.NoActuatedJointError, match=r"ee_link 'world' has no actuated joint.*none"):
        robots.load(path, ee_link="world")
    joints = [("weld", "fixed", "world", "plate", (0, 0, 1), (0, 0, 0), None, None)]
    with pytest.raises(robots.NoActuatedJointError, match=r"ee_link 'plate'.*joints on it: weld"):
        robots.load(write_urdf(tmp_path / "welded.urdf", joints))


def test_bad_configurations_raise_fi_errors():
    m = robots.load("planar_3r")
    with pytest.raises(fc.ShapeError, match=r"invalid shape of q: got \(4,\), expected \(\.\.\., 3\)"):
        m.fk(np.zeros(4))
    with pytest.raises(fc.InvalidParameterError, match=r"finite"):
        m.jacobian([0.0, np.nan, 0.0])
    with pytest.raises(fc.ShapeError, match=r"q_default"):
        robots.RobotModel("x", "x", m.urdf_path, m.ee_link, m.chain, np.zeros(2), {}, None, m._parsed)
    with pytest.raises(fc.ShapeError, match=r"preset 'bad'"):
        robots.RobotModel("x", "x", m.urdf_path, m.ee_link, m.chain, np.zeros(3), {"bad": np.zeros(5)}, None, m._parsed)
