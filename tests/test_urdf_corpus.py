"""The malformed-URDF corpus: every bad file is one clear error, raised within a deadline, with no warning.

Each load runs in a daemon thread joined with a deadline, so a regression to an endless loop (the cyclic
URDF used to loop forever with memory growing) or to a blocking read (a FIFO) fails instead of hanging.
"""

from __future__ import annotations

import os
import re
import threading
import warnings
from pathlib import Path

import pytest

import robots
from robots import urdf_checks

DEADLINE = 20.0  # s; every case takes well under 0.5 s, this only catches hangs

LIMIT = '<limit lower="-1" upper="1" effort="1" velocity="1"/>'


def joint(name, parent, child, jtype="revolute", body=""):
    inner = f'<parent link="{parent}"/><child link="{child}"/>'
    if jtype in ("revolute", "prismatic") and "<limit" not in body:
        inner += LIMIT
    if jtype != "fixed" and "<axis" not in body:
        inner += '<axis xyz="0 0 1"/>'
    return f'<joint name="{name}" type="{jtype}">{inner}{body}</joint>'


def robot(*parts, links=()):
    return '<robot name="x">' + "".join(f'<link name="{n}"/>' for n in links) + "".join(parts) + "</robot>"


def chain(n, prefix="l"):
    """A serial chain base -> l1 -> ... -> ln of n revolute joints."""
    names = ["base", *(f"{prefix}{i}" for i in range(1, n + 1))]
    return names, [joint(f"j{i}", names[i - 1], names[i]) for i in range(1, n + 1)]


def long_chain(n):
    names, joints = chain(n)
    return robot(*joints, links=names)


def two_arm(n_arms, per_arm):
    """n_arms chains of per_arm joints from one base (n_arms * per_arm joints in the file)."""
    links, joints = ["base"], []
    for a in range(n_arms):
        names = ["base", *(f"a{a}_l{i}" for i in range(1, per_arm + 1))]
        links += names[1:]
        joints += [joint(f"a{a}_j{i}", names[i - 1], names[i]) for i in range(1, per_arm + 1)]
    return robot(*joints, links=links)


def with_origin(xyz="0 0 0", rpy="0 0 0", **joint_extra):
    body = f'<origin xyz="{xyz}" rpy="{rpy}"/>'
    return robot(joint("j", "a", "b", body=body, **joint_extra), links=("a", "b"))


def with_joint_body(body, jtype="revolute"):
    return robot(joint("j", "a", "b", jtype=jtype, body=body), links=("a", "b"))


def with_visual(inner):
    return robot(
        '<link name="a"/><link name="b"><visual>' + inner + "</visual></link>",
        joint("j", "a", "b"),
    )


ENTITIES = (
    '<?xml version="1.0"?><!DOCTYPE robot [<!ENTITY a "aaaaaaaaaa"><!ENTITY b "&a;&a;&a;&a;&a;&a;&a;&a;&a;&a;">'
    '<!ENTITY c "&b;&b;&b;&b;&b;&b;&b;&b;&b;&b;">]><robot name="&c;"><link name="a"/></robot>'
)
EXTERNAL = '<?xml version="1.0"?><!DOCTYPE r [<!ENTITY x SYSTEM "file:///etc/passwd">]><robot name="&x;"/>'

