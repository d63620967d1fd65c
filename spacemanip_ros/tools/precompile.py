"""
Compile the numba kernels ahead of time, into numba's on-disk cache next to the sources.

``python -m spacemanip_ros.tools.precompile`` runs a few closed-loop steps of the ``trapezoid``
scenario (plant, controller, control law: every kernel with the argument types the nodes use),
so a later process — a node, ``run_scenario``, a test — loads the kernels from the cache in well
under a second instead of compiling them for 20–60 s. ``colcon build`` (setup.py's install
command) and ``scripts/setup_venv.sh`` run it; without numba it does nothing (the nodes then run
the numpy backend). The cache is valid while the source files keep their size and modification
time, for this CPU and numba version; a stale cache is recompiled on first use.
"""

from __future__ import annotations

import argparse
import importlib.util
import time
import warnings

from ..core.closed_loop import run_closed_loop
from ..core.kinematics import forward_kinematics
from ..core.plant import Plant
from ..core.scenario import load_scenario

#: Closed-loop steps run: the first compiles (or loads) every kernel, the rest reuse them.
STEPS = 3


def precompile(scenario: str = "trapezoid") -> float:
    """Run :data:`STEPS` closed-loop steps of ``scenario``; return the wall seconds taken."""
    t0 = time.monotonic()
    scen = load_scenario(scenario)
    traj = scen.make_trajectory(forward_kinematics(scen.controller_robot(), scen.phi0))
    for safety in ("on", "off"):  # the safe law and the paper's law have their own kernels
        plant = Plant(scen.plant_robot(), scen.phi0, scen.dphi0, scen.substep)
        run_closed_loop(plant, scen.make_controller(safety=safety), traj, scen.dt, STEPS,
                        scen.name)
    return time.monotonic() - t0


def main(argv: list[str] | None = None) -> int:
    """Compile (or load) the kernels and print what was done."""
    ap = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    ap.add_argument("--scenario", default="trapezoid", help="scenario whose models are used")
    args = ap.parse_args(argv)
    if importlib.util.find_spec("numba") is None:
        print("precompile: numba is not installed: the numpy backend needs no compilation")
        return 0
    from numba.core.errors import NumbaPerformanceWarning

    warnings.simplefilter("ignore", NumbaPerformanceWarning)  # advice for kernel authors
    print(f"precompile: numba kernels compiled (or loaded from the cache) in "
          f"{precompile(args.scenario):.1f} s", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
