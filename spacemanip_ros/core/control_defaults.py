"""
Defaults of the workspace controller in one place, and the guard parameters of the safe law.

Every default used by the controller class, the scenario loader, the controller node and the
report comes from here: the paper's gains (section 10: Kp = 60, Kd = 15, Ki = 10), its damping
(eq. 128: ``w_t = sqrt(10)``, ``lambda0 = 200``) and the guards of ``safety="on"``
(docs/safety.md).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields

from .errors import GainError

KP, KD, KI = 60.0, 15.0, 10.0
DT = 0.01
#: Longest measured period, in control periods ``dt``, that a step integrates over (eq. 109)
#: and that the observer pairs a sample across (R2b). One late or lost state gives 2 dt; a
#: longer gap (an input outage, a plant's command timeout) holds torques the controller did
#: not send and errors it did not see: the step then integrates one ``dt`` and pairs nothing.
MAX_STEP_PERIODS = 2.5
#: The plant's largest RK4 sub-step [s] when a scenario gives none (plant.substep).
SUBSTEP = 1e-3
#: Largest measurement latency [control periods] the rate prediction (R4) is asked to span: it
#: holds the previous step's model terms over the whole latency (first order in its length).
MAX_LATENCY_STEPS = 10
W_T = math.sqrt(10.0)
LAMBDA0 = 200.0
FEEDFORWARD = "corrected"
DYNAMICS = "fast"
SAFETY = "on"
SAFETY_CHOICES = ("on", "off")


@dataclass(frozen=True)
class Guards:
    """
    Gains of what ``safety="on"`` adds to the paper's law: guards S1–S5 and terms R1–R4.

    The guards are docs/safety.md; the robustness terms docs/robustness.md.

    :param joint_damping: ``k_q0`` [1/s], joint-speed damping always applied through the damped
        null-space projector (S3); with ``lambda = 0`` it acts on self-motion only.
    :param joint_damping_max: ``k_q1`` [1/s], the joint damping reached at ``lambda = lambda0``
        (linear in ``lambda / lambda0`` between, S3).
    :param manipulability_gain: ``k_w`` [1/s^2], ascent of the manipulability gradient while
        damped, scaled by ``lambda / lambda0`` (S4).
    :param clamp_position: ``e_p`` [m], largest position error the law acts on (S1).
    :param clamp_rotation: ``e_r`` [rad], largest rotation error (sine of the angle) (S1).
    :param integral_leak: ``k_i`` [1/s], decay rate of the integral while it is frozen (S2).
    :param posture_gain: ``k_c`` [1/s^2], stiffness of the null-space posture task toward the
        posture ``q_c`` (R1); 0 turns the task off.
    :param posture_damping: ``d_c`` [1/s], joint-speed damping the posture task adds to
        ``k_q0`` (R1); the default makes ``k_q0 + d_c = 2 sqrt(k_c)``: the self-motion is
        critically damped while ``lambda = 0``.
    :param observer_time_constant: ``T_o`` [s], time constant of the joint torque-error
        observer (R2); 0 turns the observer off.
    :param allocation_weight: ``p`` [-], exponent of the inertia-weighted allocation (R3):
        the damped inverse minimizes ``ddq^T W ddq`` with ``W = diag(M_jj / m)^p`` (``m`` the
        geometric mean of the ``M_jj``), so the light joints take more of the task; 0 (the
        default) is the minimum-norm inverse of eq. (126), 1 weights by the joints' inertias.
        Opt-in: docs/studies/robust_terms.md has what it measured.
    :param latency_steps: ``m`` [control periods], the sensor chain's latency that the measured
        state is predicted over with the controller's model and the torques sent since (R4,
        ``core/state_prediction``); an integer in [0, 10], 0 (the default) uses the state as
        measured. Opt-in: set it to
        the latency of the measurements the controller receives (docs/robustness.md).
    """

    joint_damping: float = 0.5
    joint_damping_max: float = 20.0
    manipulability_gain: float = 1.0
    clamp_position: float = 0.08
    clamp_rotation: float = 0.1
    integral_leak: float = 1.0
    posture_gain: float = 1.0
    posture_damping: float = 1.5
    observer_time_constant: float = 0.04
    allocation_weight: float = 0.0
    latency_steps: float = 0.0

    def kernel_vector(self) -> tuple[float, ...]:
        """Return ``(k_q0, k_q1, k_w, e_p, e_r, p)``: the compiled safe law's ``guards``."""
        return (self.joint_damping, self.joint_damping_max, self.manipulability_gain,
                self.clamp_position, self.clamp_rotation, self.allocation_weight)

    def __post_init__(self) -> None:
        for f in fields(self):
            val = getattr(self, f.name)
            if not (isinstance(val, (int, float)) and math.isfinite(val)):
                raise GainError(f"guard {f.name} must be a finite number, got {val!r}")
            positive = f.name.startswith("clamp")
            if val < 0.0 or (positive and val == 0.0):
                raise GainError(f"guard {f.name} must be {'> 0' if positive else '>= 0'}, "
                                f"got {val}")
        if self.allocation_weight > 1.0:
            raise GainError(f"guard allocation_weight must be in [0, 1] (1 weights by the "
                            f"joints' inertias), got {self.allocation_weight}")
        if self.latency_steps != int(self.latency_steps) or self.latency_steps > MAX_LATENCY_STEPS:
            raise GainError(f"guard latency_steps must be an integer in [0, {MAX_LATENCY_STEPS}] "
                            f"(control periods), got {self.latency_steps}")
        if self.joint_damping_max < self.joint_damping:
            raise GainError(f"guard joint_damping_max ({self.joint_damping_max}) must be >= "
                            f"joint_damping ({self.joint_damping})")

    def as_dict(self) -> dict:
        """Return the guard parameters as a name -> value mapping."""
        return asdict(self)


#: The robustness terms (R1–R4) off: ``safety="on"`` with these guard values is the safe law
#: of S1–S5 alone.
ROBUST_TERMS_OFF = {"posture_gain": 0.0, "posture_damping": 0.0, "observer_time_constant": 0.0,
                    "allocation_weight": 0.0, "latency_steps": 0.0}


def guards_from(values: dict | None) -> Guards:
    """Return :class:`Guards` from a (possibly partial) mapping; unknown names are refused."""
    values = dict(values or {})
    known = {f.name for f in fields(Guards)}
    unknown = sorted(set(values) - known)
    if unknown:
        raise GainError(f"unknown guard parameter(s) {unknown} (known: {sorted(known)})")
    return Guards(**{k: float(v) if isinstance(v, (int, float)) and not isinstance(v, bool)
                     else v for k, v in values.items()})
