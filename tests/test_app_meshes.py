"""The displayed mesh poses of every bundled robot equal yourdfpy's own link transforms (headless viser)."""

from __future__ import annotations

import numpy as np
import pytest
import viser

import fi_core as fc
import robots
from app.view.robot_view import RobotView


@pytest.fixture(scope="module")
def server():
    s = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    yield s
    s.stop()


def pose(frame) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = fc.quaternion.as_matrix(np.asarray(frame.wxyz, dtype=float))
    T[:3, 3] = frame.position
    return T


@pytest.mark.parametrize("name", robots.available())
def test_every_mesh_is_where_yourdfpy_puts_it(server, name):
    model = robots.load(name)
    view = RobotView(server, model, f"/check_{name}", None)
    urdf = model.new_urdf()
    rng = np.random.default_rng(7)
    for q in (model.q_default, *rng.uniform(-2.0, 2.0, size=(3, model.chain.n_dof))):
        view.update(q)
        cfg = dict(zip(model.joint_names, q, strict=True))
        urdf.update_cfg({j: cfg.get(j, 0.0) for j in urdf.actuated_joint_names})
        assert view.placements
        for group, geom, T_group_geom, _mesh in view.placements:
            shown = pose(view.frames[group]) @ T_group_geom  # what the browser draws
            expected = urdf.get_transform(geom, urdf.base_link)
            np.testing.assert_allclose(shown, expected, rtol=0, atol=1e-6, err_msg=f"{name}: {geom}")
    view.remove()
