"""The fi-demo side of ``benchmarks/peers.py``: every call into fi_core goes through these few functions.

Written against the public API of ``fi_core/__init__.py``; when the core API changes, this is the one
module to adapt (the peers and the tables do not touch fi_core).
"""

from __future__ import annotations

import numpy as np

import fi_core as fc
import robots
from benchmarks.peer_models import IkResult, LoopSpec, pose_error

GAMMA = 1e4
"""FI update gain of the closed-loop rows, 1/(s m^2) (the app's default)."""
# A Newton-like FI solve: Lambda dt = 1 on the position and Lambda_o dt = 2 on e_o = sin(angle / 2) n
# (eq. 34), i.e. the whole error in one step, with a gain stiff enough that Theta reaches the inverse of K
# within each step: gamma dt sigma_min^2 ~ 100 for the UR5 and the Panda at q_default (sigma_min ~ 0.22).
# Larger gains cost more squarings for nothing; 1e4 also converges, in one or two more iterations.
IK_DT = 2e-3  # s
IK_LAMBDA_P = 500.0  # 1/s
IK_LAMBDA_O = 1000.0  # 1/s
IK_GAMMA = 1e6  # 1/(s m^2)


class Kinematics:
    """fi-demo's FK + Jacobian of the ee link origin: ``PointKinematics``, the path ``Simulation.step`` runs."""

    def __init__(self, robot: robots.RobotModel) -> None:
        self.chain = robot.chain
        self.ee = len(robot.chain.link_names) - 1
        self._kinematics = fc.PointKinematics(self.chain, self.ee, np.zeros(3))
        self._out = None

    def compute(self, q: np.ndarray) -> None:
        """The timed part."""
        self._out = self._kinematics.single(q)

    def pose_jacobian(self) -> tuple[np.ndarray, np.ndarray]:
        """``(T_world_ee, J)``: (4, 4) and (6, n), world-aligned, linear rows first."""
        p, R, J, _ = self._out
        T = np.eye(4)
        T[:3, :3], T[:3, 3] = R, p
        return T, J.copy()


def simulation(spec: LoopSpec, method: str, q0: np.ndarray | None = None) -> fc.Simulation:
    """fi-demo's closed loop for ``spec`` with one of ``fc.METHODS``; ``q0`` may carry a batch axis."""
    params = fc.SimulationParams(
        method=method, task=spec.task, gamma=GAMMA, lambda_p=spec.lambda_p, lambda_o=spec.lambda_o
    )
    return fc.Simulation(spec.robot.chain, params, reference=spec.reference, q0=spec.q0 if q0 is None else q0)


def command(spec: LoopSpec, t: float, p: np.ndarray, R: np.ndarray, J: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(K, v)`` of fi-demo's task at time t, from the ee pose and its (6, n) Jacobian (eqs. 11, 34, 35)."""
    ref = spec.reference.sample(t)
    if spec.task == "position":
        return J[:3], fc.command(ref.velocity, fc.position_error(ref.position, p), spec.lambda_p)  # eq. (11)
    quat = fc.quaternion.from_matrix(R)
    quat = -quat if quat @ ref.quat < 0 else quat  # the short way round, as the Simulation does
    v, _, _ = fc.pose_command(ref.position, ref.velocity, ref.quat, ref.omega, p, quat, spec.lambda_p, spec.lambda_o)
    return J, v  # eq. (35)


def fi_control(theta: np.ndarray, K: np.ndarray, v: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """``(Theta, u)``: the exact FI update over dt (eq. 18) and the modified law (eq. 21)."""
    theta = fc.integrate_theta(theta, K, GAMMA, dt)
    return theta, fc.modified_control(theta, K, v)


def ik_solve(robot: robots.RobotModel, T_target: np.ndarray, method: str, tol: float, max_iterations: int = 200):
    """Newton-like IK with the Simulation on a static target, from ``q_default``, to ``pose_error <= tol``.

    Returns:
        An :class:`IkResult`; ``iterations`` counts the updates of q (the last step, whose snapshot shows
        the converged q, is computed but its update is not counted or used).
    """
    params = fc.SimulationParams(method=method, task="pose", gamma=IK_GAMMA, lambda_p=IK_LAMBDA_P, lambda_o=IK_LAMBDA_O)
    target = fc.StaticPose(T_target[:3, 3], fc.quaternion.from_matrix(T_target[:3, :3]))
    sim = fc.Simulation(robot.chain, params, reference=target, q0=robot.q_default)
    for k in range(max_iterations + 1):
        snap = sim.step(IK_DT)  # the snapshot describes q before this step's update: k updates so far
        if pose_error(T_target, snap.position, snap.rotation) <= tol:
            return IkResult(snap.q, k, True)
    return IkResult(sim.q, max_iterations, False)
