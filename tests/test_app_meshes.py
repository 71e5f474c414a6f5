"""The displayed mesh poses of every bundled robot equal yourdfpy's own link transforms (headless viser)."""

from __future__ import annotations

import numpy as np
import pytest
import viser

import fi_core as fc
import robots
from app.view.robot_view import GHOST_DETAIL, RobotView, model_meshes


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


def _nearest(points: np.ndarray, cloud: np.ndarray) -> np.ndarray:
    """Distance from each of ``points`` (P, 3) to its nearest point of ``cloud`` (C, 3), brute force in chunks."""
    out = np.empty(len(points))
    for i in range(0, len(points), 256):
        d = np.linalg.norm(points[i : i + 256, None, :] - cloud[None, :, :], axis=-1)
        out[i : i + 256] = d.min(axis=1)
    return out


@pytest.mark.parametrize("name", robots.available())
def test_a_ghosts_mesh_is_coarser_and_stays_within_a_cell_of_the_robots_shape(name):
    model = robots.load(name)
    loaded = model_meshes(model)
    every = np.vstack([np.asarray(m.vertices) for ms in loaded.meshes.values() for m in ms])
    cell = float(np.linalg.norm(every.max(axis=0) - every.min(axis=0))) / GHOST_DETAIL
    rng = np.random.default_rng(3)
    original_bytes = coarse_bytes = 0
    for group, (vertices, faces) in loaded.merged.items():
        originals = np.vstack([np.asarray(m.vertices) for m in loaded.meshes[group]])
        original_bytes += 12 * len(originals) + 12 * sum(len(m.faces) for m in loaded.meshes[group])
        originals = np.unique(originals, axis=0)  # a mesh repeats a vertex for each face it shares
        coarse_bytes += vertices.nbytes + faces.nbytes
        assert vertices.dtype == np.float32 and faces.dtype == np.uint32 and len(faces)
        assert faces.max() < len(vertices)
        assert np.all((faces[:, 0] != faces[:, 1]) & (faces[:, 1] != faces[:, 2]) & (faces[:, 0] != faces[:, 2]))
        sample = originals[rng.choice(len(originals), size=min(len(originals), 500), replace=False)]
        reach = cell * np.sqrt(3.0) * (1 + 1e-5)
        assert _nearest(sample, vertices).max() <= reach, f"{name} g{group}: a part of the robot lost"
        kept = vertices[rng.permutation(len(vertices))[:500]]
        assert _nearest(kept, originals).max() <= reach, f"{name} g{group}: a vertex off the robot"
    if name in ("ur5", "panda"):  # the meshes that filled a classroom seat's memory
        assert coarse_bytes * 4 < original_bytes, (coarse_bytes, original_bytes)


def test_a_robots_meshes_are_exported_once_however_many_views_show_it(server, monkeypatch):
    # A classroom builds one main arm per seat: each used to export every mesh to GLB again (and keep its
    # own copy of the bytes).
    import trimesh

    model = robots.load("puma560")  # a model object of its own: nothing cached for it yet
    exports = []
    real = trimesh.Trimesh.export
    monkeypatch.setattr(trimesh.Trimesh, "export", lambda self, *a, **k: (exports.append(1), real(self, *a, **k))[1])
    views = [RobotView(server, model, f"/exports_{i}", None) for i in range(3)]
    n_meshes = sum(len(ms) for ms in model_meshes(model).meshes.values())
    assert n_meshes and len(exports) == n_meshes
    for view in views:
        assert len(view.meshes) == n_meshes
        view.remove()