# (id, file text, exception type, message pattern)
CORPUS = [
    # ---- structure
    (
        "cycle_with_root",  # root -> x, and a -> b -> a hanging nowhere: used to loop forever
        robot(joint("j0", "root", "x"), joint("j1", "a", "b"), joint("j2", "b", "a"), links=("root", "x", "a", "b")),
        robots.UrdfStructureError,
        r"joints 'j\d', 'j\d' form a cycle \((a -> b -> a|b -> a -> b)\); the root link 'root' does not reach them",
    ),
    (
        "cycle_with_a_leaf",  # the leaf c hangs below the cycle: finding its chain looped forever, memory growing
        robot(
            joint("j0", "root", "x"),
            joint("j1", "a", "b"),
            joint("j2", "b", "a"),
            joint("j3", "b", "c"),
            links=("root", "x", "a", "b", "c"),
        ),
        robots.UrdfStructureError,
        r"joints 'j\d', 'j\d' form a cycle \((a -> b -> a|b -> a -> b)\); the root link 'root' does not reach them",
    ),
    (
        "cycle_into_the_tree",  # root -> a -> b -> a: a has two parents
        robot(joint("j0", "root", "a"), joint("j1", "a", "b"), joint("j2", "b", "a"), links=("root", "a", "b")),
        robots.UrdfStructureError,
        r"link 'a' is the child of two joints \('j0', 'j2'\)",
    ),
    (
        "cycle_without_root",
        robot(joint("j1", "a", "b"), joint("j2", "b", "c"), joint("j3", "c", "a"), links=("a", "b", "c")),
        robots.UrdfStructureError,
        r"joints 'j\d', 'j\d', 'j\d' form a cycle \(\w -> \w -> \w -> \w\); so no link is the root",
    ),
    (
        "joint_to_itself",
        robot(joint("j0", "a", "b"), joint("loop", "b", "b"), links=("a", "b")),
        robots.UrdfStructureError,
        r"joint 'loop' connects link 'b' to itself",
    ),
    (
        "two_parents",
        robot(joint("j1", "a", "c"), joint("j2", "b", "c"), joint("j0", "a", "b"), links=("a", "b", "c")),
        robots.UrdfStructureError,
        r"link 'c' is the child of two joints \('j1', 'j2'\)",
    ),
    (
        "undefined_parent",
        robot(joint("j", "ghost", "b"), links=("a", "b")),
        robots.UrdfStructureError,
        r"joint 'j' has parent link 'ghost', which is not defined",
    ),
    (
        "missing_child_element",
        robot('<joint name="j" type="fixed"><parent link="a"/></joint>', links=("a", "b")),
        robots.UrdfStructureError,
        r'joint \'j\' has no <child link="..."/>',
    ),
    (
        "several_roots",
        robot(joint("j", "a", "b"), links=("a", "b", "c", "d")),
        robots.UrdfStructureError,
        r"expected exactly one root link, found a, c, d",
    ),
    (
        "duplicate_link",  # 11.8: refused like duplicate joints
        robot(joint("j", "a", "b"), links=("a", "b", "b")),
        robots.UrdfStructureError,
        r"link 'b' is defined twice \(link names must be unique\)",
    ),
    (
        "duplicate_joint",
        robot(joint("j", "a", "b"), joint("j", "b", "c"), links=("a", "b", "c")),
        robots.UrdfStructureError,
        r"joint 'j' is defined twice \(joint names must be unique\)",
    ),
    (
        "nameless_link",
        robot('<link name="a"/><link/>'),
        robots.UrdfStructureError,
        r"link #2 in the file has no name attribute",
    ),
    (
        "nameless_joint",
        robot('<joint type="fixed"><parent link="a"/><child link="b"/></joint>', links=("a", "b")),
        robots.UrdfStructureError,
        r"joint #1 in the file has no name attribute",
    ),
    (
        "unknown_joint_type",
        robot(joint("j", "a", "b", jtype="ball"), links=("a", "b")),
        robots.UrdfStructureError,
        r"joint 'j' has type 'ball': expected one of revolute, continuous, prismatic, fixed, floating, planar",
    ),
    (
        "mimic_of_nothing",
        robot(joint("j", "a", "b"), joint("f", "b", "c", body='<mimic joint="nope"/>'), links=("a", "b", "c")),
        robots.UrdfStructureError,
        r"joint 'f' mimics 'nope', which is not an actuated joint",
    ),
    ("no_link", '<robot name="x"></robot>', robots.UrdfError, r"it defines no link"),
    # ---- numbers (11.7)
    (
        "huge_origin",
        with_origin(xyz="1e300 0 0"),
        robots.UrdfValueError,
        r"<origin> xyz='1e300 0 0'.*1000\] m",
    ),
    ("origin_beyond_1km", with_origin(xyz="0 0 1000.5"), robots.UrdfValueError, r"joint 'j' <origin> xyz="),
    ("inf_rpy", with_origin(rpy="inf 0 0"), robots.UrdfValueError, r"joint 'j' <origin> rpy='inf 0 0'.*100\] rad"),
    ("nan_rpy", with_origin(rpy="0 nan 0"), robots.UrdfValueError, r"rpy='0 nan 0'"),
    ("overflowing_xyz", with_origin(xyz="1e309 0 0"), robots.UrdfValueError, r"xyz='1e309 0 0'"),
    ("two_numbers", with_origin(xyz="1 2"), robots.UrdfValueError, r"xyz='1 2': expected 3 finite number"),
    ("words", with_origin(xyz="a b c"), robots.UrdfValueError, r"xyz='a b c'"),
    ("inf_axis", with_joint_body('<axis xyz="0 0 inf"/>'), robots.UrdfValueError, r"joint 'j' <axis> xyz='0 0 inf'"),
    ("huge_axis", with_joint_body('<axis xyz="0 0 1e300"/>'), robots.UrdfValueError, r"<axis> xyz='0 0 1e300'"),
    (
        "nan_limit",
        with_joint_body('<limit lower="nan" upper="1" effort="1" velocity="1"/>'),
        robots.UrdfValueError,
        r"joint 'j' <limit> lower='nan'.*rad",
    ),
    (
        "huge_revolute_limit",
        with_joint_body('<limit lower="-1" upper="1e300" effort="1" velocity="1"/>'),
        robots.UrdfValueError,
        r"<limit> upper='1e300': expected 1 finite number\(s\) in \[-100, 100\] rad",
    ),
    (
        "huge_prismatic_limit",
        with_joint_body('<limit lower="0" upper="1e4" effort="1" velocity="1"/>', jtype="prismatic"),
        robots.UrdfValueError,
        r"<limit> upper='1e4'.*\[-1000, 1000\] m",
    ),
    (
        "negative_velocity",
        with_joint_body('<limit lower="0" upper="1" effort="1" velocity="-inf"/>'),
        robots.UrdfValueError,
        r"<limit> velocity='-inf'",
    ),
    (
        "huge_mimic",
        robot(joint("j", "a", "b"), joint("f", "b", "c", body='<mimic joint="j" multiplier="1e300"/>'), links="abc"),
        robots.UrdfValueError,
        r"joint 'f' <mimic> multiplier='1e300'",
    ),
    (
        "visual_origin_inf",
        with_visual('<origin xyz="inf 0 0"/><geometry><sphere radius="0.1"/></geometry>'),
        robots.UrdfValueError,
        r"link 'b' <visual> <origin> xyz='inf 0 0'",
    ),
    (
        "negative_box",
        with_visual('<geometry><box size="1 -1 1"/></geometry>'),
        robots.UrdfValueError,
        r"link 'b' <visual> <box> size='1 -1 1'.*\[0, 1000\] m",
    ),
    (
        "nan_sphere",
        with_visual('<geometry><sphere radius="nan"/></geometry>'),
        robots.UrdfValueError,
        r"<sphere> radius='nan'",
    ),
    (
        "inf_mesh_scale",
        with_visual('<geometry><mesh filename="x.stl" scale="1 inf 1"/></geometry>'),
        robots.UrdfValueError,
        r"<mesh> scale='1 inf 1'",
    ),
    (
        "bright_colour",
        with_visual('<geometry><sphere radius="1"/></geometry><material name="m"><color rgba="2 0 0 1"/></material>'),
        robots.UrdfValueError,
        r"link 'b' <visual> <color> rgba='2 0 0 1'.*\[0, 1\]",
    ),
    (
        "inertial_nan_origin",
        robot(
            '<link name="a"><inertial><origin xyz="nan 0 0"/></inertial></link><link name="b"/>', joint("j", "a", "b")
        ),
        robots.UrdfValueError,
        r"link 'a' <inertial> <origin> xyz='nan 0 0'",
    ),
    # ---- budgets (13.6, 11.7)
    ("3000_joint_chain", long_chain(3000), robots.UrdfTooLargeError, r"it has 3000 joints, more than the 256"),
    ("300_joints", two_arm(5, 60), robots.UrdfTooLargeError, r"it has 300 joints, more than the 256"),
    (
        "65_joint_chain",
        long_chain(65),
        robots.UrdfTooLargeError,
        r"chain from the root to ee_link 'l65' has 65 joints, more than the 64",
    ),
    (
        "5_MB",  # 23,000 joints in 5 MB used to end in a MemoryError asking for 189 GiB
        robot("<!--" + "x" * (5 * 2**20) + "-->", links=("a",)),
        robots.UrdfTooLargeError,
        r"the file is 5\.0 MiB, over the loader's limit of 4 MiB",
    ),
    (
        "many_elements",
        robot("<gazebo/>" * 20_001, links=("a",)),
        robots.UrdfTooLargeError,
        r"more than 20000 XML elements",
    ),
    ("deep", robot("<a>" * 40 + "</a>" * 40, links=("a",)), robots.UrdfTooLargeError, r"nest deeper than 32"),
    ("entity_expansion", ENTITIES, robots.UrdfError, r"<!DOCTYPE> \(entity declarations are not accepted"),
    ("external_entity", EXTERNAL, robots.UrdfError, r"<!DOCTYPE>"),
    # ---- XML
    ("empty_file", "", robots.UrdfError, r"malformed XML: no element found: line 1, column 0"),
    ("binary", "\x00\x01\x02", robots.UrdfError, r"malformed XML: not well-formed \(invalid token\)"),
]


