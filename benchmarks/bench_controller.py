"""
Cost of the controller step and of the offline closed loops (figures, not assertions).

Prints: one ``WorkspaceController.step`` on the paper's robot for both dynamics routes and both
laws (``safety="off"``: the paper's; ``"on"``: the safe law), in a generic and in a damped
state (median and p99 of single calls), and the allocations of one compiled law call; one RK4
plant sub-step; the real-time factor of the offline
10.2.1 and 10.2.2 closed loops (with 10.2.1's momentum drift); and the controller step and plant
sub-step on generated chains of 7, 14, 28 and 56 arm DOF with the growth exponent (14 → 56);
the default law's step against the safe law alone (the cost of R1 + R2); each law's step
against the Pinocchio-based reference step of the same law (``pinocchio_controller.py``).

Run: ``.venv/bin/python benchmarks/bench_controller.py [--budget SECONDS]``.
"""

from __future__ import annotations

import argparse
import functools
import os
import sys
import tempfile
import time

import numpy as np

os.environ.setdefault("NUMBA_NRT_STATS", "1")  # before numba is imported: allocation counts
sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

import numba
from bench_dynamics import median_seconds, us
from bench_machine import machine
from chain_urdf import load_chain
from numba.core.runtime import rtsys
from pinocchio_controller import PinocchioController

import spacemanip_ros as sm
from spacemanip_ros.core import control_defaults as D
from spacemanip_ros.core.control_numba import Scratch as PaperScratch
from spacemanip_ros.core.control_numba import control_law_kernel
from spacemanip_ros.core.control_safe_numba import Scratch as SafeScratch
from spacemanip_ros.core.control_safe_numba import safe_law_kernel
from spacemanip_ros.core.control_step_numba import controller_step
from spacemanip_ros.core.robot import RobotModel

CHAIN_DOFS = (7, 14, 28, 56)


def start_state(robot: RobotModel) -> tuple[np.ndarray, np.ndarray, sm.Reference]:
    """Return a generic state (base spinning, arm moving) and a reference near the output."""
    rng = np.random.default_rng(1)
    phi = rng.uniform(-0.4, 0.4, robot.n_dof)
    dphi = rng.normal(0.0, 0.1, robot.n_dof)
    g = sm.forward_kinematics(robot, phi)
    return phi, dphi, sm.Reference(g, np.full(6, 0.01), np.zeros(6))


def damped_state(robot: RobotModel) -> tuple[np.ndarray, np.ndarray, sm.Reference]:
    """Return a state near the straight elbow (damped inverse active) and a target beyond reach."""
    phi = np.zeros(robot.n_dof)
    phi[8], phi[9] = np.deg2rad(10.0), np.deg2rad(-3.0)
    dphi = np.full(robot.n_dof, 0.1)
    g = sm.forward_kinematics(robot, phi)
    g[:3, 3] *= 1.5
    return phi, dphi, sm.Reference(g, np.zeros(6), np.zeros(6))


def step_timings(robot: RobotModel, dynamics: str, n: int, safety: str = "on",
                 state: tuple | None = None) -> np.ndarray:
    """Wall time of ``n`` single controller steps (after a warm-up), seconds."""
    ctrl = sm.WorkspaceController(robot, D.KP, D.KD, D.KI, dynamics=dynamics, safety=safety)
    phi, dphi, ref = state or start_state(robot)
    for _ in range(5):
        ctrl.step(phi, dphi, ref)
    out = np.empty(n)
    for i in range(n):
        t0 = time.perf_counter()
        ctrl.step(phi, dphi, ref)
        out[i] = time.perf_counter() - t0
    return out


