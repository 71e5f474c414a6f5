"""The four case studies of the paper's section 6 as pure data: robot, gains, reference, duration.

Each case is built on ``fi_core`` and ``robots`` only (no viser, no matplotlib), so the headless
reproduction (:mod:`app.paper.reproduce`) and the browser app's presets run exactly the same setups.

Units. Cases I-III were tuned by the paper with lengths in centimetres (Gamma = I and 25 I, the DLS damping
delta = 300 cm^2 and threshold w0 = 10^3 cm^3); Case IV is the unitless planar arm (l = 2, 1, 1), which we
read as metres. :func:`build` returns a setup in the paper's units by default, or in any of ``UNITS``:
lengths scale by ``s`` (cm -> m: s = 0.01), Gamma by ``1/s^2``, delta by ``s^2`` and w0 by ``s^3`` (three
position rows), which leaves the closed loop unchanged for the position tasks (Cases I, II and IV without
the obstacle row). Rows that are not lengths do not scale: the orientation rows of Case III and the
obstacle row of Case IV then see a Gamma ``1/s^2`` times larger or smaller than in the paper's units, so
those two cases are exact only in their paper units (``CaseSetup.notes`` says so).

What the paper leaves open (the references, Lambda in Cases II and III, the planar arm's q(0), the
durations and the step) is chosen here and recorded in each setup's ``notes``.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

import fi_core as fc
import robots
from fi_core.validation import check_choice, check_scalar

UNITS = ("cm", "m")
"""Length units a case can be built in."""

_METRES_PER_UNIT = {"cm": 0.01, "m": 1.0}

TRANSIENT = 1.0
"""Seconds excluded from the error statistics (Theta(0) = 0 and the initial orientation mismatch)."""


# ---------------------------------------------------------------------------------------------- records
@dataclass(frozen=True)
class Reach:
    """The reachable set of a point of the arm: a spherical shell about the shoulder.

    Used to tell when a reference lies outside the workspace (Case II) or when a pose cannot be achieved
    (Case III: the wrist centre that the desired pose implies must lie in the shell).
    """

    center: np.ndarray
    """(3,) shoulder centre (intersection of the first two joint axes), setup units."""
    inner: float
    """Inner radius |l2 - l1|, setup units."""
    outer: float
    """Outer radius l1 + l2, setup units."""
    offset: np.ndarray = field(default_factory=lambda: np.zeros(3))
    """(3,) controlled point relative to the wrist centre, in the end-effector frame (0: the wrist itself)."""

    def wrist_target(self, sample: fc.ReferenceSample) -> np.ndarray:
        """(3,) where the wrist centre must be for the desired pose ``sample``."""
        R = fc.quaternion.as_matrix(sample.quat)
        return sample.position - R @ self.offset

    def margin(self, sample: fc.ReferenceSample) -> float:
        """Signed distance inside the shell (> 0 reachable, < 0 outside), setup units."""
        r = float(np.linalg.norm(self.wrist_target(sample) - self.center))
        return min(self.outer - r, r - self.inner)

    def reachable(self, sample: fc.ReferenceSample) -> bool:
        return self.margin(sample) >= 0.0

    def margins(self, positions: np.ndarray, quats: np.ndarray) -> np.ndarray:
        """:meth:`margin` of many desired poses at once: positions (T, 3), quats (T, 4) -> (T,)."""
        R = fc.quaternion.as_matrix(quats)  # (T, 3, 3)
        r = np.linalg.norm(positions - R @ self.offset - self.center, axis=-1)
        return np.minimum(self.outer - r, r - self.inner)


@dataclass(frozen=True)
class RunSpec:
    """One run of a case in the reproduction (one curve in its figures)."""

    label: str
    """Legend text, e.g. "FI, Γ = 25 I"."""
    method: str
    """One of ``fi_core.METHODS``."""
    overrides: tuple[tuple[str, Any], ...] = ()
    """``build`` overrides, in the case's paper units (e.g. ``(("gamma", 25.0),)``)."""

    @property
    def key(self) -> str:
        """File-name friendly identifier, e.g. "fi_gamma25"."""
        parts = [self.method] + [f"{k.replace('_', '')}{_fmt(v)}" for k, v in self.overrides]
        return "_".join(parts)


