"""The lessons file: it parses, every name it uses exists, every gain is one the simulation accepts, and a
teacher's typo gets an error naming the step and the key."""

from __future__ import annotations

import subprocess
import sys
import textwrap

import numpy as np
import pytest

import fi_core as fc
import robots
from app import trajectories
from app.lessons import LESSONS_FILE, LessonError, check_choices, load_lessons
from app.paper import cases


@pytest.fixture(scope="module")
def lessons():
    return load_lessons()


def test_the_bundled_lessons_cover_what_the_issue_asks_for(lessons):
    ids = [lesson.id for lesson in lessons]
    assert ids == ["singularity", "pinv", "dls", "filtering", "paper", "ellipsoids"]
    paper = lessons[ids.index("paper")]
    assert [step.scene.case for step in paper.steps] == ["case1", "case2", "case3", "case4"]
    singular = lessons[ids.index("singularity")]
    assert {step.scene.preset for step in singular.steps} >= {"elbow singular", "wrist singular", "shoulder singular"}
    assert any(step.scene.filter_view for step in lessons[ids.index("filtering")].steps)
    assert all(step.scene.ellipsoids for step in lessons[ids.index("ellipsoids")].steps)
    for lesson in lessons:
        for step in lesson.steps:
            assert len(step.text.split()) >= 15, f"{lesson.id}: {step.title!r} says too little"
            assert "\n" not in step.text  # reflowed for the panel


def test_every_name_in_the_lessons_exists(lessons):
    check_choices(
        lessons,
        robots={name: tuple(robots.load(name).presets) for name in robots.available()},
        targets=("drag", *trajectories.TRAJECTORIES),
        cases=tuple(cases.CASES),
    )


def test_singular_presets_of_the_first_lesson_are_singular_for_its_task(lessons):
    # The text says sigma_min is 0 at each singular preset: true for the pose task's 6 x 6 Jacobian.
    for step in lessons[0].steps:
        model = robots.load(step.scene.robot)
        J = model.jacobian(model.presets[step.scene.preset])
        rows = J if step.scene.task == "pose" else J[:3]
        sigma_min = fc.singular_values(rows)[-1]
        if "singular" in step.scene.preset:
            assert sigma_min < 1e-8, step.title
        else:
            assert sigma_min > 0.1, step.title


def test_every_gain_in_the_lessons_is_accepted_by_the_simulation(lessons):
    # Every gain goes where the lesson player sends it: "speed" to the trajectory, "alpha_f" to the obstacle,
    # the rest to SimulationParams; one that goes nowhere is an error, not skipped.
    fields = fc.SimulationParams.__dataclass_fields__
    checked = set()
    for lesson in lessons:
        for step in lesson.steps:
            gains = dict(step.scene.gains)
            speed, alpha_f = gains.pop("speed", None), gains.pop("alpha_f", None)
            assert set(gains) <= set(fields), (step.title, sorted(set(gains) - set(fields)))
            task = {} if step.scene.task is None else {"task": step.scene.task}
            fc.SimulationParams(**task, **gains)  # raises on a value the simulation refuses
            if alpha_f is not None:
                fc.Obstacle(np.zeros(3), alpha=alpha_f)  # raises on a value the obstacle refuses
            if speed is not None:
                trajectories.Retimed(fc.StaticPose(np.zeros(3)), speed=speed)  # raises on a refused speed
            checked |= set(step.scene.gains)
    assert {"gamma", "speed"} <= checked  # the lessons do tune gains of both destinations


def test_the_default_ghosts_never_duplicate_the_main_method(lessons):
    for lesson in lessons:
        for step in lesson.steps:
            if step.scene.ghosts is not None:
                assert (step.scene.method or "fi") not in step.scene.ghosts


def _write(tmp_path, body: str):
    path = tmp_path / "lessons.toml"
    path.write_text(textwrap.dedent(body), encoding="utf-8")
    return path


GOOD_STEP = """
[[lesson]]
id = "a"
title = "A"
  [[lesson.step]]
  title = "one"
  text = "some text"
    [lesson.step.scene]
"""


@pytest.mark.parametrize(
    ("scene", "match"),
    [
        ('robt = "ur5"', r"lesson 'a' step 1 scene: unknown key 'robt'; valid keys: robot"),
        ("gamma = -1.0", r"gamma = -1.0 is outside"),
        ('gamma = "big"', r"gamma must be a finite number"),
        ("gamma = nan", r"gamma must be a finite number"),
        ('method = "magic"', r"method = 'magic' is not one of fi, dls, pinv, transpose"),
        ('task = "twist"', r"task = 'twist' is not one of position, pose"),
        ('method = "dls"\nghosts = ["dls"]', r"include the main method 'dls'"),
        ('ghosts = ["fi"]', r"include the main method 'fi'"),
        ('ghosts = ["ghost"]', r"ghosts = \['ghost'\] must be a list of"),
        ('plots = ["error", "error"]', r"lists a name twice"),
        ('filter_view = "yes"', r"filter_view must be true or false"),
        ('case = "case1"\nrobot = "ur5"', r"takes no robot, preset or target"),
        ('preset = "default"', r"needs a robot"),
    ],
)
def test_a_bad_scene_is_refused_with_the_step_and_key(tmp_path, scene, match):
    with pytest.raises(LessonError, match=match):
        load_lessons(_write(tmp_path, GOOD_STEP + "    " + scene.replace("\n", "\n    ") + "\n"))


@pytest.mark.parametrize(
    ("body", "match"),
    [
        ("", r"expected at least one \[\[lesson\]\] table"),
        ('[[lesson]]\nid = "a"\ntitle = "A"\n', r"lesson 'a': expected at least one \[\[lesson.step\]\]"),
        ('[[lesson]]\nid = ""\n', r"lesson 1: id must be a non-empty string"),
        ("[[lesson\n", r"is not valid TOML"),
        (GOOD_STEP + GOOD_STEP, r"lesson id 'a' is used twice"),
    ],
)
def test_a_malformed_file_is_refused(tmp_path, body, match):
    with pytest.raises(LessonError, match=match):
        load_lessons(_write(tmp_path, body))


def test_a_missing_file_names_the_path(tmp_path):
    with pytest.raises(LessonError, match=r"nope.toml"):
        load_lessons(tmp_path / "nope.toml")


def test_unknown_names_are_refused_with_the_choices(tmp_path):
    lessons = load_lessons(_write(tmp_path, GOOD_STEP + '    robot = "ur6"\n'))
    with pytest.raises(LessonError, match=r"robot = 'ur6' is not one of 'ur5'"):
        check_choices(lessons, robots={"ur5": ("default",)}, targets=("drag",), cases=())
    lessons = load_lessons(_write(tmp_path, GOOD_STEP + '    robot = "ur5"\n    preset = "folded"\n'))
    with pytest.raises(LessonError, match=r"preset = 'folded' is not one of 'default'"):
        check_choices(lessons, robots={"ur5": ("default",)}, targets=("drag",), cases=())


def test_the_lessons_module_imports_no_viser():
    code = "import sys, app.lessons; app.lessons.load_lessons(); print('viser' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"


def test_the_lessons_file_ships_with_the_package():
    assert LESSONS_FILE.is_file() and LESSONS_FILE.parent.name == "lessons"