def law_allocations(robot: RobotModel, safety: str) -> tuple[int, int]:
    """
    Allocations of numba's runtime in one call of the compiled control law (damped state).

    :returns: ``(total, boxed)``: all of them, and those numba's dispatcher makes to box the
        call's array arguments (one NRT meminfo per array, no data copied), counted on a
        compiled no-op called with the same arguments. ``total - boxed`` is what the law
        itself allocates.
    """
    ctrl = sm.WorkspaceController(robot, D.KP, D.KD, D.KI, safety=safety)
    phi, dphi, ref = damped_state(robot)
    mu, T = ctrl.model.control_terms_measured(phi, dphi)
    J_arm, dq = ctrl.model.output_jacobian(phi)[:, 6:].copy(), dphi[6:].copy()
    terms = (T.g_out, T.V_out, T.J_star, T.M, T.h, T.out_bias, dq)
    gains = (ctrl.F_i, ctrl.kp, ctrl.kd, ctrl.ki, ctrl.kp_inv, ctrl.w_t, ctrl.lambda0,
             ctrl.literal)
    targets = (ref.pose, ref.twist, ref.accel)
    if safety == "off":
        p = PaperScratch(robot.n_arm)
        kernel, args = control_law_kernel, (*terms, *targets, *gains, p.m3, p.v3, p.v6, p.m6,
                                             p.vn, p.la, p.lf, p.li, ctrl._out)
    else:
        w = SafeScratch(robot.n_arm)
        kernel, args = safe_law_kernel, (*terms, J_arm, w.zeros, *targets, *gains,
                                         np.array(ctrl.guards.kernel_vector()), w.m6, w.v6, w.vn,
                                         w.m6n, ctrl._out)
    return allocations(kernel, *args), allocations(_no_op, *args)


def period_allocations(robot: RobotModel, safety: str) -> tuple[int, int]:
    """
    Allocations of numba's runtime in one compiled controller period (``step``'s kernel).

    :returns: ``(total, boxed)`` as :func:`law_allocations`: the kernel called from Python,
        and the boxing of its arguments alone (``total - boxed``: what the period allocates).
    """
    ctrl = sm.WorkspaceController(robot, D.KP, D.KD, D.KI, safety=safety)
    phi, dphi, ref = damped_state(robot)
    args = (phi, dphi, dphi[6:], ref.pose, ref.twist, ref.accel,
            *ctrl.compiled.arguments(ctrl, ctrl.dt))
    return allocations(controller_step, *args), allocations(_no_op, *args)


def allocations(fn: object, *args: object) -> int:
    """Return the NRT allocations of the second call ``fn(*args)`` (the first compiles)."""
    fn(*args)
    before = rtsys.get_allocation_stats().alloc
    fn(*args)
    return rtsys.get_allocation_stats().alloc - before


@numba.njit
def _no_op(*args) -> None:  # pragma: no cover - compiled
    """Take any arguments and do nothing (what boxing them costs)."""


def controller_table() -> None:
    """Time the controller step on the paper's robot: both routes, both laws, (un)damped."""
    robot = sm.load_robot()
    print("\nController step on the paper's robot (13 DOF), single calls")
    print(f"{'route':<8}{'law':<12}{'state':<10}{'median':>10}{'p99':>10}{'calls':>8}")
    med = {}
    cases = [("fast", "off", "generic", 5000), ("fast", "on", "generic", 5000),
             ("fast", "off", "damped", 5000), ("fast", "on", "damped", 5000),
             ("paper", "on", "generic", 200)]
    for route, safety, kind, n in cases:
        state = damped_state(robot) if kind == "damped" else None
        t = step_timings(robot, route, n, safety, state)
        med[route, safety, kind] = np.median(t)
        law = "paper" if safety == "off" else "safe"
        print(f"{route:<8}{law:<12}{kind:<10}{us(np.median(t)):>10}"
              f"{us(np.percentile(t, 99)):>10}{n:>8}")
    print(f"speed-up fast vs paper route: "
          f"{med['paper', 'on', 'generic'] / med['fast', 'on', 'generic']:.0f}x")
    for safety in ("off", "on"):
        total, boxed = law_allocations(robot, safety)
        print(f"numba runtime allocations per compiled law call (safety={safety}, damped): "
              f"{total} = {boxed} array arguments boxed by the dispatcher + {total - boxed} "
              "inside the law")
        total, boxed = period_allocations(robot, safety)
        print(f"  per compiled controller period (terms, law, observer, integral) called from "
              f"Python: {total} = {boxed} boxed + {total - boxed} inside the period")