@dataclass(frozen=True)
class CaseSetup:
    """Everything needed to run one case with one method: pure data plus :meth:`simulation`."""

    name: str
    """"case1" .. "case4"."""
    title: str
    """Human title, e.g. "Case I - internal singularities"."""
    robot: str
    """Bundled robot name for ``robots.load``."""
    chain: fc.Chain
    """The kinematic chain in ``units`` (the bundled model scaled for cm)."""
    q0: np.ndarray
    """(n,) initial configuration, rad."""
    joint_mask: tuple[bool, ...] | None
    """Per joint, True if actuated in this case (Case I/II lock the last three)."""
    params: fc.SimulationParams
    """Gains and method, in ``units`` (Gamma in 1/(s unit^2), delta in unit^2, w0 in unit^3)."""
    reference: fc.Reference
    """The desired trajectory, anything with ``sample(t)``; lengths in ``units``."""
    duration: float
    """Simulated time, s."""
    dt: float
    """Integration step, s."""
    obstacle: fc.Obstacle | None
    """The obstacle objective (Case IV), also in ``params.obstacle``."""
    control_points: str
    """Where the obstacle objective is evaluated: a ``fi_core.CONTROL_POINT_MODES`` mode."""
    units: str
    """"cm" or "m": the length unit of chain, reference, gains and every reported error."""
    notes: tuple[str, ...]
    """What was chosen where the paper is silent, and caveats of the chosen units."""
    ee_link: str
    """Link carrying the controlled point."""
    ee_point: np.ndarray
    """(3,) controlled point in ``ee_link``'s frame, ``units`` (the wrist centre in Cases I-II)."""
    plane: tuple[int, int]
    """World axes of the plane the paper plots the trajectory in, e.g. (0, 2)."""
    reach: Reach | None = None
    """The workspace shell of the controlled point (Cases I-III), or None."""
    task_note: str = ""
    """Short description of the reference for plots and logs."""

    def simulation(self) -> fc.Simulation:
        """A fresh closed loop at t = 0, q = q0, Theta = 0."""
        cp = None
        ee_index = self.chain.link_index(self.ee_link)
        if self.obstacle is not None:
            cp = fc.make_control_points(self.chain, self.control_points, ee_index, self.ee_point)
        return fc.Simulation(
            self.chain,
            self.params,
            self.reference,
            self.q0,
            ee_link=ee_index,
            ee_point=self.ee_point,
            control_points=cp,
        )

    @property
    def n_steps(self) -> int:
        return round(self.duration / self.dt)


@dataclass(frozen=True)
class CaseSpec:
    """A case of section 6: its runs and the builder that makes a :class:`CaseSetup`."""

    name: str
    title: str
    robot: str
    paper_units: str
    """Units the paper's gains were given in."""
    runs: tuple[RunSpec, ...]
    """The runs the reproduction compares (the paper's figure for this case)."""
    claim: str
    """What the paper says this case shows."""
    builder: Callable[..., CaseSetup] = field(repr=False)


# ---------------------------------------------------------------------------------------------- helpers
def _fmt(value: Any) -> str:
    if isinstance(value, float) and value.is_integer():
        return str(int(value))
    return str(value).replace(".", "p")


def _check_units(units: str) -> str:
    if units not in UNITS:
        raise fc.InvalidParameterError("units", units, "one of " + ", ".join(repr(u) for u in UNITS))
    return units


def _model(name: str):
    return robots.load(name)


def _scaled_chain(model, scale_from_m: float) -> fc.Chain:
    return model.chain if scale_from_m == 1.0 else model.chain.scaled(scale_from_m)


def _closest_point(o1, d1, o2, d2) -> np.ndarray:
    """Midpoint of the common perpendicular of two lines (their intersection if they meet)."""
    w = o1 - o2
    a, b, c = d1 @ d1, d1 @ d2, d2 @ d2
    d, e = d1 @ w, d2 @ w
    den = a * c - b * b
    if den < 1e-12:  # parallel: any point of the first line
        return o1.copy()
    s = (b * e - c * d) / den
    t = (a * e - b * d) / den
    return 0.5 * ((o1 + s * d1) + (o2 + t * d2))


