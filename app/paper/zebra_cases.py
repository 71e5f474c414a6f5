"""Cases I-III on the Zebra Zero: gains of section 6 (in cm), q(0), and the references we chose.

The paper gives the references only as pictures (Figs. 3 and 5) and Lambda only for Case I; each builder
says what it chose in its setup's ``notes``.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

import fi_core as fc
from app.paper.case_builder import AXES, CaseStart, dominant_plane, finish_case, length_text, start_case
from app.paper.case_setup import CaseSetup
from app.paper.zebra_geometry import ZebraGeometry, last_joint_link

PAPER_UNITS = "cm"
"""The paper tuned its Zebra Zero gains with lengths in centimetres."""

ROBOT = "zebra_zero"

# Zebra Zero: the paper's q(0), joints 4-6 locked in Cases I and II.
_Q0_ZEBRA = np.array([0.0, np.pi / 2, -np.pi, 0.0, np.pi / 2, 0.0])  # Case III
# Cases I-II: the wrist joints are locked, so their values only matter for display; zero as in the
# robots package's "paper q0 (3-DoF)" preset.
_Q0_ZEBRA_3DOF = np.array([0.0, np.pi / 2, -np.pi, 0.0, 0.0, 0.0])
_MASK_3DOF = (True, True, True, False, False, False)

# Gains of section 6 in the paper's units (cm for the Zebra Zero).
_CASE3_EXCESS = 4.0
_DLS_CM = {"dls_delta": 300.0, "dls_w0": 1e3}  # cm^2, cm^3


def _start_zebra(
    name: str, units: str, method: str, overrides: Mapping[str, Any], defaults: dict[str, Any], pose: bool = False
) -> tuple[CaseStart, ZebraGeometry]:
    """The Zebra Zero in ``units``: Cases I-II with the wrist locked, Case III (``pose``) with all joints."""
    start = start_case(
        name,
        units,
        method,
        overrides,
        robot=ROBOT,
        paper_units=PAPER_UNITS,
        q0=_Q0_ZEBRA if pose else _Q0_ZEBRA_3DOF,
        joint_mask=None if pose else _MASK_3DOF,
        defaults={**defaults, **_DLS_CM},
        position_rows=3,  # w0's unit: the task rows' w carries one length per position row
        case_keys=("ee_link",) if pose else (),
    )
    return start, ZebraGeometry.from_chain(start.chain, start.q0)


def _wrist_setup(start: CaseStart, geo: ZebraGeometry, **fields: Any) -> CaseSetup:
    """Cases I-II: the wrist centre follows the reference over one period of 8-10 s at dt = 1 ms."""
    return finish_case(start, dt=1e-3, ee_link=geo.wrist_link, ee_point=geo.wrist_point, reach=geo.reach(), **fields)


def build_case1(units: str, method: str, overrides: Mapping[str, Any]) -> CaseSetup:
    """Case I: a line past the shoulder axis (the internal singularity)."""
    start, geo = _start_zebra("case1", units, method, overrides, {"gamma": 1.0, "lambda_p": 2.0})
    s, u = start.scale, units
    # A horizontal straight line, there and back, from the initial wrist centre over the shoulder to
    # `beyond` behind it, tilted so that it misses the shoulder (joint-1) axis by `miss`. Near the axis
    # the reference moves across the plane that contains the axis and the wrist: exact tracking then
    # needs the base joint to swing by pi within ~2 miss / speed (speed ~ v / miss). Paper units (cm).
    miss, beyond, period = 0.5 * s, 30.0 * s, 10.0
    _, r0, a = geo.radial(geo.wrist)  # a: forward, in the arm's plane
    b = np.cross(geo.axis1, a)  # across the arm's plane
    # End point E = W0 - (r0 + beyond) a + x_e b; the line W0 -> E passes at `miss` from the axis.
    length = r0 + beyond
    x_e = miss * length / np.sqrt(r0**2 - miss**2)
    end = geo.wrist - length * a + x_e * b
    plane = dominant_plane(b)
    notes = (
        f"Reference: a horizontal straight line, there and back (cosine profile, period {period:g} s), from the "
        f"initial wrist centre over the shoulder to {length_text(beyond, u)} behind it, at the wrist's initial "
        f"height (l1 above the shoulder), tilted by {np.degrees(np.arctan2(x_e, length)):.2g} deg so that it "
        f"misses the shoulder (joint-1) axis by {length_text(miss, u)}. Crossing the axis' neighbourhood (twice) "
        "is the internal shoulder singularity: exact tracking needs the waist joint to swing by pi there. The "
        "paper shows its path only as a picture (Fig. 3).",
        "Controlled point: the wrist centre (joints 4-6 locked), as the paper's l1, l2 imply.",
        f"The figure's plane is the {AXES[plane[0]]}{AXES[plane[1]]} plane, the arm's plane at q1 = 0 (the "
        "paper's yz plane); the deviation at the crossings is mostly across it, so a top view is added.",
        "Lambda = 2 I and Gamma = I (paper); DLS delta = 300 cm^2, w0 = 10^3 cm^3 (paper, section 6).",
    )
    return _wrist_setup(
        start,
        geo,
        period=period,
        params=start.params(),
        reference=fc.Line(geo.wrist, end, period),
        notes=notes,
        plane=plane,
        task_note="line past the shoulder axis",
    )


def build_case2(units: str, method: str, overrides: Mapping[str, Any]) -> CaseSetup:
    """Case II: a circle whose far side leaves the workspace (the boundary singularity)."""
    start, geo = _start_zebra("case2", units, method, overrides, {"gamma": 1.0, "lambda_p": 2.0})
    u = units
    # A horizontal circle at the wrist's initial height, starting at the wrist and bulging outwards so
    # that its far side leaves the workspace (reach l1 + l2) by up to `excess`, then comes back.
    excess, period = 8.0 * start.scale, 8.0
    radius, a = geo.outward_circle(geo.wrist, excess)
    center = geo.wrist + radius * a
    notes = (
        f"Reference: a horizontal circle of radius {radius:.4g} {u} (period {period:g} s) at the wrist's initial "
        f"height, starting at the wrist; its far point lies {length_text(excess, u)} beyond the horizontal reach "
        f"at that height ({length_text(geo.radial_excess(center + radius * a), u)} beyond the sphere of radius "
        "l1 + l2), so it leaves the workspace and comes back (boundary singularity). The paper shows only Fig. 5.",
        "Lambda = 2 I (the paper gives Lambda only for Case I; we keep it). Gamma = I and 25 I (paper).",
        "Transition error: the largest position error within 1 s after each return of the reference into the "
        "workspace (|r - shoulder| <= l1 + l2).",
    )
    return _wrist_setup(
        start,
        geo,
        period=period,
        params=start.params(),
        reference=fc.Circle(center, radius, period, normal=geo.axis1, start_direction=-a),
        notes=notes,
        plane=dominant_plane(geo.axis1),
        task_note="circle partly outside the workspace",
    )


def build_case3(units: str, method: str, overrides: Mapping[str, Any]) -> CaseSetup:
    """Case III: a pose (position and orientation) that cannot be achieved on the far side of a circle."""
    defaults = {"gamma": 25.0, "lambda_p": 100.0, "lambda_o": 10.0}
    start, geo = _start_zebra("case3", units, method, overrides, defaults, pose=True)
    chain, u = start.chain, units
    # The flange (joint 6's frame), the end-effector of a 6-DoF arm without a tool; the model's gripper
    # tool point is "tool" (see notes: the lever arm from the wrist centre sets the trade-off).
    ee_link = start.case_kw.get("ee_link", last_joint_link(chain))
    chain.link_index(ee_link)  # raises naming the valid links
    T0 = chain.link_transform(start.q0, ee_link)
    quat_d = fc.quaternion.from_axis_angle(np.array([0.0, 1.0, 0.0]), np.pi)  # phi_d: pi about y (paper)
    R_d = fc.quaternion.as_matrix(quat_d)
    # The flange relative to the wrist centre, in the flange frame (the tool offset d6 along its axis).
    offset = T0[:3, :3].T @ (T0[:3, 3] - geo.wrist)
    # The position follows a horizontal circle whose far side is reachable by the flange alone but not
    # with the flange held at phi_d: there the wrist centre phi_d implies lies beyond l1 + l2, so position
    # and orientation conflict and the gains decide which one gives way.
    excess, period = _CASE3_EXCESS * start.scale, 8.0
    p0 = T0[:3, 3]
    radius, a = geo.outward_circle(p0 - R_d @ offset, excess)  # from the wrist centre phi_d implies at t = 0
    center = p0 + radius * a
    notes = (
        f"Reference: the flange follows a horizontal circle of radius {radius:.4g} {u} (period {period:g} s) "
        "starting at its initial position, with phi_d = rotation of pi about y held constant (paper). On the "
        f"far side the wrist centre that phi_d implies lies up to "
        f"{length_text(geo.radial_excess(center + radius * a - R_d @ offset), u)} beyond the sphere of radius "
        "l1 + l2: the pose cannot be fully achieved there (the flange position alone stays reachable). The paper "
        "does not give its path.",
        f"Controlled point: {ee_link!r} ({length_text(float(np.linalg.norm(offset)), u)} beyond the wrist "
        "centre): the flange, the end-effector of an arm without a tool (override ee_link='tool' for the model's "
        "gripper tip). Which of position and orientation gives way is set by lambda_p/lambda_o times the squared "
        "lever arm of the point about the wrist centre in the length unit, so the outcome depends on this choice "
        "and on the units.",
        "Gamma = 25 I, Theta(0) = 0, q(0) and phi_d as in the paper; Lambda_p = lambda_p I, Lambda_o = lambda_o I.",
        "Errors are reported after a 1 s transient: q(0) does not start at phi_d.",
    )
    return finish_case(
        start,
        period=period,
        dt=1e-3,
        unit_caveat=" Exact for the position rows only: the orientation rows are unitless, so in these units "
        "they see a different effective Gamma, and the position/orientation balance of Lambda_p, Lambda_o "
        "shifts (in metres orientation wins with all three gain pairs).",
        params=start.params(task="pose"),
        reference=fc.Circle(center, radius, period, normal=geo.axis1, start_direction=-a, quat=quat_d),
        notes=notes,
        ee_link=ee_link,
        ee_point=np.zeros(3),
        plane=dominant_plane(geo.axis1),
        reach=geo.reach(offset),
        task_note="circle, pose unreachable on the far side",
    )