def interleaved_step_times(ctrls: dict[str, sm.WorkspaceController], state: tuple,
                           rounds: int, n: int) -> dict[str, np.ndarray]:
    """
    Return each controller's mean step time in each of ``rounds`` interleaved rounds [s].

    After a warm-up, every round times ``n`` steps of each controller in turn at ``state``
    ``(phi, dphi, ref)``, so the machine's drift between rounds hits all of them alike.
    """
    for ctrl in ctrls.values():
        for _ in range(50):
            ctrl.step(*state)
    times = {k: np.empty(rounds) for k in ctrls}
    for r in range(rounds):
        for name, ctrl in ctrls.items():
            t0 = time.perf_counter()
            for _ in range(n):
                ctrl.step(*state)
            times[name][r] = (time.perf_counter() - t0) / n
    return times


def robust_terms_cost(rounds: int = 15, n: int = 300) -> None:
    """
    Print the default law's step (safe + posture R1 + observer R2) against the safe law alone.

    Interleaved rounds of ``n`` steps each, the ratio the median of the rounds' ratios (the
    machine's speed drifts between rounds; a ratio within a round does not).
    """
    robot = sm.load_robot()
    phi, dphi, ref = start_state(robot)
    laws = {"default": sm.WorkspaceController(robot, D.KP, D.KD, D.KI),
            "safe": sm.WorkspaceController(robot, D.KP, D.KD, D.KI,
                                           guards={**D.Guards().as_dict(),
                                                   **D.ROBUST_TERMS_OFF})}
    times = interleaved_step_times(laws, (phi, dphi, ref), rounds, n)
    ratio = np.median(times["default"] / times["safe"])
    print(f"\nDefault law (R1 + R2) vs the safe law alone, one step: "
          f"{us(np.median(times['default']))} vs {us(np.median(times['safe']))}, ratio "
          f"{ratio:.2f} (median of {rounds} interleaved rounds)")


def pinocchio_reference_table(rounds: int = 15, n: int = 200) -> None:
    """
    Print each law's step against the Pinocchio-based reference step of the same law.

    The package's step (compiled law, ``dynamics="fast"``) and
    :class:`~pinocchio_controller.PinocchioController` (Pinocchio's terms reduced in numpy,
    the numpy law) for the default, the safe and the paper's law, at :func:`start_state`
    (where the damping is on) and at the same state with 10.2.1's elbow (damping off): the
    medians over interleaved rounds and the median of the rounds' ratios (target <= 0.25),
    then the time of the reference's terms alone.
    """
    robot = sm.load_robot()
    laws = {"default": {}, "safe": {"guards": {**D.Guards().as_dict(), **D.ROBUST_TERMS_OFF}},
            "paper": {"safety": "off"}}
    phi, dphi, ref = start_state(robot)
    elbow = phi.copy()
    elbow[8], elbow[9] = np.deg2rad(60.0), np.deg2rad(-90.0)
    states = {"generic": (phi, dphi, ref),
              "undamped": (elbow, dphi, sm.Reference(sm.forward_kinematics(robot, elbow),
                                                     ref.twist, ref.accel))}
    print(f"\nController step vs the Pinocchio-based reference step of the same law "
          f"({rounds} interleaved rounds of {n} steps)")
    print(f"{'law':<10}{'state':<10}{'package':>10}{'pinocchio':>11}{'ratio':>8}"
          f"  (target <= 0.25)")
    for kind, state in states.items():
        ctrls = {}
        for law, kwargs in laws.items():
            ctrls[law, "package"] = sm.WorkspaceController(robot, D.KP, D.KD, D.KI, **kwargs)
            ctrls[law, "pinocchio"] = PinocchioController(robot, D.KP, D.KD, D.KI, **kwargs)
        times = interleaved_step_times(ctrls, state, rounds, n)
        for law in laws:
            own, pin_ref = times[law, "package"], times[law, "pinocchio"]
            print(f"{law:<10}{kind:<10}{us(np.median(own)):>10}{us(np.median(pin_ref)):>11}"
                  f"{np.median(own / pin_ref):>8.2f}")
    terms = ctrls["paper", "pinocchio"].model.control_terms_measured
    print(f"of a reference step, Pinocchio's terms and their reduction: "
          f"{us(median_seconds(lambda: terms(phi, dphi), 0.5)).strip()} us (the rest: the "
          f"numpy law and the step's bookkeeping)")