@dataclass(frozen=True)
class _ArmGeometry:
    """Where the Zebra Zero's shoulder and wrist are at q0, in setup units."""

    shoulder: np.ndarray  # (3,) intersection of axes 1 and 2
    axis1: np.ndarray  # (3,) direction of the base joint's axis (vertical)
    wrist: np.ndarray  # (3,) intersection of axes 4 and 5
    wrist_link: str  # link moved by joints 1-3 only, carrying the wrist centre
    wrist_point: np.ndarray  # (3,) wrist centre in that link's frame
    l1: float  # shoulder -> elbow
    l2: float  # elbow -> wrist


def _arm_geometry(chain: fc.Chain, q0: np.ndarray) -> _ArmGeometry:
    state = chain.forward(q0)
    origins = state.T_world_joint[:, :3, 3]
    axes = state.T_world_joint[:, :3, 2]  # each actuated joint frame's z axis is its world axis
    shoulder = _closest_point(origins[0], axes[0], origins[1], axes[1])
    # Axes 2 and 3 are parallel: the elbow is the point of axis 3 closest to the shoulder.
    a3 = axes[2] / np.linalg.norm(axes[2])
    elbow = origins[2] + ((shoulder - origins[2]) @ a3) * a3
    wrist = _closest_point(origins[3], axes[3], origins[4], axes[4])
    actuated = [j for j in chain.joints if j.joint_type != "fixed"]
    wrist_link = actuated[2].child  # moved by joints 1-3 only
    T = state.T_world_link[chain.link_index(wrist_link)]
    wrist_point = T[:3, :3].T @ (wrist - T[:3, 3])
    return _ArmGeometry(
        shoulder=shoulder,
        axis1=axes[0] / np.linalg.norm(axes[0]),
        wrist=wrist,
        wrist_link=wrist_link,
        wrist_point=wrist_point,
        l1=float(np.linalg.norm(elbow - shoulder)),
        l2=float(np.linalg.norm(wrist - elbow)),
    )


def _last_joint_link(chain: fc.Chain) -> str:
    """The child link of the last actuated joint (the flange of a 6-DoF arm)."""
    return [j for j in chain.joints if j.joint_type != "fixed"][-1].child


def _convert_params(params: dict[str, Any], s: float, position_rows: int) -> dict[str, Any]:
    """Gains given in paper units -> the setup's units (lengths times ``s``)."""
    out = dict(params)
    if "gamma" in out:
        out["gamma"] = float(out["gamma"]) / s**2
    if "dls_delta" in out:
        out["dls_delta"] = float(out["dls_delta"]) * s**2
    if "dls_w0" in out:
        out["dls_w0"] = float(out["dls_w0"]) * s**position_rows
    return out


_CASE_KEYS = {
    "case1": ("duration", "dt"),
    "case2": ("duration", "dt"),
    "case3": ("duration", "dt", "ee_link"),
    "case4": ("duration", "dt", "alpha_f"),
}
"""Overrides that are not SimulationParams fields, per case."""
_FIXED_FIELDS = {"method", "obstacle", "task", "position_axes", "joint_mask"}
"""SimulationParams fields a case defines and an override may not change."""


def _split_overrides(name: str, overrides: Mapping[str, Any]) -> tuple[dict[str, Any], dict[str, Any]]:
    """Case-level keys (duration, dt, ...) versus SimulationParams fields; raise on anything else."""
    fields = {f.name for f in dataclasses.fields(fc.SimulationParams)} - _FIXED_FIELDS
    case_keys = _CASE_KEYS[name]
    case_kw, param_kw = {}, {}
    for key, value in overrides.items():
        if key in case_keys:
            case_kw[key] = value
        elif key in fields:
            param_kw[key] = value
        else:
            valid = ", ".join(sorted(fields | set(case_keys)))
            raise fc.InvalidParameterError(f"override for {name}", key, f"one of {valid}")
    for key in ("duration", "dt"):
        if key in case_kw:
            high = 1.0 if key == "dt" else 3600.0
            case_kw[key] = check_scalar(key, case_kw[key], low=0.0, high=high, low_inclusive=False)
    return case_kw, param_kw


