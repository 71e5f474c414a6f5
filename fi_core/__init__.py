"""fi_core: the Filtered Inverse (FI) approach to inverse kinematics, in pure NumPy.

Equation numbers refer to "Overcoming Kinematic Singularities with the Filtered Inverse Approach"
(Vargas et al.). Units are SI; quaternions are wxyz.
"""

from fi_core import quaternion
from fi_core.chain import JOINT_TYPES, Chain, ChainState, Joint
from fi_core.control import (
    dls_control,
    dls_damping,
    manipulability,
    modified_control,
    pinv_control,
    plain_control,
    singular_values,
    transpose_control,
)
from fi_core.control_points import CONTROL_POINT_MODES, ControlPoints, make_control_points
from fi_core.exceptions import FiError, InvalidParameterError, NumericalError, ShapeError
from fi_core.filter_analysis import FilterAnalysis, analyze_snapshot, compute_filter_analysis
from fi_core.filtered_inverse import (
    GAMMA_MAX,
    INTEGRATORS,
    LAWS,
    FilteredInverse,
    integrate_theta,
    left_residual,
    right_residual,
    theta_dot,
)
from fi_core.ik_gains import IKGains
from fi_core.ik_problem import IK_METHODS
from fi_core.ik_result import IK_REASONS, IKResult
from fi_core.ik_velocity import IKVelocity
from fi_core.joint_limits import JointLimits, limit_distance
from fi_core.joint_limits import augment as augment_joint_limits
from fi_core.joint_limits import clamp_velocity as clamp_joint_velocity
from fi_core.joint_limits import objective as joint_limit_objective
from fi_core.obstacle import Obstacle, distance_to_center
from fi_core.obstacle import objective as obstacle_objective
from fi_core.params import LAMBDA_MAX, METHODS, SimulationParams
from fi_core.point_kinematics import PointKinematics
from fi_core.reference import Blend, Circle, Line, Reference, ReferenceSample, StaticPose, StaticPoses
from fi_core.simulation import Simulation
from fi_core.snapshot import Snapshot
from fi_core.solve_ik import solve_ik
from fi_core.task import TASKS, command, compute_task, gain_rows, orientation_error, pose_command, position_error

__all__ = [
    "CONTROL_POINT_MODES",
    "GAMMA_MAX",
    "INTEGRATORS",
    "IK_METHODS",
    "IK_REASONS",
    "JOINT_TYPES",
    "LAMBDA_MAX",
    "LAWS",
    "METHODS",
    "TASKS",
    "Blend",
    "Chain",
    "ChainState",
    "Circle",
    "ControlPoints",
    "FiError",
    "FilterAnalysis",
    "FilteredInverse",
    "IKGains",
    "IKResult",
    "IKVelocity",
    "InvalidParameterError",
    "Joint",
    "JointLimits",
    "Line",
    "NumericalError",
    "Obstacle",
    "PointKinematics",
    "Reference",
    "ReferenceSample",
    "ShapeError",
    "Simulation",
    "SimulationParams",
    "Snapshot",
    "StaticPose",
    "StaticPoses",
    "analyze_snapshot",
    "augment_joint_limits",
    "clamp_joint_velocity",
    "command",
    "compute_filter_analysis",
    "compute_task",
    "distance_to_center",
    "dls_control",
    "dls_damping",
    "gain_rows",
    "integrate_theta",
    "joint_limit_objective",
    "left_residual",
    "limit_distance",
    "make_control_points",
    "manipulability",
    "modified_control",
    "obstacle_objective",
    "orientation_error",
    "pinv_control",
    "plain_control",
    "pose_command",
    "position_error",
    "quaternion",
    "right_residual",
    "singular_values",
    "solve_ik",
    "theta_dot",
    "transpose_control",
]
