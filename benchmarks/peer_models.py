"""The same URDF in each peer library, seen through fi-demo's conventions (for ``benchmarks/peers.py``).

Every peer is optional (the ``bench`` extra): nothing here imports one at module level, and
:func:`try_import` turns a missing or broken library into a reason string instead of an exception.

Conventions each adapter converts to: ``T_world_ee`` (4, 4) of the end-effector link's frame, and the
geometric Jacobian (6, n) of its origin, world-aligned, linear rows first, columns in the order of
``RobotModel.joint_names``. Where a peer's order of joints differs from ours the adapter refuses
(:class:`PeerSetupError`) rather than silently permuting.

* Pinocchio: ``computeFrameJacobian(..., LOCAL_WORLD_ALIGNED)``, which also updates ``data.oMf``.
* MuJoCo: ``mj_kinematics`` + ``mj_comPos`` (``mj_jac`` reads the ``cdof`` it computes) + ``mj_jacBody``.
* Robotics Toolbox: the compiled ETS, ``ets.eval`` and ``ets.jacob0`` (world frame, linear rows first).
* pink and mink report local (body-frame) Jacobians: ``blockdiag(R^T, R^T) J_world``.
"""

from __future__ import annotations

import importlib
import importlib.metadata
import math
import os
import platform
import xml.etree.ElementTree as ET
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from types import ModuleType

import numpy as np

import fi_core as fc
from robots import RobotModel
from robots.urdf_loader import example_robot_data_share

# import name -> distribution name (what `pip install` takes)
DISTRIBUTIONS = {
    "pinocchio": "pin",
    "pink": "pin-pink",
    "mink": "mink",
    "mujoco": "mujoco",
    "roboticstoolbox": "roboticstoolbox-python",
    "daqp": "daqp",
}


class PeerSetupError(RuntimeError):
    """A peer library is installed but cannot represent the robot the way the benchmark needs."""


def try_import(module: str) -> tuple[ModuleType | None, str]:
    """``(module, "")``, or ``(None, reason)`` when it is missing or fails to import.

    Any exception is caught on purpose: a broken optional install (ABI mismatch, missing shared
    library) must become a row of the table, never end the benchmark.
    """
    try:
        return importlib.import_module(module), ""
    except Exception as err:
        return None, f"not installed: {type(err).__name__}: {err}".splitlines()[0]


def version(distribution: str) -> str:
    """The installed version of a distribution, or "not installed"."""
    try:
        return importlib.metadata.version(distribution)
    except importlib.metadata.PackageNotFoundError:
        return "not installed"


def peer_urdf_xml(urdf_path: Path, chain_joints: tuple[str, ...], mujoco: bool = False) -> str:
    """The URDF as text for a peer: the robot of our chain and nothing else that moves.

    Removes every ``<visual>`` and ``<collision>`` (MuJoCo would try to load the meshes), turns every
    movable joint not in ``chain_joints`` (the Panda's fingers) into a fixed joint at its zero, dropping
    its ``<mimic>``, so that each peer has exactly our n joints. With ``mujoco=True`` it also adds
    ``<mujoco><compiler fusestatic="false"/></mujoco>`` so that fixed-joint links (the end effector)
    stay bodies of their own.
    """
    root = ET.parse(urdf_path).getroot()
    for link in root.iter("link"):
        for tag in ("visual", "collision"):
            for element in link.findall(tag):
                link.remove(element)
    for joint in root.iter("joint"):
        if joint.get("type") != "fixed" and joint.get("name") not in chain_joints:
            joint.set("type", "fixed")
            for mimic in joint.findall("mimic"):
                joint.remove(mimic)
    if mujoco:
        ET.SubElement(ET.SubElement(root, "mujoco"), "compiler", {"fusestatic": "false"})
    return ET.tostring(root, encoding="unicode")


def _check_order(library: str, order: list[int | None], names: tuple[str, ...]) -> None:
    if order != list(range(len(names))):
        raise PeerSetupError(f"{library} orders the joints {names} as {order}, expected {list(range(len(names)))}")


def world_to_local(T: np.ndarray, J: np.ndarray) -> np.ndarray:
    """(6, n) body-frame Jacobian from a world-aligned one at the same point: ``blockdiag(R^T, R^T) J``."""
    Rt = T[:3, :3].T
    return np.vstack((Rt @ J[:3], Rt @ J[3:]))


