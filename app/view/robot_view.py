"""One displayed robot: the URDF's visual meshes, posed by ``fi_core``'s forward kinematics.

The meshes are read from ``model.new_urdf()`` (the same yourdfpy scene that ``viser.extras.ViserUrdf``
reads), but instead of ViserUrdf's nested frame per URDF joint, updated through yourdfpy's own forward
kinematics at every frame (about 3.5 ms per robot per frame for a UR5, i.e. more than half a core for
three robots at 60 Hz), every mesh hangs under one frame per *actuated* joint of the chain, whose world
pose is ``T_world_joint`` from ``fi_core``. A frame is then n pose updates, skipped when q is unchanged.
Links off the chain (fingers, the flange beyond ``ee_link``) ride rigidly on their chain ancestor.

A ghost is drawn in one translucent colour and fades with its separation from the main arm: invisible
while it coincides with it (it would only tint it), fully shown once it has clearly parted.
"""

from __future__ import annotations

import io
import threading
import weakref
from typing import Any, NamedTuple

import numpy as np
import viser

import fi_core as fc

GHOST_OPACITY = 0.3
"""Opacity of a ghost that has clearly parted from the main arm."""
FADE_START = 0.01
"""Separation (``ArmFrame.separation``) below which a ghost is hidden."""
FADE_FULL = 0.05
"""Separation at which a ghost reaches ``GHOST_OPACITY``."""
FADE_LEVELS = 4
"""Opacity steps between hidden and full (fewer messages than a continuous fade)."""
GHOST_DETAIL = 120
"""A ghost's mesh keeps one vertex per cell of 1/GHOST_DETAIL of the robot's size (5 mm on a UR5 or a Panda):
a translucent one-colour shape shows no finer detail, and every browser loads 6-8x fewer bytes of it (UR5:
1.9 MB per ghost -> 0.3 MB; Panda: 6.1 MB -> 0.8 MB)."""


def ghost_opacity(separation: float) -> float:
    """Opacity of a ghost at this separation from the main arm: 0 until ``FADE_START``, then up to
    ``GHOST_OPACITY`` at ``FADE_FULL``, in ``FADE_LEVELS`` steps."""
    x = (separation - FADE_START) / (FADE_FULL - FADE_START)
    level = np.ceil(np.clip(x, 0.0, 1.0) * FADE_LEVELS) / FADE_LEVELS
    return float(GHOST_OPACITY * level)


def mesh_placements(model: Any, urdf: Any) -> list[tuple[int, str, np.ndarray, Any]]:
    """Each visual mesh as (joint group, geometry name, T_group_geom (4, 4), trimesh in the URDF's frame).

    Group 0 is the fixed base, group k the frame moved by actuated joint k-1; a mesh's world pose is
    ``T_world_group(q) @ T_group_geom``.
    """
    chain = model.chain
    state = chain.forward(np.zeros(chain.n_dof))
    T_group0 = np.concatenate((np.eye(4)[None], state.T_world_joint), axis=0)
    scene = urdf.scene
    parents = scene.graph.transforms.parents
    chain_links = set(chain.link_names)
    out = []
    for geom_name, mesh in scene.geometry.items():
        anchor = parents.get(geom_name)
        while anchor is not None and anchor not in chain_links:
            anchor = parents.get(anchor)
        if anchor is None:  # not attached to the chain at all (e.g. a second arm): not shown
            continue
        group = int(np.count_nonzero(chain.ancestor_mask(anchor)))
        T_world_anchor = state.T_world_link[chain.link_index(anchor)]
        T_group_geom = np.linalg.inv(T_group0[group]) @ T_world_anchor @ urdf.get_transform(geom_name, anchor)
        out.append((group, geom_name, T_group_geom, mesh))
    return out


def cluster_vertices(vertices: np.ndarray, faces: np.ndarray, cell: float) -> tuple[np.ndarray, np.ndarray]:
    """A coarser mesh: the vertices in each cube of side ``cell`` merged into their mean (vertex clustering).

    Triangles whose corners fall into fewer than three cubes vanish, as do repeats. Every vertex kept lies
    within ``cell * sqrt(3)`` of an original one and the other way round, so the shape moves by at most that.

    Args:
        vertices: (V, 3) float32, in the mesh's unit.
        faces: (F, 3) vertex indices.
        cell: Cube side, same unit (> 0).

    Returns:
        ``(vertices (V', 3) float32, faces (F', 3) uint32)``.
    """
    keys = np.floor(np.asarray(vertices, dtype=float) / cell).astype(np.int64)
    _, inverse, counts = np.unique(keys, axis=0, return_inverse=True, return_counts=True)
    inverse = inverse.reshape(-1)
    sums = np.zeros((len(counts), 3))
    np.add.at(sums, inverse, vertices)
    f = inverse[np.asarray(faces)]
    f = f[(f[:, 0] != f[:, 1]) & (f[:, 1] != f[:, 2]) & (f[:, 0] != f[:, 2])]
    _, first = np.unique(np.sort(f, axis=1), axis=0, return_index=True)  # one of each triangle, in order
    return (sums / counts[:, None]).astype(np.float32), f[np.sort(first)].astype(np.uint32)


class ModelMeshes(NamedTuple):
    """A robot's display meshes, in the frames the view poses (see :func:`model_meshes`)."""

    placements: tuple[tuple[int, str, np.ndarray, Any], ...]
    """:func:`mesh_placements`: (group, geometry name, T_group_geom, mesh in the URDF's frame)."""
    meshes: dict[int, list[Any]]
    """group -> its trimesh meshes in the group's frame (the true colours)."""
    merged: dict[int, tuple[np.ndarray, np.ndarray]]
    """group -> (vertices (V, 3), faces (F, 3)) of its meshes merged and coarsened (a ghost's one colour,
    :func:`cluster_vertices`)."""
    glbs: dict[int, list[bytes]]
    """group -> each of its meshes as a GLB file (what ``add_mesh_trimesh`` sends), exported once per model:
    every view of it, in every classroom seat, shares these bytes."""


