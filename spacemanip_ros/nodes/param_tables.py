"""
Every node's parameter table, one list each, and the entries the tables share.

:data:`SIMULATOR_PARAMS`, :data:`TRAJECTORY_PARAMS` and :data:`CONTROLLER_PARAMS` are the
whole tables (each node module's ``PARAMS``, which ``--help`` prints and the node declares);
the entries above them are shared. One :class:`~.params.Param` per parameter; the model
parameters are resolved by ``setup_model``, the others by ``node_config``.
"""

from __future__ import annotations

from rclpy.parameter import Parameter

from spacemanip_ros.core import control_defaults as D
from spacemanip_ros.core.input_assembly import MODES
from spacemanip_ros.core.measurement import SIGMA_FIELDS
from spacemanip_ros.core.terms import DYNAMICS

from .frames import namespace_prefix
from .params import Param, finite_list
from .stepping import MODES as STEPPING

DOUBLE_ARRAY = Parameter.Type.DOUBLE_ARRAY
DOUBLE, STRING = Parameter.Type.DOUBLE, Parameter.Type.STRING

#: Parameters naming the robot model (every node that loads one declares them).
MODEL_PARAMS = [
    Param("scenario", "", "Scenario name (config/scenarios/<name>.yaml) or path; supplies the "
          "models, initial state, periods and gains unless the parameters below are set",
          read_only=True),
    Param("robot_description", "", "URDF XML string; takes precedence over urdf_path "
          "(empty: urdf_path, the scenario's URDF or the package's paper arm)", read_only=True),
    Param("urdf_path", "", "URDF file (empty: the scenario's or the package's paper arm)",
          read_only=True),
    Param("output_frame", "", "Controlled output frame, a URDF link (empty: the scenario's or "
          "ee_output)", read_only=True),
]

#: Frames of the robot on the graph (``frames.py``); the prefix defaults to the namespace's.
FRAME_PARAMS = [
    Param("world_frame", "world", "Inertial frame: frame_id of poses, odometry, goals, "
          "references and the TF root (not prefixed)", read_only=True),
    Param("frame_prefix", "", "Prefix of this robot's frames (base_link, links, ee_output, "
          "ee_desired); default: the node namespace ('robot1/' under /robot1, empty without "
          "one)", read_only=True, node_default=lambda node: namespace_prefix(
              node.get_namespace())),
]

#: Parameter of every node: publish nothing until this subscriber node (the recorder) is matched.
WAIT_FOR_RECORDER = Param("wait_for_recorder", "", "Publish nothing until this node (e.g. the "
                          "recorder) subscribes to every output topic and all subscriptions are "
                          "matched ('': no wait)", read_only=True)

#: Parameter of the lifecycle nodes: configure and activate at start-up (done by ``run_node``).
AUTOSTART = Param("autostart", True, "Configure and activate by itself at start-up; a failed "
                  "configure then ends the process with status 1", read_only=True)


def masses_param(name: str, role: str) -> Param:
    """Return the ``<role>_masses`` parameter: table2 or table3 (unset: the scenario's)."""
    return Param(name, None, f"Masses of the {role} model: table2 (the URDF's), table3 (the "
                 "paper's true masses) (unset: the scenario's, else " +
                 ("table3" if role == "plant" else "table2") + ")", type_=STRING,
                 choices=("table2", "table3"), read_only=True)


def armature_param(role: str) -> Param:
    """Return the ``<role>_armature`` parameter: rotor inertia per arm joint, unset: scenario's."""
    return Param(f"{role}_armature", None, f"Rotor (reflected) inertia of the {role} model per "
                 f"arm joint, URDF joint order [kg m^2] (unset: the scenario's {role}.armature "
                 "or none)", type_=DOUBLE_ARRAY, validator=finite_list(), read_only=True)


#: The initial-state parameters (unset: the scenario's, else ``setup_model.default_arm``).
INITIAL_STATE_PARAMS = [
    Param("arm_deg", None, "Initial arm angles [deg], URDF joint order (unset: arm, the "
          "scenario's, else the paper's section-10 posture 0 0 60 -90 0 0 0 for the "
          "paper's arm, zeros for another)", type_=DOUBLE_ARRAY, validator=finite_list()),
    Param("arm", None, "Initial arm angles [rad] (used when arm_deg is unset)",
          type_=DOUBLE_ARRAY, validator=finite_list()),
    Param("arm_rate_deg", None, "Initial arm rates [deg/s] (unset: arm_rate, the "
          "scenario's or zeros)", type_=DOUBLE_ARRAY, validator=finite_list()),
    Param("arm_rate", None, "Initial arm rates [rad/s]", type_=DOUBLE_ARRAY,
          validator=finite_list()),
    Param("base", None, "Initial base coordinates theta: translations along z, y, x [m], "
          "then Euler rotations about z, y, x [rad] (unset: the scenario's or zeros)",
          type_=DOUBLE_ARRAY, validator=finite_list(6)),
    Param("base_rate", None, "Initial base coordinate rates [m/s, rad/s] (fixes the "
          "momentum; unset: the scenario's or zeros)", type_=DOUBLE_ARRAY,
          validator=finite_list(6)),
]