def public_api_table(budget: float) -> None:
    """Medians of the public functions (the paper's route) on the paper's robot."""
    robot = sm.load_robot()
    phi, dphi, _ = start_state(robot)
    mu = sm.spatial_momentum(robot, phi, dphi)
    print("\nPublic API on the paper's robot (paper route), median of one call")
    for name, f in (("mass_matrix", lambda: sm.mass_matrix(robot, phi)),
                    ("coriolis_matrix", lambda: sm.coriolis_matrix(robot, phi, dphi)),
                    ("reduced_dynamics", lambda: sm.reduced_dynamics(robot, phi, dphi[6:], mu)),
                    ("forward_dynamics", lambda: sm.forward_dynamics(robot, phi, dphi,
                                                                      np.zeros(7)))):
        print(f"{name:<18}{us(median_seconds(f, budget))} us")


def closed_loop_table() -> None:
    """Real-time factor of the offline 10.2.1 and 10.2.2 runs (fast route, after warm-up)."""
    print("\nOffline closed loops (plant: Table 3 masses, scenario RK4 sub-step; controller "
          "100 Hz)")
    print(f"{'scenario':<13}{'simulated':>11}{'wall':>9}{'x real time':>13}  momentum drift")
    for name in ("trapezoid", "singularity"):
        scen = sm.load_scenario(name)
        sm.run_scenario(scen)  # warm-up (numba cache, imports)
        t0 = time.perf_counter()
        res = sm.run_scenario(scen)
        wall = time.perf_counter() - t0
        sim = len(res.t) * scen.dt
        drift = np.abs(res.mu_true - res.mu_true[0]).max()
        note = f"  (stopped: {res.stopped})" if res.stopped else ""
        print(f"{name:<13}{sim:>10.2f}s{wall:>8.3f}s{sim / wall:>12.0f}x  {drift:.1e}"
              f"  (sub-step {scen.substep * 1e3:g} ms){note}")


def chain_table(budget: float) -> None:
    """Time the controller step and one plant sub-step on generated chains, both routes."""
    print("\nGenerated chains on the paper's base: controller step / plant RK4 sub-step")
    print(f"{'arm DOF':<9}" + "".join(f"{d:>12}" for d in CHAIN_DOFS) + f"{'exponent':>11}")
    tmp = tempfile.mkdtemp(prefix="spacemanip_chains_")
    for route in ("fast", "paper"):
        for what in ("controller", "plant"):
            row = []
            for dof in CHAIN_DOFS:
                robot = load_chain(tmp, dof)
                phi, dphi, ref = start_state(robot)
                if what == "controller":
                    ctrl = sm.WorkspaceController(robot, D.KP, D.KD, D.KI, dynamics=route)
                    f = functools.partial(ctrl.step, phi, dphi, ref)
                else:
                    plant = sm.Plant(robot, phi, dphi, substep=1e-3, dynamics=route)
                    tau = np.zeros(robot.n_arm)
                    f = functools.partial(plant.step, tau, 1e-3)
                row.append(median_seconds(f, budget if route == "fast" else budget / 2,
                                          batches=3 if route == "paper" else 7))
            slope = np.polyfit(np.log(CHAIN_DOFS[1:]), np.log(row[1:]), 1)[0]
            print(f"{route + ' ' + what:<9}"[:22].ljust(9) + "".join(f"{us(x):>12}" for x in row)
                  + f"{slope:>11.2f}")


def main() -> None:
    """Print every table."""
    ap = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    ap.add_argument("--budget", type=float, default=0.5, help="seconds per timed figure")
    args = ap.parse_args()
    print(machine())
    controller_table()
    robust_terms_cost()
    pinocchio_reference_table()
    public_api_table(args.budget)
    closed_loop_table()
    chain_table(args.budget)


if __name__ == "__main__":
    main()