# ---------------------------------------------------------------------------------------------- the cases
# Zebra Zero: the paper's q(0), joints 4-6 locked in Cases I and II.
_Q0_ZEBRA = np.array([0.0, np.pi / 2, -np.pi, 0.0, np.pi / 2, 0.0])  # Case III
# Cases I-II: the wrist joints are locked, so their values only matter for display; zero as in the
# robots package's "paper q0 (3-DoF)" preset.
_Q0_ZEBRA_3DOF = np.array([0.0, np.pi / 2, -np.pi, 0.0, 0.0, 0.0])
_MASK_3DOF = (True, True, True, False, False, False)

# Gains of section 6 in the paper's units (cm for the Zebra Zero).
_CASE3_EXCESS = 4.0
_DLS_CM = {"dls_delta": 300.0, "dls_w0": 1e3}  # cm^2, cm^3


def _zebra_common(units: str, method: str, overrides: Mapping[str, Any], name: str, defaults: dict[str, Any]):
    case_kw, param_kw = _split_overrides(name, overrides)
    s = _METRES_PER_UNIT["cm"] / _METRES_PER_UNIT[units]  # paper units (cm) -> setup units
    model = _model("zebra_zero")
    chain = _scaled_chain(model, 1.0 / _METRES_PER_UNIT[units])
    merged = {**defaults, **param_kw}
    rows = 3
    return case_kw, s, chain, _convert_params(merged, s, rows)


def _build_case1(units: str, method: str, overrides: Mapping[str, Any]) -> CaseSetup:
    defaults = {"gamma": 1.0, "lambda_p": 2.0, **_DLS_CM}
    case_kw, s, chain, prm = _zebra_common(units, method, overrides, "case1", defaults)
    q0 = _Q0_ZEBRA_3DOF.copy()
    geo = _arm_geometry(chain, q0)
    # A horizontal straight line, there and back, from the initial wrist centre over the shoulder to
    # `beyond` behind it, tilted so that it misses the shoulder (joint-1) axis by `miss`. Near the axis
    # the reference moves across the plane that contains the axis and the wrist: exact tracking then
    # needs the base joint to swing by pi within ~2 miss / speed (speed ~ v / miss). Paper units (cm).
    miss, beyond, period = 0.5 * s, 30.0 * s, 10.0
    z = geo.axis1
    rel = geo.wrist - geo.shoulder
    radial = rel - z * (rel @ z)
    r0 = float(np.linalg.norm(radial))
    a = radial / r0  # forward, in the arm's plane
    b = np.cross(z, a)  # across the arm's plane
    # End point E = W0 - (r0 + beyond) a + x_e b; the line W0 -> E passes at `miss` from the axis.
    length = r0 + beyond
    x_e = miss * length / np.sqrt(r0**2 - miss**2)
    end = geo.wrist - length * a + x_e * b
    reference = fc.Line(geo.wrist, end, period)
    params = fc.SimulationParams(method=method, joint_mask=_MASK_3DOF, **prm)
    plane = _dominant_plane(b)
    u = units
    notes = (
        f"Reference: a horizontal straight line, there and back (cosine profile, period {period:g} s), from the "
        f"initial wrist centre over the shoulder to {_length(beyond, u)} behind it, at the wrist's initial "
        f"height (l1 above the shoulder), tilted by {np.degrees(np.arctan2(x_e, length)):.2g} deg so that it "
        f"misses the shoulder (joint-1) axis by {_length(miss, u)}. Crossing the axis' neighbourhood (twice) "
        "is the internal shoulder singularity: exact tracking needs the waist joint to swing by pi there. The "
        "paper shows its path only as a picture (Fig. 3).",
        "Controlled point: the wrist centre (joints 4-6 locked), as the paper's l1, l2 imply.",
        f"The figure's plane is the {_AXES[plane[0]]}{_AXES[plane[1]]} plane, the arm's plane at q1 = 0 (the "
        "paper's yz plane); the deviation at the crossings is mostly across it, so a top view is added.",
        "Lambda = 2 I and Gamma = I (paper); DLS delta = 300 cm^2, w0 = 10^3 cm^3 (paper, section 6).",
        *_unit_notes(units, "case1"),
    )
    return _setup(
        "case1",
        case_kw,
        duration=period,
        dt=1e-3,
        chain=chain,
        q0=q0,
        joint_mask=_MASK_3DOF,
        params=params,
        reference=reference,
        units=units,
        notes=notes,
        ee_link=geo.wrist_link,
        ee_point=geo.wrist_point,
        plane=plane,
        reach=Reach(geo.shoulder, abs(geo.l2 - geo.l1), geo.l1 + geo.l2),
        task_note="line past the shoulder axis",
    )


