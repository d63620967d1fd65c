"""The controller, eqs. (95)–(128): its terms, gain checks and saturation.

Error function (97–107), feedforward (110, corrected), Lyapunov (111), feedback linearization
(95–96), SR-inverse (123–128), gain checks (Theorem 1), saturation.
"""

from pathlib import Path

import numpy as np
import pytest
from support_numerics import central_difference

import spacemanip_ros as sm
from spacemanip_ros.core import control as C
from spacemanip_ros.core import control_layout as L
from spacemanip_ros.core.control_defaults import Guards
from spacemanip_ros.core.dynamics import Dynamics
from spacemanip_ros.core.kinematics import Kinematics
from spacemanip_ros.core.lie import exp_se3_general, inv_se3, vee6
from spacemanip_ros.core.reduction import control_terms_paper

GAINS = {"kp": 60.0, "kd": 15.0, "ki": 10.0}


def _motion(seed):
    """Two SE(3) curves g(t), gbar(t) through random poses with random twists/accelerations."""
    rng = np.random.default_rng(seed)
    g0, gb0 = exp_se3_general(rng.normal(size=6)), exp_se3_general(rng.normal(size=6))
    V, A, Vb, Ab = (rng.normal(size=6) for _ in range(4))

    def g(t):  # body twist V + A t (to first order), any smooth curve will do
        return g0 @ exp_se3_general(V * t + 0.5 * A * t * t)

    def gb(t):
        return gb0 @ exp_se3_general(Vb * t + 0.5 * Ab * t * t)

    return g, gb, V, Vb, Ab


@pytest.mark.parametrize("seed", range(4))
def test_gradient_of_psi_exact_and_printed(seed):
    """dpsi/dt = grad psi . V_e (107) with the exact gradient; the printed one is off."""
    g, gb, V, Vb, _ = _motion(seed)
    ge = lambda t: C.pose_error(gb(t), g(t))  # noqa: E731
    dpsi = float(central_difference(lambda s: C.error_function(ge(s[0])), np.zeros(1),
                                    np.ones(1)))
    V_e = C.velocity_error(ge(0.0), V, Vb)
    assert np.isclose(C.error_gradient(ge(0.0)) @ V_e, dpsi, rtol=1e-7, atol=1e-9)
    printed = C.error_gradient(ge(0.0), literal=True) @ V_e
    assert abs(printed - dpsi) > 1e-4 * max(1.0, abs(dpsi))
    # V_e is the body velocity of g_e (104)
    dge = central_difference(lambda s: ge(s[0]), np.zeros(1), np.ones(1))
    assert np.allclose(vee6(inv_se3(ge(0.0)) @ dge), V_e, atol=1e-7)


@pytest.mark.parametrize("seed", range(4))
def test_corrected_feedforward_makes_eq_114_hold(seed):
    """d/dt (Ad_{g_e^-1} bar V) = U_ff (corrected): then dV_e/dt = dV/dt - U_ff = U_pi + U_d."""
    g, gb, V, Vb, Ab = _motion(seed)

    def transported(s):
        t = s[0]
        ge = C.pose_error(gb(t), g(t))
        return C.Ad_inv(ge) @ (Vb + Ab * t)

    d = central_difference(transported, np.zeros(1), np.ones(1))
    ge0 = C.pose_error(gb(0.0), g(0.0))
    assert np.allclose(C.feedforward(ge0, V, Vb, Ab), d, atol=1e-7)
    assert np.abs(C.feedforward(ge0, V, Vb, Ab, literal=True) - d).max() > 1e-3


def test_manipulability_damping_and_sr_inverse():
    rng = np.random.default_rng(3)
    J = rng.normal(size=(6, 7))
    x = rng.normal(size=6)
    assert np.isclose(C.manipulability(J), np.sqrt(np.linalg.det(J @ J.T)))
    assert np.allclose(C.sr_inverse_apply(J, 0.0, x), np.linalg.pinv(J) @ x)
    lam = 0.7  # eq. (126) with the plus sign: the minimizer of |J y - x|^2 + lam |y|^2 (125)
    y = C.sr_inverse_apply(J, lam, x)
    assert np.allclose((J.T @ J + lam * np.eye(7)) @ y, J.T @ x)
    Jsq = J[:, :6]
    assert np.allclose(C.sr_inverse_apply(Jsq, 0.0, x), np.linalg.solve(Jsq, x))
    w_t, l0 = 10 ** 0.5, 200.0
    assert C.damping_factor(w_t, w_t, l0) == 0.0 and C.damping_factor(5.0, w_t, l0) == 0.0
    assert C.damping_factor(0.0, w_t, l0) == l0
    assert np.isclose(C.damping_factor(0.5, w_t, l0), l0 * (1 - 0.5 / w_t) ** 2)