def pose_error(T_target: np.ndarray, p: np.ndarray, R: np.ndarray) -> float:
    """``max(||p_target - p||, angle of R_target R^T)``, m and rad (the angle by atan2: exact near 0)."""
    R_err = T_target[:3, :3] @ R.T
    axial = 0.5 * np.array([R_err[2, 1] - R_err[1, 2], R_err[0, 2] - R_err[2, 0], R_err[1, 0] - R_err[0, 1]])
    angle = math.atan2(float(np.linalg.norm(axial)), 0.5 * (float(np.trace(R_err)) - 1.0))
    return max(float(np.linalg.norm(T_target[:3, 3] - p)), angle)


def cpu_model() -> str:
    try:
        for text in Path("/proc/cpuinfo").read_text().splitlines():
            if text.startswith("model name"):
                return text.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def machine_lines() -> list[str]:
    """The machine and every version that matters, one per line."""
    coretype = os.environ.get("OPENBLAS_CORETYPE")
    try:
        blas = np.show_config(mode="dicts")["Build Dependencies"]["blas"]
        blas_name = f"{blas.get('name')} {blas.get('version', '')}".strip()
    except Exception:  # the config layout differs between NumPy versions; it is only informative
        blas_name = "unknown"
    versions = ", ".join(f"{dist} {version(dist)}" for dist in DISTRIBUTIONS.values())
    return [
        f"CPU: {cpu_model()} ({os.cpu_count()} logical CPUs), load average {os.getloadavg()[0]:.2f}",
        f"Python {platform.python_version()}, numpy {np.__version__} ({blas_name}), "
        f"OPENBLAS_CORETYPE {'= ' + coretype if coretype else 'not set'}",
        f"Peers: {versions}",
    ]


# ---------------------------------------------------------------------- FK + Jacobian adapters
class PinocchioKinematics:
    """Pinocchio model of the chain, built from :func:`peer_urdf_xml`."""

    def __init__(self, pin: ModuleType, robot: RobotModel) -> None:
        self.pin = pin
        self.model = pin.buildModelFromXML(peer_urdf_xml(robot.urdf_path, robot.joint_names))
        self.data = self.model.createData()
        self.frame = self.model.getFrameId(robot.ee_link)
        if self.frame >= self.model.nframes:
            raise PeerSetupError(f"Pinocchio has no frame {robot.ee_link!r}")
        order = [self.model.joints[self.model.getJointId(name)].idx_q for name in robot.joint_names]
        _check_order("Pinocchio", order, robot.joint_names)
        if self.model.nq != robot.n_dof:
            raise PeerSetupError(f"Pinocchio has nq = {self.model.nq}, expected {robot.n_dof}")
        self._J = np.zeros((6, robot.n_dof))

    def compute(self, q: np.ndarray) -> None:
        """The timed part: pose and Jacobian of the ee frame (one call; it updates ``data.oMf`` too)."""
        self._J = self.pin.computeFrameJacobian(self.model, self.data, q, self.frame, self.pin.LOCAL_WORLD_ALIGNED)

    def pose_jacobian(self) -> tuple[np.ndarray, np.ndarray]:
        return self.data.oMf[self.frame].homogeneous, self._J


class MujocoKinematics:
    """MuJoCo model of the chain, compiled from :func:`peer_urdf_xml` with ``mujoco=True``."""

    def __init__(self, mujoco: ModuleType, robot: RobotModel) -> None:
        self.mj = mujoco
        self.model = mujoco.MjModel.from_xml_string(peer_urdf_xml(robot.urdf_path, robot.joint_names, mujoco=True))
        self.data = mujoco.MjData(self.model)
        self.body = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_BODY, robot.ee_link)
        if self.body < 0:
            raise PeerSetupError(f"MuJoCo has no body {robot.ee_link!r}")
        order = [int(self.model.joint(name).qposadr[0]) for name in robot.joint_names]
        _check_order("MuJoCo", order, robot.joint_names)
        if self.model.nq != robot.n_dof:
            raise PeerSetupError(f"MuJoCo has nq = {self.model.nq}, expected {robot.n_dof}")
        self._jacp = np.zeros((3, self.model.nv))
        self._jacr = np.zeros((3, self.model.nv))

    def compute(self, q: np.ndarray) -> None:
        """The timed part: kinematics, the com-based quantities ``mj_jac`` needs, the body Jacobian."""
        self.data.qpos[:] = q
        self.mj.mj_kinematics(self.model, self.data)
        self.mj.mj_comPos(self.model, self.data)
        self.mj.mj_jacBody(self.model, self.data, self._jacp, self._jacr, self.body)

    def pose_jacobian(self) -> tuple[np.ndarray, np.ndarray]:
        T = np.eye(4)
        T[:3, :3] = self.data.xmat[self.body].reshape(3, 3)
        T[:3, 3] = self.data.xpos[self.body]
        return T, np.vstack((self._jacp, self._jacr))


