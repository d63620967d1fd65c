"""
Scenario files written for a test (a support module, not a test module).

:func:`hold_scenario` writes the 10.2.1 set-up of ``config/scenarios/trapezoid.yaml`` holding
its initial output pose (or at rest, or both), for node tests that need a run longer than the
trapezoid or a base at rest.
"""

from __future__ import annotations

import os

import yaml
from support_paths import ROOT


def hold_scenario(folder: str, duration: float, spin: bool, hold: bool = True) -> str:
    """
    Write the 10.2.1 set-up holding its initial output pose.

    ``spin=False`` starts at rest, ``hold=False`` keeps the trapezoid (then holds its end
    pose). With the base spinning (mu != 0) no inertial pose can be held for ever: the arm winds up
    within seconds (even the trapezoid ends out of reach by 6 s), so the goal test starts at
    rest.
    """
    with open(os.path.join(ROOT, "config", "scenarios", "trapezoid.yaml"), encoding="utf-8") as f:
        doc = yaml.safe_load(f)
    doc.update(name="hold" if hold else "trapezoid_at_rest", duration=duration)
    if hold:
        doc["trajectory"] = {"type": "hold"}
    if not spin:
        doc["initial_state"]["base_rotation_rate"] = [0.0, 0.0, 0.0]
    path = os.path.join(folder, f"{doc['name']}.yaml")
    with open(path, "w", encoding="utf-8") as f:
        yaml.safe_dump(doc, f)
    return path