TRAJECTORY_PARAMS = [
    *MODEL_PARAMS,
    *FRAME_PARAMS,
    masses_param("controller_masses", "controller"),
    *INITIAL_STATE_PARAMS,
    Param("v_max", 0.1, "Goal moves: largest linear speed [m/s]", low=1e-6, high=100.0),
    Param("a_max", 0.1, "Goal moves: largest linear acceleration [m/s^2]", low=1e-6,
          high=1000.0),
    Param("w_max", 0.2, "Goal moves: largest angular speed [rad/s]", low=1e-6, high=100.0),
    Param("alpha_max", 0.2, "Goal moves: largest angular acceleration [rad/s^2]", low=1e-6,
          high=1000.0),
    Param("time_source", "joint_states", "Stamps to sample the trajectory at: joint_states "
          "(this robot's states) or clock (/clock)", choices=("joint_states", "clock"),
          read_only=True),
    Param("publish_tf", True, "Publish world_frame -> <prefix>ee_desired on /tf",
          read_only=True),
    WAIT_FOR_RECORDER,
]

SIMULATOR_PARAMS = [
    *MODEL_PARAMS,
    *FRAME_PARAMS,
    masses_param("plant_masses", "plant"),
    armature_param("plant"),
    *INITIAL_STATE_PARAMS,
    Param("dt", None, f"Period of state publication and zero-order hold [s] (unset: the "
          f"scenario's, else {D.DT:g})", type_=DOUBLE, low=1e-6, high=10.0, read_only=True),
    Param("substep", None, f"Largest integration sub-step [s] (unset: the scenario's, else "
          f"{D.SUBSTEP:g})", type_=DOUBLE, low=1e-9, high=1.0, read_only=True),
    Param("dynamics", None, "Route of the plant's model: fast (numba where it imports, else "
          "numpy), numba, numpy or paper (unset: the scenario's plant.dynamics, else fast)",
          type_=STRING, choices=DYNAMICS, read_only=True),
    Param("duration", None, "Simulated time to run [s], then stop; 0: until stopped (unset: "
          "the scenario's, else until stopped)", type_=DOUBLE, low=0.0, high=1e9,
          read_only=True),
    Param("mode", "lockstep", "Stepping: lockstep (wait for the command of each state) or "
          "realtime (wall-clock rate)", choices=STEPPING, read_only=True),
    Param("command_timeout", 1.0, "Wall seconds without a (current) command before zero "
          "torque is applied and reported", low=1e-3, high=3600.0),
    Param("resend_period", 0.25, "Lockstep: wall seconds before an unanswered state is "
          "published again", low=1e-3, high=3600.0),
    Param("wait_for_subscribers", 0, "Start stepping only when this many distinct nodes "
          "subscribe to joint_states, every subscription of joint_states, base/odom and /tf is "
          "matched and a command publisher is; realtime then also waits for the first command "
          "(0: start at once; the wait is logged)", low=0,
          high=1000, read_only=True),
    Param("publish_clock", True, "Publish /clock (false for the second robot of a pair in one "
          "domain)", read_only=True),
    Param("publish_tf", True, "Publish /tf and /tf_static (needs tf2_msgs)", read_only=True),
    Param("limit_action", None, "When an arm joint exceeds its URDF velocity limit: stop (end "
          "the run, as the offline loop) or brake (zero torque, ERROR diagnostic, keep running);"
          " unset: stop for a scenario or bounded run, else brake", type_=STRING,
          choices=("stop", "brake"), read_only=True),
    WAIT_FOR_RECORDER,
    Param("marker_period", 0.1, "Simulated seconds between /robot/markers (0: never)",
          low=0.0, high=1e6),
    Param("progress_period", 0.0, "Simulated seconds between progress log lines (0: none)",
          low=0.0, high=1e6),
    AUTOSTART,
    Param("exit_at_end", True, "End the process when the duration is reached", read_only=True),
    # Sensor and actuator models between plant and controller (core/measurement.py), all off
    # by default; a campaign replay sets them to a run's draw.
    *(Param(f"measurement.{name}", 0.0, f"Gaussian noise standard deviation of the published "
            f"state: {name.removesuffix('_sigma').replace('_', ' ')} [rad, rad/s, m or m/s]",
            low=0.0, high=1e6, read_only=True) for name in SIGMA_FIELDS),
    Param("measurement.delay_steps", 0, "Publish the state of this many periods earlier",
          low=0, high=100000, read_only=True),
    Param("measurement.torque_scale", None, "Actuator gain per joint (unset: 1)",
          type_=DOUBLE_ARRAY, validator=finite_list(), read_only=True),
    Param("measurement.torque_bias", None, "Actuator offset per joint [Nm] (unset: 0)",
          type_=DOUBLE_ARRAY, validator=finite_list(), read_only=True),
    Param("measurement.seed", 0, "Seed of the noise stream", low=0, high=2 ** 63 - 1,
          read_only=True),
]


