"""
spacemanip_ros: full-pose SE(3) workspace control of free-floating space manipulators.

The manipulator's momentum need not be zero. A ROS 2 Jazzy package; this module holds public
API re-exports only.
"""

from .core.base_state import (
                              base_body_twist,
                              base_coordinates_from_pose,
                              base_pose,
                              base_rates_from_body_twist,
)
from .core.closed_loop import ClosedLoopResult, run_closed_loop, run_scenario
from .core.control import TELEMETRY_FIELDS, WorkspaceController
from .core.dynamics import coriolis_matrix, forward_dynamics, mass_matrix
from .core.errors import GainError, ScenarioError, SingularBaseError, SpacemanipError, URDFError
from .core.kinematics import body_jacobian, forward_kinematics, link_poses, spatial_jacobian
from .core.model import DynamicsModel, dynamics_model
from .core.momentum import spatial_momentum
from .core.plant import Plant
from .core.reduction import reduced_dynamics
from .core.robot import TABLE3_TRUE_MASSES, load_robot
from .core.scenario import Scenario, load_scenario
from .core.trajectory import Hold, PoseMove, Reference, Trajectory, Trapezoid, plan_pose_move

__all__ = [
    "base_body_twist", "base_coordinates_from_pose", "base_pose", "base_rates_from_body_twist",
    "body_jacobian", "ClosedLoopResult", "coriolis_matrix", "DynamicsModel", "dynamics_model",
    "forward_dynamics",
    "forward_kinematics", "GainError", "Hold", "link_poses", "load_robot", "load_scenario",
    "mass_matrix", "plan_pose_move", "Plant", "PoseMove", "reduced_dynamics", "Reference",
    "run_closed_loop", "run_scenario", "Scenario", "ScenarioError",
    "SingularBaseError",
    "SpacemanipError", "spatial_jacobian", "spatial_momentum", "TABLE3_TRUE_MASSES",
    "TELEMETRY_FIELDS", "Trajectory", "Trapezoid", "URDFError", "WorkspaceController",
]