def load_with_deadline(target, *args, **kwargs):
    """``robots.load(target)`` in a daemon thread; returns the exception it raised (fails the test on a hang)."""
    outcome: dict[str, BaseException | robots.RobotModel] = {}

    def run():
        try:
            outcome["model"] = robots.load(target, *args, **kwargs)
        except BaseException as exc:
            outcome["error"] = exc

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        thread = threading.Thread(target=run, daemon=True)
        thread.start()
        thread.join(DEADLINE)
    if thread.is_alive():
        pytest.fail(f"robots.load({target!r}) did not finish within {DEADLINE} s")
    assert not caught, [str(w.message) for w in caught]
    return outcome.get("error", outcome.get("model"))


@pytest.mark.parametrize(("text", "error", "match"), [case[1:] for case in CORPUS], ids=[c[0] for c in CORPUS])
def test_malformed_urdf_is_one_clear_error_within_a_deadline(tmp_path, caplog, text, error, match):
    path = tmp_path / "bad.urdf"
    path.write_text(text, encoding="utf-8")
    result = load_with_deadline(path)
    assert isinstance(result, error), repr(result)
    message = str(result)
    assert message.startswith(f"cannot load URDF {path}: ") and "\n" not in message and len(message) < 400

    assert re.search(match, message), message
    assert isinstance(result, ValueError) and isinstance(result, robots.RobotError)
    assert not caplog.records  # yourdfpy logs nothing either