def _gain(value: list) -> str | None:
    if value is not None and len(value) not in (0, 1, 6):
        return "needs 1 (scalar) or 6 (diagonal) numbers"
    return finite_list()(value or [])


CONTROLLER_PARAMS = [
    *MODEL_PARAMS,
    *FRAME_PARAMS,
    masses_param("controller_masses", "controller"),
    armature_param("controller"),
    *(Param(k, None, f"Gain {k} (eqs. 105-110): 1 or 6 numbers (unset: the scenario's); "
            "settable at run time (Theorem 1 checked)", type_=DOUBLE_ARRAY, validator=_gain)
      for k in ("kp", "kd", "ki")),
    Param("effort_limits", None, "Torque bounds [Nm]: 1 (all joints) or one per arm joint "
          "(unset: the URDF's <limit effort>); settable at run time", type_=DOUBLE_ARRAY,
          validator=finite_list()),
    Param("dt", None, f"Nominal control period [s]; the integral and observer use the states' "
          f"period from their stamps (unset: the scenario's, else {D.DT:g})", type_=DOUBLE,
          low=1e-6, high=10.0, read_only=True),
    Param("w_t", None, "Manipulability threshold of the damping (eq. 127) (unset: the "
          f"scenario's, else {D.W_T:.6g}); settable at run time", type_=DOUBLE, low=1e-12,
          high=1e9),
    Param("lambda0", None, "Largest damping factor (eq. 127); 0: the plain pseudo-inverse "
          f"(unset: the scenario's, else {D.LAMBDA0:g}); settable at run time", type_=DOUBLE,
          low=0.0, high=1e9),
    Param("feedforward", None, "Feedforward law: corrected or paper (as printed) (unset: the "
          "scenario's, else corrected)", type_=STRING, choices=("corrected", "paper"),
          read_only=True),
    Param("dynamics", None, "Route of the controller's model: fast (numba where it imports, "
          "else numpy), numba, numpy or paper (unset: the scenario's controller.dynamics, else "
          "fast)", type_=STRING, choices=DYNAMICS, read_only=True),
    Param("safety", None, "Safe law: on (the paper's law with the guards of docs/safety.md) or "
          "off (the paper's law exactly) (unset: the scenario's, else on; quote "
          "it on the command line: safety:=\"'off'\")", type_=STRING,
          choices=D.SAFETY_CHOICES, read_only=True),
    *(Param(f"guards.{name}", None, f"Guard {name} of the safe law (unset: the scenario's, "
            f"else {default})", type_=DOUBLE, low=0.0, high=1e9, read_only=True)
      for name, default in D.Guards().as_dict().items()),
    Param("momentum", None, "Fixed total momentum [linear; angular] (6 numbers; unset: the "
          "scenario's, else estimated from each state)", type_=DOUBLE_ARRAY,
          validator=finite_list(6), read_only=True),
    Param("posture", None, "Posture q_c of the null-space posture task (R1), URDF joint "
          "order [rad] (unset: the scenario's controller.posture, else the first measured "
          "joints)", type_=DOUBLE_ARRAY, validator=finite_list(), read_only=True),
    Param("allow_unsafe_gains", False, "Accept gains that violate Theorem 1, with a warning "
          "(or the scenario's controller.allow_unsafe_gains)", read_only=True),
    Param("sync", "exact", "Input pairing: exact (the three inputs of one stamp, every state in "
          "order: lockstep) or latest (the newest joint state, the base state and reference "
          "brought to its stamp; a plant at its own rate)", choices=MODES, read_only=True),
    Param("max_input_gap", 0.02, "latest: the largest distance [s] between a base state or "
          "reference and the joint-state stamp it is brought to (farther: the state is not "
          "answered, and skipped when a newer one comes)", low=0.0, high=10.0, read_only=True),
    Param("input_timeout", 1.0, "Wall seconds after which a missing input is stale (zero "
          "torque)", low=1e-3, high=3600.0),
    WAIT_FOR_RECORDER,
    AUTOSTART,
]