def _build_case2(units: str, method: str, overrides: Mapping[str, Any]) -> CaseSetup:
    defaults = {"gamma": 1.0, "lambda_p": 2.0, **_DLS_CM}
    case_kw, s, chain, prm = _zebra_common(units, method, overrides, "case2", defaults)
    q0 = _Q0_ZEBRA_3DOF.copy()
    geo = _arm_geometry(chain, q0)
    # A horizontal circle at the wrist's initial height, starting at the wrist and bulging outwards so
    # that its far side leaves the workspace (reach l1 + l2) by up to `excess`, then comes back.
    excess, period = 8.0 * s, 8.0
    z = geo.axis1
    rel = geo.wrist - geo.shoulder
    h0 = float(rel @ z)
    radial = rel - h0 * z
    r0 = float(np.linalg.norm(radial))
    a = radial / r0
    reach_h = float(np.sqrt((geo.l1 + geo.l2) ** 2 - h0**2))  # horizontal reach at that height
    radius = 0.5 * (reach_h + excess - r0)
    center = geo.wrist + radius * a
    reference = fc.Circle(center, radius, period, normal=z, start_direction=-a)
    params = fc.SimulationParams(method=method, joint_mask=_MASK_3DOF, **prm)
    u = units
    notes = (
        f"Reference: a horizontal circle of radius {radius:.4g} {u} (period {period:g} s) at the wrist's initial "
        f"height, starting at the wrist; its far point lies {_length(excess, u)} beyond the horizontal reach at that "
        f"height ({_length(_radial_excess(center + radius * a, geo), u)} beyond the sphere of radius l1 + l2), so "
        "it leaves the workspace and comes back (boundary singularity). The paper shows only Fig. 5.",
        "Lambda = 2 I (the paper gives Lambda only for Case I; we keep it). Gamma = I and 25 I (paper).",
        "Transition error: the largest position error within 1 s after each return of the reference into the "
        "workspace (|r - shoulder| <= l1 + l2).",
        *_unit_notes(units, "case2"),
    )
    return _setup(
        "case2",
        case_kw,
        duration=period,
        dt=1e-3,
        chain=chain,
        q0=q0,
        joint_mask=_MASK_3DOF,
        params=params,
        reference=reference,
        units=units,
        notes=notes,
        ee_link=geo.wrist_link,
        ee_point=geo.wrist_point,
        plane=_dominant_plane(z),
        reach=Reach(geo.shoulder, abs(geo.l2 - geo.l1), geo.l1 + geo.l2),
        task_note="circle partly outside the workspace",
    )


