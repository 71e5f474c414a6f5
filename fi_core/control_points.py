"""Points fixed on links where the obstacle objective (eqs. 36-37) is evaluated."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fi_core.chain import Chain
from fi_core.exceptions import InvalidParameterError, ShapeError
from fi_core.validation import check_array, check_choice


@dataclass(frozen=True, eq=False)  # array fields: compare by identity
class ControlPoints:
    """Points fixed on links where the obstacle objective is evaluated."""

    links: tuple[int, ...]
    """(P,) link indices in the chain."""
    points: np.ndarray
    """(P, 3) coordinates in each link's frame, m."""

    def __post_init__(self) -> None:
        pts = check_array("control points", self.points, (3,)).reshape(-1, 3)
        links = tuple(self.links)
        if any(isinstance(i, bool) or not isinstance(i, (int, np.integer)) for i in links):
            raise InvalidParameterError("control point links", self.links, "link indices (int)")
        if len(links) != len(pts) or not links:
            raise InvalidParameterError("control points", (links, pts.shape), "one point per link, at least one")
        object.__setattr__(self, "links", tuple(int(i) for i in links))
        object.__setattr__(self, "points", pts)


CONTROL_POINT_MODES = ("ee", "joints", "links")


def _point3(name: str, value) -> np.ndarray:
    arr = check_array(name, value, (3,))
    if arr.shape != (3,):
        raise ShapeError(name, arr.shape, "(3,)")
    return arr


def make_control_points(
    chain: Chain, mode: str, ee_link: int, ee_point: np.ndarray, per_link: int = 3
) -> ControlPoints:
    """Control points for the obstacle objective.

    Args:
        chain: The chain.
        mode: "ee" (the end-effector point only, as in the paper's Fig. 9a), "joints" (every actuated
            joint's origin and the end-effector) or "links" (those plus ``per_link`` points evenly spaced
            along each segment between consecutive joints, as in Fig. 9b).
        ee_link: Link index of the end-effector.
        ee_point: (3,) end-effector point in that link's frame.
        per_link: Intermediate points per segment for "links".
    """
    check_choice("control point mode", mode, CONTROL_POINT_MODES)
    ee_link = chain.link_index(ee_link)
    if isinstance(per_link, bool) or not isinstance(per_link, (int, np.integer)) or per_link < 0:
        raise InvalidParameterError("per_link", per_link, "a non-negative integer")
    ee_point = _point3("ee_point", ee_point)
    if mode == "ee":
        return ControlPoints((ee_link,), ee_point[None])
    # The moved frame of actuated joint k is the child link of that joint, up to fixed offsets: use
    # each actuated joint's child link origin, which lies on the joint.
    links, points = [], []
    joint_links = [chain.link_index(j.child) for j in chain.joints if j.joint_type != "fixed"]
    joint_links = [i for i in joint_links if i <= ee_link]
    anchors = [(i, np.zeros(3)) for i in joint_links] + [(ee_link, ee_point)]
    for i, p in anchors:
        links.append(i)
        points.append(p)
    if mode == "links":
        # A point along the segment from anchor a to anchor b is fixed in a's link when b's position is
        # constant in a's frame, i.e. when no actuated joint lies between them other than b's own.
        q0 = np.zeros(chain.n_dof)
        state = chain.forward(q0)
        for (ia, pa), (ib, pb) in zip(anchors[:-1], anchors[1:], strict=True):
            T_a = state.T_world_link[ia]
            T_b = state.T_world_link[ib]
            pb_world = T_b[:3, :3] @ pb + T_b[:3, 3]
            pb_in_a = T_a[:3, :3].T @ (pb_world - T_a[:3, 3])
            for s in np.arange(1, per_link + 1) / (per_link + 1):
                links.append(ia)
                points.append(pa + s * (pb_in_a - pa))
    return ControlPoints(tuple(links), np.array(points))