_GROUPS: dict[int, tuple[weakref.ref, ModelMeshes]] = {}
_GROUPS_LOCK = threading.Lock()


def model_meshes(model: Any) -> ModelMeshes:
    """The robot's meshes per joint group, loaded once per model object (from ``model.new_urdf()``).

    The main arm and its ghosts show the same robot, and a switch back to a robot shown before finds it here:
    its URDF and meshes are not read again (bundled models are shared and immutable, ``robots.shared``). The
    meshes are shared read-only.
    """
    key = id(model)
    with _GROUPS_LOCK:
        hit = _GROUPS.get(key)
    if hit is not None and hit[0]() is model:
        return hit[1]
    placements = tuple(mesh_placements(model, model.new_urdf()))  # never the simulation's urdf
    meshes: dict[int, list[Any]] = {}
    for group, _name, T_group_geom, mesh in placements:
        m = mesh.copy()  # the URDF's mesh stays in its own frame
        m.apply_transform(T_group_geom)
        meshes.setdefault(group, []).append(m)
    merged = {}
    for group, ms in meshes.items():  # numpy, not trimesh.util.concatenate: it packs textures (0.3 s a robot)
        offsets = np.cumsum([0] + [len(m.vertices) for m in ms[:-1]])
        vertices = np.vstack([np.asarray(m.vertices, dtype=np.float32) for m in ms])
        faces = np.vstack([np.asarray(m.faces, dtype=np.uint32) + o for m, o in zip(ms, offsets, strict=True)])
        merged[group] = (vertices, faces)
    if merged:
        every = np.vstack([v for v, _ in merged.values()])
        cell = float(np.linalg.norm(every.max(axis=0) - every.min(axis=0))) / GHOST_DETAIL
        merged = {group: cluster_vertices(v, f, cell) for group, (v, f) in merged.items()}
    glbs = {group: [_glb(m) for m in ms] for group, ms in meshes.items()}
    result = ModelMeshes(placements, meshes, merged, glbs)
    with _GROUPS_LOCK:
        # Forgotten with the model (an id is reused only after its object is gone).
        _GROUPS[key] = (weakref.ref(model, lambda _ref, k=key: _GROUPS.pop(k, None)), result)
    return result


def _glb(mesh: Any) -> bytes:
    with io.BytesIO() as buffer:
        mesh.export(buffer, file_type="glb")
        return buffer.getvalue()


class RobotView:
    """One robot in the scene.

    Args:
        server: The viser server.
        model: The robot (``chain``, ``new_urdf()``).
        root: Scene node under which everything is placed.
        color: RGB of a translucent ghost (meshes merged per joint, one colour); None for the true colours.
    """

    def __init__(self, server: viser.ViserServer, model: Any, root: str, color: tuple | None) -> None:
        loaded = model_meshes(model)
        self.placements = loaded.placements
        groups, merged, glbs = loaded.meshes, loaded.merged, loaded.glbs
        chain = model.chain
        self.root = server.scene.add_frame(root, show_axes=False)
        self.frames = [server.scene.add_frame(f"{root}/g{k}", show_axes=False) for k in range(chain.n_dof + 1)]
        self.meshes: list[Any] = []
        for k, ms in groups.items():
            if color is None:
                for i in range(len(ms)):  # add_mesh_trimesh, without exporting the mesh again
                    self.meshes.append(server.scene.add_glb(f"{root}/g{k}/m{i}", glbs[k][i]))
            else:
                vertices, faces = merged[k]
                self.meshes.append(
                    server.scene.add_mesh_simple(
                        f"{root}/g{k}/merged",
                        vertices,
                        faces,
                        color=color,
                        opacity=GHOST_OPACITY,
                        cast_shadow=False,
                        receive_shadow=False,
                        visible=False,
                    )
                )
        self._chain = chain
        self._q: np.ndarray | None = None
        self._visible = True
        self.opacity = GHOST_OPACITY if color is None else 0.0
        """Opacity shown (a ghost starts hidden until it parts from the main arm)."""

    def update(self, q: np.ndarray) -> None:
        """Pose the robot at q (n,); nothing is sent if q moved less than 1e-6 since the last update."""
        if self._q is not None and np.max(np.abs(q - self._q), initial=0.0) < 1e-6:
            return
        self._q = np.array(q, dtype=float)
        T = self._chain.forward(self._q).T_world_joint  # (n, 4, 4)
        wxyz = fc.quaternion.from_matrix(T[:, :3, :3])
        for k, frame in enumerate(self.frames[1:]):
            frame.wxyz = wxyz[k]
            frame.position = T[k, :3, 3]

    def fade(self, separation: float) -> None:
        """A ghost: hidden while it coincides with the main arm, fading in as it parts."""
        opacity = ghost_opacity(separation)
        if opacity != self.opacity:
            for mesh in self.meshes:
                mesh.visible = opacity > 0.0
                if opacity > 0.0:
                    mesh.opacity = opacity
            self.opacity = opacity

    def set_visible(self, visible: bool) -> None:
        if visible != self._visible:
            self.root.visible = visible
            self._visible = visible
            if not visible:
                self._q = None  # pose again when shown

    def remove(self) -> None:
        self.root.remove()