def _build_case3(units: str, method: str, overrides: Mapping[str, Any]) -> CaseSetup:
    defaults = {"gamma": 25.0, "lambda_p": 100.0, "lambda_o": 10.0, **_DLS_CM}
    case_kw, s, chain, prm = _zebra_common(units, method, overrides, "case3", defaults)
    q0 = _Q0_ZEBRA.copy()
    geo = _arm_geometry(chain, q0)
    # The flange (joint 6's frame), the end-effector of a 6-DoF arm without a tool; the model's gripper
    # tool point is "tool" (see notes: the lever arm from the wrist centre sets the trade-off).
    ee_link = case_kw.pop("ee_link", _last_joint_link(chain))
    chain.link_index(ee_link)  # raises naming the valid links
    T0 = chain.link_transform(q0, ee_link)
    quat_d = fc.quaternion.from_axis_angle(np.array([0.0, 1.0, 0.0]), np.pi)  # phi_d: pi about y (paper)
    R_d = fc.quaternion.as_matrix(quat_d)
    # The flange relative to the wrist centre, in the flange frame (the tool offset d6 along its axis).
    offset = T0[:3, :3].T @ (T0[:3, 3] - geo.wrist)
    # The position follows a horizontal circle whose far side is reachable by the flange alone but not
    # with the flange held at phi_d: there the wrist centre phi_d implies lies beyond l1 + l2, so position
    # and orientation conflict and the gains decide which one gives way.
    excess, period = _CASE3_EXCESS * s, 8.0
    z = geo.axis1
    p0 = T0[:3, 3]
    wrist_d0 = p0 - R_d @ offset  # wrist centre for phi_d at the start
    rel = wrist_d0 - geo.shoulder
    h0 = float(rel @ z)
    radial = rel - h0 * z
    r0 = float(np.linalg.norm(radial))
    a = radial / r0
    reach_h = float(np.sqrt((geo.l1 + geo.l2) ** 2 - h0**2))
    radius = 0.5 * (reach_h + excess - r0)
    center = p0 + radius * a
    reference = fc.Circle(center, radius, period, normal=z, start_direction=-a, quat=quat_d)
    params = fc.SimulationParams(method=method, task="pose", **prm)
    u = units
    notes = (
        f"Reference: the flange follows a horizontal circle of radius {radius:.4g} {u} (period {period:g} s) "
        "starting at its initial position, with phi_d = rotation of pi about y held constant (paper). On the "
        f"far side the wrist centre that phi_d implies lies up to "
        f"{_length(_radial_excess(center + radius * a - R_d @ offset, geo), u)} beyond the sphere of radius "
        "l1 + l2: the pose cannot be fully achieved there (the flange position alone stays reachable). The paper "
        "does not give its path.",
        f"Controlled point: {ee_link!r} ({_length(float(np.linalg.norm(offset)), u)} beyond the wrist centre): the "
        "flange, the end-effector of an arm without a tool (override ee_link='tool' for the model's gripper tip). "
        "Which of position and orientation gives way is set by lambda_p/lambda_o times the squared lever arm of "
        "the point about the wrist centre in the length unit, so the outcome depends on this choice and on the "
        "units.",
        "Gamma = 25 I, Theta(0) = 0, q(0) and phi_d as in the paper; Lambda_p = lambda_p I, Lambda_o = lambda_o I.",
        "Errors are reported after a 1 s transient: q(0) does not start at phi_d.",
        *_unit_notes(units, "case3"),
    )
    return _setup(
        "case3",
        case_kw,
        duration=period,
        dt=1e-3,
        chain=chain,
        q0=q0,
        joint_mask=None,
        params=params,
        reference=reference,
        units=units,
        notes=notes,
        ee_link=ee_link,
        ee_point=np.zeros(3),
        plane=_dominant_plane(z),
        reach=Reach(geo.shoulder, abs(geo.l2 - geo.l1), geo.l1 + geo.l2, offset),
        task_note="circle, pose unreachable on the far side",
    )


# Planar 3R: obstacle of section 6.4 (unitless in the paper; metres here).
_MU = np.array([2.0, 0.75, 0.0])
_Q0_PLANAR = np.array([-np.pi / 6, np.pi / 3, np.pi / 3])  # rad; the paper gives none
_DLS_PLANAR = {"dls_delta": 0.1, "dls_w0": 0.5}  # m^2, m^2 (2 rows): not in the paper, for the app's DLS