def load_rtb_robot(rtb: ModuleType, robot: RobotModel):
    """A Robotics Toolbox ``Robot`` from our URDF file, its ``package://`` roots registered with xacrodoc."""
    from roboticstoolbox.models.URDF.URDFRobot import URDF_file
    from xacrodoc import packages

    share = example_robot_data_share()
    if share is not None:  # the UR5 and Panda URDFs name their meshes package://example-robot-data/...
        packages.update_package_cache({"example-robot-data": str(share)})
    # Always an absolute path: a bare name would make RTB look it up in robot_descriptions (network).
    elinks, name, _ = URDF_file(Path(robot.urdf_path).resolve())
    return rtb.Robot(elinks, name=name)


class RtbKinematics:
    """Robotics Toolbox: the compiled ETS from the base to the ee link."""

    def __init__(self, rtb: ModuleType, robot: RobotModel) -> None:
        self.robot = load_rtb_robot(rtb, robot)
        if robot.ee_link not in self.robot.link_dict:
            raise PeerSetupError(f"RTB has no link {robot.ee_link!r}")
        self.ets = self.robot.ets(end=robot.ee_link)
        # RTB numbers joints by their child link; ours are named, so map through the child links.
        children = {j.name: j.child for j in robot.chain.joints}
        order = [self.robot.link_dict[children[name]].jindex for name in robot.joint_names]
        _check_order("RTB", order, robot.joint_names)
        self._T = self._J = None

    def compute(self, q: np.ndarray) -> None:
        self._T = self.ets.eval(q)
        self._J = self.ets.jacob0(q)

    def pose_jacobian(self) -> tuple[np.ndarray, np.ndarray]:
        return self._T, self._J


# ---------------------------------------------------------------------- closed-loop steppers
@dataclass(frozen=True, eq=False)
class LoopSpec:
    """One closed-loop tracking problem, shared by every library."""

    robot: RobotModel
    """The robot (our chain, its URDF and ee link)."""
    task: str
    """"pose" or "position"."""
    reference: fc.Reference
    """The target trajectory (a circle at constant orientation)."""
    q0: np.ndarray
    """(n,) initial configuration."""
    dt: float = 1e-3
    """Step, s."""
    lambda_p: float = 5.0
    """Position gain, 1/s."""
    lambda_o: float = 5.0
    """Orientation gain, 1/s."""