def test_the_cycle_is_named_in_parent_to_child_order(tmp_path):
    path = tmp_path / "cycle.urdf"
    text = robot(joint("j0", "root", "x"), joint("ab", "a", "b"), joint("ba", "b", "a"), links=("root", "x", "a", "b"))
    path.write_text(text, encoding="utf-8")
    error = load_with_deadline(path)
    assert isinstance(error, robots.UrdfStructureError) and error.element == "joint 'ba'"
    # b -(ba)-> a -(ab)-> b: each joint between the links it connects, parent first.
    assert "joints 'ba', 'ab' form a cycle (b -> a -> b); the root link 'root' does not reach them" in str(error)


# ---------------------------------------------------------------------- file kinds (13.7)
def test_directory_is_reported_as_a_directory(tmp_path):
    error = load_with_deadline(tmp_path)
    assert isinstance(error, robots.UrdfFileError) and isinstance(error, OSError)
    assert str(error) == f"cannot load URDF {tmp_path}: is a directory, expected a .urdf file"


def test_fifo_is_refused_without_blocking(tmp_path):
    fifo = tmp_path / "pipe.urdf"
    os.mkfifo(fifo)
    error = load_with_deadline(fifo)  # a blocking open() or read() would hang here
    assert isinstance(error, robots.UrdfFileError)
    assert str(error).endswith("is not a regular file (a named pipe (FIFO)), expected a .urdf file")


