"""
Cost of every dynamic term: the paper's route against the fast path (both backends).

Prints, on the paper's robot, one RK4 plant sub-step with the momentum projection against a
plain-numpy RK4 over Pinocchio's ``aba`` (the same robot, state and step, timed interleaved in
this process, with their ratio), per-term medians (M̄, bias C̄Φ̇, output Jacobian, momentum,
control terms, forward dynamics) and one plant step (dt = 0.01 s, 1 ms RK4 sub-steps), then
control terms and forward dynamics on generated 7-, 14-, 28- and 56-DOF chains on the same
base with the fitted growth exponent between 14 and 56 arm DOF. Figures, not assertions:
the machine is shared, so each figure is the median of several timed batches.

Run: ``.venv/bin/python benchmarks/bench_dynamics.py [--budget SECONDS] [--plant-only]``.
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import tempfile
import time
from collections.abc import Callable

import numpy as np
import pinocchio as pin

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))),
                                "test", "support"))

from bench_machine import machine
from chain_urdf import load_chain
from support_robots import ARMATURE, pinocchio_model

from spacemanip_ros.core.fast import BACKENDS, FastModel
from spacemanip_ros.core.integrator import make_rk4_step
from spacemanip_ros.core.model import dynamics_model
from spacemanip_ros.core.plant import Plant
from spacemanip_ros.core.robot import RobotModel, load_robot

CHAIN_DOFS = (7, 14, 28, 56)
#: The scenarios' plant sub-step (s).
SUBSTEP = 5e-3


def median_seconds(f: Callable[[], object], budget: float, batches: int = 7) -> float:
    """Return the median over ``batches`` timed batches of the time of one call to ``f``."""
    f()
    t0 = time.perf_counter()
    f()
    once = max(time.perf_counter() - t0, 1e-7)
    number = max(1, int(budget / batches / once))
    times = []
    for _ in range(batches):
        t0 = time.perf_counter()
        for _ in range(number):
            f()
        times.append((time.perf_counter() - t0) / number)
    return statistics.median(times)


def interleaved_medians(fs: dict[str, Callable[[], object]], budget: float,
                        repeats: int = 15) -> dict[str, float]:
    """
    Return per name the median time of one call to ``fs[name]``, timed interleaved.

    Each of ``repeats`` rounds times one batch of every function in turn, so a load change on
    the shared machine hits all of them alike; ratios of the medians are the figures to quote.
    """
    number = {}
    for name, f in fs.items():
        f()
        t0 = time.perf_counter()
        f()
        number[name] = max(1, int(budget / repeats / max(time.perf_counter() - t0, 1e-7)))
    times: dict[str, list[float]] = {name: [] for name in fs}
    for _ in range(repeats):
        for name, f in fs.items():
            t0 = time.perf_counter()
            for _ in range(number[name]):
                f()
            times[name].append((time.perf_counter() - t0) / number[name])
    return {name: statistics.median(t) for name, t in times.items()}


def state(robot: RobotModel, seed: int = 0) -> tuple[np.ndarray, ...]:
    """Return a random ``(phi, dphi, mu, tau_arm)`` away from the base singularity."""
    rng = np.random.default_rng(seed)
    phi = rng.uniform(-1.0, 1.0, robot.n_dof)
    dphi = 0.3 * rng.normal(size=robot.n_dof)
    return phi, dphi, rng.normal(size=6), rng.normal(size=robot.n_arm)


def routes(robot: RobotModel) -> dict[str, dict[str, Callable]]:
    """Return, per route (paper, then each fast backend), the interface's terms on one robot."""
    out = {}
    for name in ("paper", *available_backends()):
        m = dynamics_model(robot, name)
        out["paper" if name == "paper" else f"fast/{name}"] = {
            "mass matrix": lambda p, v, mu, t, m=m: m.mass_matrix(p),
            "bias C dphi": lambda p, v, mu, t, m=m: m.bias(p, v),
            "output Jacobian": lambda p, v, mu, t, m=m: m.output_jacobian(p),
            "momentum": lambda p, v, mu, t, m=m: m.momentum(p, v),
            "control terms": lambda p, v, mu, t, m=m: m.control_terms(p, v[6:], mu),
            "forward dynamics": lambda p, v, mu, t, m=m: m.forward_dynamics(p, v, t),
        }
    return out


def available_backends() -> list[str]:
    """Return the fast backends that import here."""
    out = []
    for backend in BACKENDS:
        try:
            FastModel(load_robot(), backend)
        except ImportError:
            continue
        out.append(backend)
    return out


def us(seconds: float) -> str:
    """Format seconds as microseconds, right-aligned."""
    return f"{seconds * 1e6:10.1f}"


