"""
Re-simulate a recorded run: a fresh controller on the bag's recorded inputs, torques compared.

A regression check for controller changes: the joint states, odometry and references of a bag
are fed, stamp by stamp in time order, through the same message parsing as the controller node
(:mod:`spacemanip_ros.nodes.convert`) into a new :class:`~spacemanip_ros.WorkspaceController`
built from a scenario; each torque is compared with the command the bag recorded for that
stamp. ``python -m spacemanip_ros.tools.resimulate BAGDIR --scenario trapezoid`` prints the
largest difference and exits non-zero above ``--tolerance``.
"""

from __future__ import annotations

import argparse
import os
from dataclasses import dataclass

import numpy as np

from ..bag.errors import BagError
from ..bag.reader import read_bag
from ..core.base_state import base_coordinates_from_pose, base_rates_from_body_twist
from ..core.control import WorkspaceController
from ..core.scenario import load_scenario
from ..nodes.convert import (
    parse_command,
    parse_joint_state,
    parse_odom,
    parse_reference,
    time_to_ns,
)

INPUTS = ("/joint_states", "/base/odom", "/ee/reference")
COMMANDS = "/effort_controller/commands"


@dataclass
class Resimulation:
    """Torques of the bag and of the fresh controller at every re-simulated stamp."""

    stamps_ns: np.ndarray  # (K,)
    recorded: np.ndarray  # (K, n_arm)
    recomputed: np.ndarray  # (K, n_arm)

    @property
    def max_difference(self) -> float:
        """Largest absolute torque difference (Nm)."""
        return float(np.abs(self.recorded - self.recomputed).max()) if len(self.stamps_ns) \
            else float("nan")


def _by_stamp(messages: list) -> dict:
    out: dict = {}
    for msg in messages:
        out.setdefault(time_to_ns(msg.header.stamp), msg)
    return out


def resimulate(bag_dir: str | os.PathLike, controller: WorkspaceController) -> Resimulation:
    """
    Run ``controller`` on the bag's inputs and pair its torques with the recorded commands.

    :raises BagError: If a topic is missing or no stamp has all inputs and a command.
    """
    bag = read_bag(bag_dir, topics=INPUTS + (COMMANDS,), keep_messages=True)
    for topic in INPUTS + (COMMANDS,):
        if topic not in bag or len(bag[topic]) == 0:
            raise BagError(str(bag_dir), topic, "no messages recorded")
    robot = controller.robot
    index = {n: i for i, n in enumerate(robot.arm_joint_names)}
    js, od, rf = (_by_stamp(bag[t].messages) for t in INPUTS)
    cmd: dict = {}
    for msg in bag[COMMANDS].messages:
        tau, stamp = parse_command(msg, robot.n_arm, COMMANDS)
        if stamp is not None:
            cmd.setdefault(stamp, tau)
    stamps = sorted(set(js) & set(od) & set(rf) & set(cmd))
    if not stamps:
        raise BagError(str(bag_dir), COMMANDS, "no stamp has a state, a reference and a command")
    recorded, recomputed = [], []
    theta = None
    for s in stamps:
        q, dq = parse_joint_state(js[s], index, INPUTS[0])
        g_s0, V_b = parse_odom(od[s], INPUTS[1])
        theta = base_coordinates_from_pose(robot, g_s0, theta_hint=theta)
        dtheta = base_rates_from_body_twist(robot, theta, V_b)
        tau, _ = controller.step(np.concatenate([theta, q]), np.concatenate([dtheta, dq]),
                                 parse_reference(rf[s], INPUTS[2]))
        recorded.append(cmd[s])
        recomputed.append(tau)
    return Resimulation(np.array(stamps, dtype=np.int64), np.array(recorded),
                        np.array(recomputed))


def main(argv: list[str] | None = None) -> int:
    """Command line: print the largest torque difference; exit 1 above the tolerance."""
    ap = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    ap.add_argument("bag", help="bag directory")
    ap.add_argument("--scenario", default="trapezoid",
                    help="scenario (name or path) whose controller re-runs the inputs")
    ap.add_argument("--tolerance", type=float, default=1e-9, help="largest accepted |dtau| (Nm)")
    args = ap.parse_args(argv)
    res = resimulate(args.bag, load_scenario(args.scenario).make_controller())
    diff = res.max_difference
    print(f"{len(res.stamps_ns)} steps re-simulated; largest torque difference {diff:.3e} Nm "
          f"(tolerance {args.tolerance:g})")
    return 0 if diff <= args.tolerance else 1


if __name__ == "__main__":
    raise SystemExit(main())
