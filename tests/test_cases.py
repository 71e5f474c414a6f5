"""The case definitions of app/paper/cases.py: contents, unit conversion and validation (no plotting)."""

from __future__ import annotations

import dataclasses
import subprocess
import sys

import numpy as np
import pytest

import fi_core as fc
from app.paper import cases
from app.paper.reproduce import simulate


@pytest.mark.parametrize("name", list(cases.CASES))
def test_build_gives_a_runnable_setup_in_the_papers_units(name):
    setup = cases.build(name)
    assert setup.name == name
    assert setup.units == cases.CASES[name].paper_units
    assert setup.chain.n_dof == len(setup.q0)
    assert setup.duration > 0 and 0 < setup.dt <= 0.01
    assert setup.notes and all(isinstance(n, str) and n for n in setup.notes)
    sim = setup.simulation()
    snap = sim.step(setup.dt)
    # The reference starts where the controlled point starts: no jump at t = 0.
    assert snap.position_error_norm < 1e-9 * max(1.0, np.linalg.norm(snap.position))
    sample = setup.reference.sample(0.5)
    assert sample.position.shape == (3,) and np.all(np.isfinite(sample.position))


def test_case_parameters_are_the_papers():
    c1 = cases.build("case1")
    assert c1.params.gamma == 1.0 and c1.params.lambda_p == 2.0
    assert c1.params.dls_delta == 300.0 and c1.params.dls_w0 == 1e3
    assert c1.joint_mask == (True, True, True, False, False, False)
    np.testing.assert_allclose(c1.q0[:3], [0.0, np.pi / 2, -np.pi])
    c3 = cases.build("case3")
    assert c3.params.task == "pose" and c3.params.gamma == 25.0 and c3.joint_mask is None
    np.testing.assert_allclose(c3.q0, [0.0, np.pi / 2, -np.pi, 0.0, np.pi / 2, 0.0])
    R_d = fc.quaternion.as_matrix(c3.reference.sample(0.0).quat)
    np.testing.assert_allclose(R_d, np.diag([-1.0, 1.0, -1.0]), atol=1e-12)  # pi about y
    c4 = cases.build("case4", alpha_f=0.7)
    assert c4.params.position_axes == (0, 1) and c4.params.gamma == 5.0 and c4.params.lambda_p == 5.0
    np.testing.assert_allclose(c4.obstacle.center[:2], [2.0, 0.75])
    np.testing.assert_allclose(c4.obstacle.radii, 0.2)
    assert c4.obstacle.alpha == 0.7 and c4.params.obstacle is c4.obstacle
    assert [r.method for r in cases.CASES["case1"].runs] == ["fi", "dls", "pinv"]


def test_case1_reference_passes_close_to_the_shoulder_axis():
    setup = cases.build("case1")
    t = np.linspace(0.0, setup.duration, 2001)
    p = np.array([setup.reference.sample(ti).position for ti in t])
    center = setup.reach.center
    off_axis = np.linalg.norm((p - center)[:, :2], axis=1)  # distance to the vertical joint-1 axis
    assert 0.3 < off_axis.min() < 0.7  # cm: the neighbourhood of the internal singularity, not on it
    r = np.linalg.norm(p - center, axis=1)
    assert np.all((r > setup.reach.inner) & (r < setup.reach.outer))  # always inside the workspace


def test_case2_reference_leaves_the_workspace_and_comes_back():
    setup = cases.build("case2")
    t = np.linspace(0.0, setup.duration, 2001)
    margin = np.array([setup.reach.margin(setup.reference.sample(ti)) for ti in t])
    assert margin[0] > 0 and margin[-1] > 0 and margin.min() < -5.0  # cm beyond reach
    crossings = np.flatnonzero(np.diff(np.sign(margin)) != 0)
    assert len(crossings) == 2


@pytest.mark.parametrize("name", ["case1", "case2", "case4"])
def test_metres_and_centimetres_give_the_same_motion(name):
    """Converted gains make the position-task loop unit-invariant (the contract the app relies on)."""
    kw = {"duration": 0.6, "dt": 0.004}
    for method in ("fi", "dls"):
        cm = cases.build(name, "cm", method, **kw)
        m = cases.build(name, "m", method, **kw)
        if name == "case4":  # the obstacle row is unitless; compare the plain tracking task
            cm = dataclasses.replace(cm, params=cm.params.replace(obstacle=None), obstacle=None)
            m = dataclasses.replace(m, params=m.params.replace(obstacle=None), obstacle=None)
        assert m.params.gamma == pytest.approx(cm.params.gamma * 1e4)
        assert m.params.dls_delta == pytest.approx(cm.params.dls_delta * 1e-4)
        a, b = simulate(cm), simulate(m)
        np.testing.assert_allclose(a.q, b.q, atol=1e-9)
        np.testing.assert_allclose(a.error_norm / 100.0, b.error_norm, atol=1e-9)
    assert cases.build("case1", "m").params.dls_w0 == pytest.approx(1e-3)


def test_overrides_are_in_the_papers_units():
    assert cases.build("case2", "m", gamma=25.0).params.gamma == pytest.approx(25e4)
    assert cases.build("case2", duration=2.0, dt=0.002).n_steps == 1000
    assert cases.build("case3", ee_link="tool").ee_link == "tool"


def test_unknown_case_lists_the_valid_ones():
    with pytest.raises(fc.InvalidParameterError, match=r"case.*'case9'.*case1, case2, case3, case4"):
        cases.build("case9")


@pytest.mark.parametrize(
    ("kwargs", "pattern"),
    [
        ({"units": "mm"}, r"units.*'mm'.*'cm', 'm'"),
        ({"method": "newton"}, r"method.*'newton'.*'fi'"),
        ({"bogus": 1.0}, r"override for case1.*'bogus'.*gamma"),
        ({"alpha_f": 1.0}, r"override for case1.*'alpha_f'"),
        ({"duration": -1.0}, r"duration"),
        ({"dt": 2.0}, r"dt"),
        ({"joint_mask": (True,) * 6}, r"override for case1.*'joint_mask'"),
    ],
)
def test_bad_arguments_raise_naming_the_offender(kwargs, pattern):
    with pytest.raises(fc.InvalidParameterError, match=pattern):
        cases.build("case1", **kwargs)


def test_bad_ee_link_and_alpha_raise():
    with pytest.raises(fc.InvalidParameterError, match=r"link.*'nowhere'"):
        cases.build("case3", ee_link="nowhere")
    with pytest.raises(fc.InvalidParameterError, match=r"alpha_f"):
        cases.build("case4", alpha_f=-1.0)


def test_cases_module_imports_neither_viser_nor_matplotlib():
    code = "import sys, app.paper.cases; print(any(m in sys.modules for m in ('viser', 'matplotlib')))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"


def test_public_names_exist():
    """``cases.__all__`` is the API the app, the sweep and the reproduction import: no stale names."""
    missing = [name for name in cases.__all__ if not hasattr(cases, name)]
    assert not missing
    assert {"CASES", "TRANSIENT", "UNITS", "CaseSetup", "RunSpec", "build", "build_run"} <= set(cases.__all__)