def paper_robot_table(budget: float) -> None:
    """Print per-term medians on the paper's robot and the plant step."""
    robot = load_robot()
    args = state(robot)
    table = routes(robot)
    names = list(table)
    print(f"\nPaper robot ({robot.n_dof} DOF, {robot.n_bodies} bodies): median µs per call")
    print(f"{'term':18s}" + "".join(f"{n:>14s}" for n in names)
          + "".join(f"{'x ' + n[5:]:>12s}" for n in names[1:]))
    for term in table["paper"]:
        t = [median_seconds(lambda f=table[n][term]: f(*args), budget) for n in names]
        print(f"{term:18s}" + "".join(f"{us(x):>14s}" for x in t)
              + "".join(f"{t[0] / x:12.0f}" for x in t[1:]))
    print("\nPlant step (dt = 0.01 s, 1 ms RK4 sub-steps + momentum projection), from the same "
          "state every call: median ms")
    phi, dphi, _, tau = args
    plant_robot = load_robot(masses="table3")
    for dynamics in ("paper",) + tuple(available_backends()):
        plant = Plant(plant_robot, phi, 0.1 * dphi, dynamics=dynamics)

        def step(p: Plant = plant) -> None:
            p.reset(phi, 0.1 * dphi)  # the same step every call: no drift into divergence
            p.step(tau, 0.01)
            if p.stopped:
                raise SystemExit(f"plant step diverged: {p.stopped}")

        t = median_seconds(step, budget, batches=5)
        print(f"  {dynamics:12s} {t * 1e3:9.3f}")


def plant_vs_pinocchio(budget: float) -> None:
    """
    Print one plant sub-step (RK4 + projection) against a numpy RK4 over Pinocchio's ``aba``.

    Same robot (Table 3 masses; with and without the rotors' armature), state, torque and step
    (5 ms, the scenarios' sub-step). The plant's figure is a whole ``Plant.step`` of one
    sub-step (argument checks and state copies included), from the same state every call.
    """
    print(f"\nPlant sub-step ({SUBSTEP * 1e3:g} ms) against Pinocchio {pin.__version__} in this "
          "process: median µs per call, interleaved")
    print(f"{'robot':10s}{'4 x aba':>10s}{'RK4(aba)':>10s}{'plant':>10s}{'plant/RK4(aba)':>16s}")
    for label, armature in (("bare", None), ("armature", ARMATURE)):
        t = substep_timings(load_robot(masses="table3", armature=armature), budget)
        print(f"{label:10s}{us(t['aba'])}{us(t['rk4'])}{us(t['plant'])}"
              f"{t['plant'] / t['rk4']:16.2f}")


def substep_timings(robot: RobotModel, budget: float) -> dict[str, float]:
    """Return the interleaved medians of 4 ``aba`` calls, RK4 over ``aba`` and a plant sub-step."""
    phi, dphi, _, tau = state(robot)
    dphi *= 0.1
    model = pinocchio_model(robot)
    model.armature[6:] = robot.joint_armature
    data = model.createData()
    tau_full = np.concatenate([np.zeros(6), tau])
    rk4 = make_rk4_step(lambda p, v, t: pin.aba(model, data, p, v, t))
    plant = Plant(robot, phi, dphi, substep=SUBSTEP)

    def sub_step() -> None:
        plant.phi, plant.dphi, plant.t = phi, dphi, 0.0  # the same step every call
        plant.step(tau, SUBSTEP)

    return interleaved_medians({
        "aba": lambda: [pin.aba(model, data, phi, dphi, tau_full) for _ in range(4)],
        "rk4": lambda: rk4(phi, dphi, tau_full, SUBSTEP, ()),
        "plant": sub_step}, budget)


def chain_table(budget: float) -> None:
    """Print control terms and forward dynamics on generated chains, with growth exponents."""
    print("\nGenerated chains on the paper's base: median µs per call")
    with tempfile.TemporaryDirectory() as tmp:
        robots = {n: load_chain(tmp, n) for n in CHAIN_DOFS}
    results: dict[tuple[str, str], list[float]] = {}
    for n in CHAIN_DOFS:
        robot = robots[n]
        args = state(robot)
        for name, terms in routes(robot).items():
            for term in ("control terms", "forward dynamics"):
                f = terms[term]
                results.setdefault((name, term), []).append(
                    median_seconds(lambda f=f, args=args: f(*args), budget, batches=5))
    print(f"{'route':12s} {'term':18s}" + "".join(f"{f'{n} DOF':>11s}" for n in CHAIN_DOFS)
          + f"{'exp 14-56':>11s}")
    i14, i56 = CHAIN_DOFS.index(14), CHAIN_DOFS.index(56)
    for (name, term), t in results.items():
        exponent = np.log(t[i56] / t[i14]) / np.log(56 / 14)
        print(f"{name:12s} {term:18s}" + "".join(f"{us(x):>11s}" for x in t)
              + f"{exponent:11.2f}")


def main() -> None:
    """Run the benchmark and print the tables."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--budget", type=float, default=0.5,
                        help="seconds of timing per figure (default 0.5)")
    parser.add_argument("--skip-chains", action="store_true", help="paper robot only")
    parser.add_argument("--plant-only", action="store_true",
                        help="only the plant sub-step against Pinocchio")
    args = parser.parse_args()
    print(machine())
    plant_vs_pinocchio(args.budget)
    if args.plant_only:
        return
    paper_robot_table(args.budget)
    if not args.skip_chains:
        chain_table(args.budget)


if __name__ == "__main__":
    main()