@pytest.mark.parametrize("kw, pattern", [
    ({"kp": 60, "kd": 10, "ki": 15}, r"Kd - Ki is not positive definite"),
    ({"kp": 60, "kd": 10, "ki": 10}, r"Kd - Ki is not positive definite"),
    ({"kp": -1, "kd": 15, "ki": 10}, r"Kp is not positive definite"),
    ({"kp": 60, "kd": np.triu(np.ones((6, 6))) * 15, "ki": 10}, r"Kd is not symmetric"),
    ({"kp": 60, "kd": 15, "ki": np.zeros(6)}, r"Ki is not positive definite"),
    ({"kp": np.ones(5), "kd": 15, "ki": 10}, r"kp: expected a scalar, 6 values or a 6x6"),
    ({"kp": np.inf, "kd": 15, "ki": 10}, r"kp: non-finite entries"),
    ({"kp": 60, "kd": [15, 15, np.nan, 15, 15, 15], "ki": 10}, r"kd: non-finite entries"),
])
@pytest.mark.filterwarnings("error::RuntimeWarning")  # refused before any arithmetic on them
def test_gains_violating_theorem_1_are_refused(robot, kw, pattern):
    with pytest.raises(sm.GainError, match=pattern):
        sm.WorkspaceController(robot, **kw)


def test_unsafe_gains_override_warns(robot):
    with pytest.warns(UserWarning, match="Kd - Ki"):
        sm.WorkspaceController(robot, kp=60, kd=10, ki=15, allow_unsafe_gains=True)


def _on_trajectory_start(robot, spin=0.2):
    """
    Return a state whose output is at rest although the base spins (mu != 0).

    dq is in J*'s range.
    """
    phi = np.zeros(13)
    phi[8], phi[9] = np.deg2rad(60.0), np.deg2rad(-90.0)
    dphi = np.zeros(13)
    dphi[3] = spin
    mu = sm.spatial_momentum(robot, phi, dphi)  # base spin alone
    rd = sm.reduced_dynamics(robot, phi, np.zeros(7), mu)
    dq = -np.linalg.pinv(rd.J_star) @ (rd.J_o @ rd.B)
    dphi = sm.reduced_dynamics(robot, phi, dq, mu).dphi
    assert np.abs(sm.reduced_dynamics(robot, phi, dq, mu).V_out).max() < 1e-12
    return phi, dphi


@pytest.mark.parametrize("dynamics", ["fast", "paper"])
def test_one_step_linearizes_the_output(robot, dynamics):
    """With plant = model and no damping, tau of (95) gives dV_N^b/dt = U exactly (eq. 96)."""
    phi, dphi = _on_trajectory_start(robot)
    dphi[6:] += 0.05  # output moving too
    ctrl = sm.WorkspaceController(robot, **GAINS, dynamics=dynamics)
    g = sm.forward_kinematics(robot, phi)
    ref = sm.Reference(g @ exp_se3_general(np.full(6, 0.01)), np.full(6, 0.02), np.full(6, 0.1))
    tau, info = ctrl.step(phi, dphi, ref)
    assert info["damping"] == 0.0 and not info["saturated"]
    dd = sm.forward_dynamics(robot, phi, dphi, tau)  # the paper's route, full system (51)
    dyn = Dynamics(robot, phi)
    Vdot = Kinematics(robot, phi).J_out @ dd + np.tensordot(dphi, dyn.dJ_out, axes=1) @ dphi
    assert np.abs(Vdot - info["U"]).max() < 1e-8 * max(1.0, np.abs(info["U"]).max())


def _nominal_run(robot, phi, dphi, traj, dt, steps, **kw):
    plant = sm.Plant(robot, phi, dphi, substep=dt)
    ctrl = sm.WorkspaceController(robot, **GAINS, dt=dt, **kw)
    return sm.run_closed_loop(plant, ctrl, traj, dt, steps)