def _build_case4(units: str, method: str, overrides: Mapping[str, Any]) -> CaseSetup:
    case_kw, param_kw = _split_overrides("case4", overrides)
    s = 1.0 / _METRES_PER_UNIT[units]  # paper units (m) -> setup units
    model = _model("planar_3r")
    chain = _scaled_chain(model, s)
    alpha = check_scalar("alpha_f", case_kw.pop("alpha_f", 1.0), low=0.0)
    obstacle = fc.Obstacle(center=_MU * s, radii=np.full(3, 0.2 * s), rotation=np.eye(3), alpha=alpha)
    q0 = _Q0_PLANAR.copy()
    ee_link = chain.link_names[-1]
    p0 = chain.link_transform(q0, ee_link)[:3, 3]
    # A straight line through mu, back and forth, starting at the end-effector.
    direction = (_MU * s - p0) / np.linalg.norm(_MU * s - p0)
    end = _MU * s + direction * 0.8 * s
    period = 12.0
    reference = fc.Line(p0, end, period)
    defaults = {"gamma": 5.0, "lambda_p": 5.0, **_DLS_PLANAR}
    prm = _convert_params({**defaults, **param_kw}, s, 2)
    params = fc.SimulationParams(method=method, position_axes=(0, 1), obstacle=obstacle, **prm)
    notes = (
        "Reference: a straight line through mu = (2, 0.75) and back (cosine profile, period 12 s), starting "
        "at the end-effector; the paper does not give its path or q(0) (we use q(0) = [-pi/6, pi/3, pi/3]).",
        "Obstacle: mu = (2, 0.75), R_f = I, D_f = 0.2^2 I at the end-effector; Gamma = 5 I, Lambda = 5 I "
        "(paper). With the obstacle row Theta is 3 x 3 (the paper writes 0_{3x2}, the size without it).",
        "alpha_f = 0 keeps the obstacle row at zero, which by property P1 leaves Theta's extra column at 0: "
        "plain tracking.",
        *_unit_notes(units, "case4"),
    )
    return _setup(
        "case4",
        case_kw,
        duration=period,
        dt=2e-3,
        obstacle=obstacle,
        chain=chain,
        q0=q0,
        joint_mask=None,
        params=params,
        reference=reference,
        units=units,
        notes=notes,
        ee_link=ee_link,
        ee_point=np.zeros(3),
        plane=(0, 1),
        reach=None,
        task_note="line through the obstacle",
    )


_AXES = "xyz"


def _dominant_plane(normal: np.ndarray) -> tuple[int, int]:
    """The world coordinate plane closest to the plane with this normal."""
    k = int(np.argmax(np.abs(normal)))
    return tuple(i for i in range(3) if i != k)  # type: ignore[return-value]


def _length(value: float, units: str) -> str:
    """A length for the notes, with its value in cm when the setup is in another unit."""
    text = f"{value:.3g} {units}"
    if units != "cm":
        text += f" ({value * _METRES_PER_UNIT[units] / _METRES_PER_UNIT['cm']:.3g} cm)"
    return text


def _radial_excess(point: np.ndarray, geo: _ArmGeometry) -> float:
    """How far ``point`` lies beyond the sphere of radius l1 + l2 about the shoulder."""
    return float(np.linalg.norm(point - geo.shoulder) - (geo.l1 + geo.l2))


def _unit_notes(units: str, name: str) -> tuple[str, ...]:
    paper = CASES[name].paper_units if name in CASES else ("m" if name == "case4" else "cm")
    if units == paper:
        return (f"Run in the paper's units ({paper}): the gains mean what they meant in the paper.",)
    extra = {
        "case3": " Exact for the position rows only: the orientation rows are unitless, so in these units "
        "they see a different effective Gamma, and the position/orientation balance of Lambda_p, Lambda_o "
        "shifts (in metres orientation wins with all three gain pairs).",
        "case4": " Exact without the obstacle row only: the objective f is unitless.",
    }.get(name, "")
    return (f"Built in {units} from the paper's {paper}: Gamma, delta and w0 are converted.{extra}",)