class _Target:
    """The reference at t as ``(p, R)`` for a peer's frame task.

    The rotation matrix is rebuilt only when the reference hands out a new quaternion (a Circle returns
    the same constant one): ``fc.quaternion.as_matrix`` costs ~25 µs, which would otherwise be charged to
    the peer's step although our own Simulation never converts.
    """

    def __init__(self, reference: fc.Reference) -> None:
        self.reference = reference
        self._quat = self._R = None

    def __call__(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        sample = self.reference.sample(t)
        if sample.quat is not self._quat:
            self._quat, self._R = sample.quat, fc.quaternion.as_matrix(sample.quat)
        return sample.position, self._R


class PinkLoop:
    """pink: a FrameTask at gain ``lambda dt`` (the same feedback as ours, no feed-forward), daqp QP.

    Pink's default limits apply: joint position and velocity limits as QP inequalities.
    """

    def __init__(self, pink: ModuleType, pin: ModuleType, kin: PinocchioKinematics, spec: LoopSpec) -> None:
        self.pink, self.pin, self.spec = pink, pin, spec
        self.configuration = pink.Configuration(kin.model, kin.model.createData(), np.array(spec.q0))
        orientation_cost = 1.0 if spec.task == "pose" else 0.0
        self.task = pink.tasks.FrameTask(
            spec.robot.ee_link, position_cost=1.0, orientation_cost=orientation_cost, gain=spec.lambda_p * spec.dt
        )
        self.target = _Target(spec.reference)
        self.t = 0.0

    def step(self) -> None:
        p, R = self.target(self.t)
        self.task.set_target(self.pin.SE3(R, p))
        v = self.pink.solve_ik(self.configuration, [self.task], self.spec.dt, solver="daqp")
        self.configuration.integrate_inplace(v, self.spec.dt)
        self.t += self.spec.dt

    def pose_jacobian_local(self) -> tuple[np.ndarray, np.ndarray]:
        frame = self.spec.robot.ee_link
        T = self.configuration.get_transform_frame_to_world(frame).homogeneous
        return T, self.configuration.get_frame_jacobian(frame)


class MinkLoop:
    """mink: a FrameTask on the ee body at gain ``lambda dt``, daqp QP, mink's default ConfigurationLimit."""

    def __init__(self, mink: ModuleType, kin: MujocoKinematics, spec: LoopSpec) -> None:
        self.mink, self.spec = mink, spec
        self.configuration = mink.Configuration(kin.model)
        self.configuration.update(np.array(spec.q0))
        orientation_cost = 1.0 if spec.task == "pose" else 0.0
        self.task = mink.FrameTask(
            spec.robot.ee_link,
            "body",
            position_cost=1.0,
            orientation_cost=orientation_cost,
            gain=spec.lambda_p * spec.dt,
        )
        self.t = 0.0

    def step(self) -> None:
        sample = self.spec.reference.sample(self.t)  # mink's SE3 is wxyz_xyz: no conversion needed
        self.task.set_target(self.mink.SE3(np.concatenate((sample.quat, sample.position))))
        v = self.mink.solve_ik(self.configuration, [self.task], self.spec.dt, solver="daqp")
        self.configuration.integrate_inplace(v, self.spec.dt)
        self.t += self.spec.dt

    def pose_jacobian_local(self) -> tuple[np.ndarray, np.ndarray]:
        frame = self.spec.robot.ee_link
        T = self.configuration.get_transform_frame_to_world(frame, "body").as_matrix()
        return T, self.configuration.get_frame_jacobian(frame, "body")


# ---------------------------------------------------------------------- IK solvers
@dataclass(frozen=True)
class IkResult:
    """One IK solve from the default configuration."""

    q: np.ndarray
    """(n,) final configuration."""
    iterations: int
    """Updates of q (for RTB, summed over its searches)."""
    converged: bool
    """The solver's own verdict."""
    note: str = ""
    """Anything worth printing (RTB's number of searches)."""


def rtb_ik(kin: RtbKinematics, robot: RobotModel, T_target: np.ndarray, tol: float) -> IkResult:
    """RTB's compiled Levenberg-Marquardt (Chan's damping) with its defaults but the tolerance.

    Its ``tol`` bounds ``E = 0.5 e^T e`` (e: position and angle-axis error), so ``E <= tol^2 / 2`` means
    ``||e|| <= tol``. ``q0`` is passed as a writable copy: the compiled solver rejects a read-only array
    with an unhelpful TypeError.
    """
    sol = kin.robot.ik_LM(T_target, end=robot.ee_link, q0=np.array(robot.q_default), tol=0.5 * tol**2)
    return IkResult(np.asarray(sol.q, dtype=float), int(sol.iterations), bool(sol.success), f"{sol.searches} search")


def pink_ik(
    pink: ModuleType,
    pin: ModuleType,
    kin: PinocchioKinematics,
    robot: RobotModel,
    T_target: np.ndarray,
    error: Callable[[np.ndarray], float],
    tol: float,
    max_iterations: int = 200,
) -> IkResult:
    """pink iterated to convergence: FrameTask gain 1 and dt = 1 s (a full Gauss-Newton step per
    iteration), daqp, pink's default limits; stops when ``error(T_world_ee) <= tol``."""
    configuration = pink.Configuration(kin.model, kin.model.createData(), np.array(robot.q_default))
    task = pink.tasks.FrameTask(robot.ee_link, position_cost=1.0, orientation_cost=1.0, gain=1.0)
    task.set_target(pin.SE3(T_target[:3, :3].copy(), T_target[:3, 3].copy()))
    for k in range(max_iterations + 1):
        if error(configuration.get_transform_frame_to_world(robot.ee_link).homogeneous) <= tol:
            return IkResult(np.array(configuration.q), k, True)
        if k < max_iterations:
            configuration.integrate_inplace(pink.solve_ik(configuration, [task], 1.0, solver="daqp"), 1.0)
    return IkResult(np.array(configuration.q), max_iterations, False)