@pytest.mark.slow
@pytest.mark.parametrize("spin", [0.0, 0.2])
def test_nominal_tracking_from_the_trajectory(robot, spin):
    """
    Plant = model: starting on the trapezoid of 10.2.1, the error stays below 1e-6 m / 1e-6 rad.

    The only error left is the zero-order hold (U is held over dt while the state moves): it
    is first order in dt (halves with dt), 6e-6 at 1 ms, below 1e-6 at 0.1 ms.
    """
    phi, dphi = _on_trajectory_start(robot, spin)
    traj = sm.Trapezoid(sm.forward_kinematics(robot, phi), [0.2] * 3, [0.09] * 3, 0.65, 0.1,
                        0.75)
    peak = {}
    for dt in (1e-3, 5e-4, 1e-4):
        res = _nominal_run(robot, phi, dphi, traj, dt, int(round(2.4 / dt)))
        assert res.stopped == "" and len(res.t) == int(round(2.4 / dt))
        peak[dt] = (res.telemetry["position_error"].max(), res.telemetry["rotation_error"].max())
        mu = res.mu_true
        assert np.abs(mu - mu[0]).max() < 1e-12 * max(1.0, abs(mu).max())
    assert peak[1e-4][0] < 1e-6 and peak[1e-4][1] < 1e-6, peak
    for i in range(2):
        assert 1.8 < peak[1e-3][i] / peak[5e-4][i] < 2.2, peak  # first order in dt


def test_lyapunov_decreases_from_an_offset_start(robot):
    """Off the trajectory: V_L (111) never increases beyond integration tolerance; error -> 0."""
    phi, dphi = _on_trajectory_start(robot)
    g = sm.forward_kinematics(robot, phi)
    offset = exp_se3_general(np.array([0.02, -0.015, 0.01, 0.02, -0.01, 0.015]))
    res = _nominal_run(robot, phi, dphi, sm.Hold(g @ offset), 1e-3, 3000)
    V_L = res.telemetry["lyapunov"]
    rises = np.diff(V_L)
    assert rises.max() < 1e-4 * V_L[0], rises.max() / V_L[0]
    assert V_L[-1] < 0.05 * V_L[0]
    assert res.telemetry["position_error"][-1] < 0.05 * res.telemetry["position_error"][0]


def test_saturation_and_non_finite_input(robot):
    xml = Path(robot.urdf_path).read_text().replace('effort="200"', 'effort="0.5"')
    weak = sm.load_robot(urdf_xml=xml)
    phi, dphi = _on_trajectory_start(weak)
    ctrl = sm.WorkspaceController(weak, **GAINS)
    g = sm.forward_kinematics(weak, phi)
    tau, info = ctrl.step(phi, dphi, sm.Reference(g @ exp_se3_general(np.full(6, 0.2)),
                                                  np.zeros(6), np.zeros(6)))
    assert np.all(np.abs(tau) <= weak.effort_limits)
    assert "shoulder_z" in info["saturated"] and info["saturated_count"] == len(info["saturated"])
    bad = dphi.copy()
    bad[7] = np.nan
    tau, info = ctrl.step(phi, bad, sm.Reference(g, np.zeros(6), np.zeros(6)))
    assert np.all(tau == 0.0) and info["fault"]