def _setup(name: str, case_kw: Mapping[str, Any], duration: float, dt: float, **fields: Any) -> CaseSetup:
    """A CaseSetup with the case's title and robot; ``duration``/``dt`` unless overridden."""
    fields.setdefault("obstacle", None)
    fields.setdefault("control_points", "ee")
    return CaseSetup(
        name=name,
        title=_TITLES[name],
        robot=_ROBOT[name],
        duration=case_kw.get("duration", duration),
        dt=case_kw.get("dt", dt),
        **fields,
    )


_TITLES = {
    "case1": "Case I - internal singularities",
    "case2": "Case II - boundary singularities",
    "case3": "Case III - position and orientation",
    "case4": "Case IV - obstacle avoidance",
}
_ROBOT = {"case1": "zebra_zero", "case2": "zebra_zero", "case3": "zebra_zero", "case4": "planar_3r"}

CASES: dict[str, CaseSpec] = {
    "case1": CaseSpec(
        "case1",
        _TITLES["case1"],
        "zebra_zero",
        "cm",
        (RunSpec("FI", "fi"), RunSpec("DLS", "dls"), RunSpec("pinv", "pinv")),
        "FI tracks with small error through the singular neighbourhood with bounded joint speeds; pinv's "
        "joint speeds blow up; DLS trades error for speed.",
        _build_case1,
    ),
    "case2": CaseSpec(
        "case2",
        _TITLES["case2"],
        "zebra_zero",
        "cm",
        (
            RunSpec("FI, Γ = I", "fi", (("gamma", 1.0),)),
            RunSpec("FI, Γ = 25 I", "fi", (("gamma", 25.0),)),
            RunSpec("DLS", "dls"),
            RunSpec("pinv", "pinv"),
        ),
        "FI stays bounded outside the workspace and recovers on re-entry; Gamma = 25 I deviates less at the "
        "transition points than Gamma = I.",
        _build_case2,
    ),
    "case3": CaseSpec(
        "case3",
        _TITLES["case3"],
        "zebra_zero",
        "cm",
        tuple(
            RunSpec(f"λp = {lp:g}, λo = {lo:g}", "fi", (("lambda_p", lp), ("lambda_o", lo)))
            for lp, lo in ((100.0, 10.0), (10.0, 10.0), (10.0, 100.0))
        ),
        "The larger of lambda_p, lambda_o wins: position error smallest with (100, 10), orientation error "
        "smallest with (10, 100).",
        _build_case3,
    ),
    "case4": CaseSpec(
        "case4",
        _TITLES["case4"],
        "planar_3r",
        "m",
        tuple(RunSpec(f"α_f = {a:g}", "fi", (("alpha_f", a),)) for a in (0.0, 0.5, 1.0, 2.0)),
        "The closest approach to the obstacle grows with alpha_f; alpha_f = 0 reproduces plain tracking.",
        _build_case4,
    ),
}


def build(name: str, units: str | None = None, method: str = "fi", **overrides: Any) -> CaseSetup:
    """Build one case with one method.

    Args:
        name: "case1" .. "case4".
        units: "cm" or "m"; default the paper's units ("cm" for Cases I-III, "m" for Case IV).
        method: One of ``fi_core.METHODS``.
        **overrides: ``SimulationParams`` fields (gamma, lambda_p, lambda_o, dls_delta, dls_w0, law, ...) given
            **in the paper's units** and converted like the defaults, plus ``duration`` (s), ``dt`` (s) and,
            for Case IV, ``alpha_f``.

    Raises:
        fi_core.InvalidParameterError: unknown case, units, method or override (the message lists the
            valid ones).
    """
    if name not in CASES:
        raise fc.InvalidParameterError("case", name, "one of " + ", ".join(CASES))
    spec = CASES[name]
    units = spec.paper_units if units is None else _check_units(units)
    check_choice("method", method, fc.METHODS)
    return spec.builder(units, method, overrides)


def build_run(name: str, run: RunSpec, units: str | None = None, **overrides: Any) -> CaseSetup:
    """The setup of one of ``CASES[name].runs`` (``overrides`` on top, e.g. a shorter duration)."""
    return build(name, units, run.method, **{**dict(run.overrides), **overrides})