def test_dev_zero_is_refused_without_reading_it():
    error = load_with_deadline(Path("/dev/zero"))
    assert isinstance(error, robots.UrdfFileError)
    assert str(error) == "cannot load URDF /dev/zero: is not a regular file (a character device), expected a .urdf file"


def test_the_file_size_is_checked_before_reading(tmp_path):
    path = tmp_path / "sparse.urdf"
    with path.open("wb") as handle:  # 1 GiB, sparse: takes no disk space and must never be read
        handle.truncate(2**30)
    error = load_with_deadline(path)
    assert isinstance(error, robots.UrdfTooLargeError) and error.value == 2**30
    assert error.limit == robots.MAX_URDF_BYTES == 4 * 2**20 and error.quantity == "file size"


def test_meshes_beyond_the_budget_are_refused_before_any_is_read(tmp_path):
    mesh = tmp_path / "huge.stl"
    with mesh.open("wb") as handle:  # sparse, never read
        handle.truncate(robots.MAX_MESH_BYTES + 1)
    path = tmp_path / "heavy.urdf"
    path.write_text(with_visual(f'<geometry><mesh filename="{mesh.name}"/></geometry>'), encoding="utf-8")
    error = load_with_deadline(path)
    assert isinstance(error, robots.UrdfTooLargeError)
    assert "visual meshes add up to more than 128 MiB (at link 'b')" in str(error)


@pytest.mark.parametrize("name", ["", "   "])
def test_empty_robot_name_lists_the_robots(name):
    with pytest.raises(robots.UnknownRobotError, match=r"unknown robot '\s*': expected one of .*ur5.*panda"):
        robots.load(name)


def test_a_path_object_is_always_a_path(tmp_path):
    with pytest.raises(robots.UrdfNotFoundError, match=r"ur5.*no such file"):
        robots.load(tmp_path / "ur5")


# ---------------------------------------------------------------------- what is accepted
def test_the_largest_accepted_models_load(tmp_path):
    path = tmp_path / "sixty_four.urdf"
    path.write_text(long_chain(urdf_checks.MAX_CHAIN_JOINTS), encoding="utf-8")
    assert load_with_deadline(path).n_dof == 64
    # 256 joints in the file (four 64-joint arms): accepted, each arm's chain within the cap.
    path = tmp_path / "four_arms.urdf"
    path.write_text(two_arm(4, 64), encoding="utf-8")
    model = load_with_deadline(path)
    assert isinstance(model, robots.RobotModel) and model.n_dof == 64 and len(model.link_names) == 257


def test_concurrent_loads_agree_with_serial_ones():
    names = ["panda", "ur5", "zebra_zero", "puma560", "planar_3r"] * 2
    serial = {name: robots.load(name) for name in set(names)}
    results: dict[int, robots.RobotModel | BaseException] = {}

    def run(i, name):
        try:
            results[i] = robots.load(name)
        except BaseException as exc:
            results[i] = exc

    threads = [threading.Thread(target=run, args=(i, name), daemon=True) for i, name in enumerate(names)]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join(DEADLINE)
    assert not any(thread.is_alive() for thread in threads)
    for i, name in enumerate(names):
        model = results[i]
        assert isinstance(model, robots.RobotModel), model
        assert model.joint_names == serial[name].joint_names and model.ee_link == serial[name].ee_link
        q = model.q_default
        assert (model.fk(q) == serial[name].fk(q)).all()