@pytest.mark.parametrize("law", ["paper", "safe", "safe, weighted (R3)"])
@pytest.mark.parametrize("literal", [False, True])
@pytest.mark.parametrize("seed", range(3))
def test_compiled_law_equals_numpy_law(robot, seed, literal, law):
    """The compiled kernels and the numpy reference fill the same output vector."""
    safe = law != "paper"
    pytest.importorskip("numba")
    from spacemanip_ros.core.control_numba import Scratch as PaperScratch  # noqa: PLC0415 - numba optional
    from spacemanip_ros.core.control_numba import control_law_kernel  # noqa: PLC0415 - numba optional
    from spacemanip_ros.core.control_safe_numba import Scratch, safe_law_kernel  # noqa: PLC0415 - numba optional

    rng = np.random.default_rng(seed)
    phi = rng.uniform(-0.5, 0.5, 13)
    dphi = rng.normal(0.0, 0.3, 13)
    T = control_terms_paper(robot, phi, dphi[6:], rng.normal(size=6))
    J_arm = Kinematics(robot, phi).J_out[:, 6:]
    g = T.g_out @ exp_se3_general(rng.normal(0.0, 0.3, 6))
    ref = sm.Reference(g, rng.normal(size=6), rng.normal(size=6))
    F_i = rng.normal(size=6)
    kp = np.diag(rng.uniform(30, 60, 6))
    kd, ki = np.diag(rng.uniform(15, 20, 6)), np.diag(rng.uniform(1, 10, 6))
    guards = None if not safe else Guards(allocation_weight=0.5 if "R3" in law else 0.0)
    z_posture = rng.normal(0.0, 0.5, 7) if safe else None  # the posture task's acceleration (R1)
    w = Scratch(7)
    for lambda0, w_t in ((200.0, 10 ** 0.5), (200.0, 50.0)):  # undamped, then damped
        a, b = np.empty(L.size(7)), np.empty(L.size(7))
        args = (ref.pose, ref.twist, ref.accel, F_i, kp, kd, ki, np.linalg.inv(kp), w_t, lambda0,
                literal)
        C.control_law(T, dphi[6:], J_arm, ref, F_i, kp, kd, ki, np.linalg.inv(kp), w_t,
                      lambda0, literal, guards, a, z_posture)
        if safe:
            safe_law_kernel(T.g_out, T.V_out, T.J_star, T.M, T.h, T.out_bias, dphi[6:], J_arm,
                            z_posture, *args, np.array(guards.kernel_vector()), w.m6, w.v6,
                            w.vn, w.m6n, b)
        else:
            p = PaperScratch(7)
            control_law_kernel(T.g_out, T.V_out, T.J_star, T.M, T.h, T.out_bias, dphi[6:], *args,
                               p.m3, p.v3, p.v6, p.m6, p.vn, p.la, p.lf, p.li, b)
        assert np.allclose(a, b, rtol=1e-10, atol=1e-10)
    assert b[L.DAMPING] > 0.0  # the second case is damped
    assert b[L.ERROR_CLAMPED] == float(safe)  # the random pose error exceeds the clamp


def _moving_step(ctrl, robot):
    phi = np.concatenate([np.zeros(6), np.deg2rad([0, 20, -25, -60, 10, 20, 30])])
    dphi = np.full(robot.n_dof, 0.05)
    g = sm.forward_kinematics(robot, phi) @ exp_se3_general(np.full(6, 0.01))
    return ctrl.step(phi, dphi, sm.Reference(g, np.full(6, 0.02), np.zeros(6)))[0]


def test_set_gains_between_steps_equals_a_fresh_controller():
    robot = sm.load_robot()
    ctrl = sm.WorkspaceController(robot, **GAINS)
    ctrl.set_gains(kp=[80, 80, 80, 70, 70, 70], kd=20.0, w_t=2.0, lambda0=150.0,
                   effort_limits=5.0)
    fresh = sm.WorkspaceController(robot, kp=[80, 80, 80, 70, 70, 70], kd=20.0, ki=10.0,
                                   w_t=2.0, lambda0=150.0)
    fresh.tau_max = np.full(robot.n_arm, 5.0)
    tau = _moving_step(ctrl, robot)
    assert np.array_equal(tau, _moving_step(fresh, robot))
    assert np.abs(tau).max() <= 5.0


@pytest.mark.parametrize(("change", "message"), [
    ({"ki": 20.0}, r"Theorem 1.*Kd - Ki is not positive definite"),
    ({"kp": [60.0] * 5}, "kp: expected a scalar, 6 values or a 6x6 matrix"),
    ({"w_t": 0.0}, "w_t must be positive"),
    ({"lambda0": -1.0}, "lambda0 must be >= 0"),
    ({"effort_limits": [1.0, 2.0]}, "effort_limits must be 1 or 7 positive numbers"),
    ({"kd": 30.0, "effort_limits": -1.0}, "effort_limits"),
])
def test_set_gains_refuses_naming_the_value_and_changes_nothing(change, message):
    robot = sm.load_robot()
    ctrl = sm.WorkspaceController(robot, **GAINS)
    before = (ctrl.kp.copy(), ctrl.kd.copy(), ctrl.ki.copy(), ctrl.w_t, ctrl.lambda0,
              ctrl.tau_max.copy())
    with pytest.raises(sm.GainError, match=message):
        ctrl.set_gains(**change)
    with pytest.raises(sm.GainError, match=message):
        ctrl.set_gains(**change, check_only=True)
    after = (ctrl.kp, ctrl.kd, ctrl.ki, ctrl.w_t, ctrl.lambda0, ctrl.tau_max)
    assert all(np.array_equal(a, b) for a, b in zip(before, after, strict=True))
