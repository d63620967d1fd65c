"""
The reference bags of 10.2.1 and ``singularity_return`` reproduced by a fresh run over DDS.

``run_scenario`` runs the three nodes (each its own process, lockstep, recorded): its bag equals
the reference bag in ``bags/`` (and the offline closed loop) to 1e-9. Reading and re-simulating
the reference bags without DDS: ``test/unit/bag/test_reference_bags.py``.
"""

from __future__ import annotations

import os
import subprocess

import numpy as np
import pytest
from support_nodes import PY, ROOT, dds_env, log_dir

import spacemanip_ros as sm
from spacemanip_ros.tools.bag_run import run_from_bag

BAGS = os.path.join(ROOT, "bags")


def _fresh_run(scenario: str, domain_id: int):
    out = os.path.join(log_dir(f"reference_bag_{scenario}"), "run")
    proc = subprocess.run([PY, "-m", "spacemanip_ros.tools.run_scenario", scenario,
                           "--output", out], cwd=ROOT, env=dds_env(domain_id),
                          capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    return run_from_bag(os.path.join(out, "bag"), "fresh")


@pytest.mark.dds
def test_fresh_lockstep_run_matches_the_reference_bag(domain: int):
    fresh = _fresh_run("trapezoid", domain)
    ref = run_from_bag(os.path.join(BAGS, "trapezoid"), "reference")
    assert len(fresh.t) == len(ref.t) == sm.load_scenario("trapezoid").n_steps
    assert np.abs(fresh.tau - ref.tau).max() < 1e-9
    assert np.abs(fresh.ee_pose - ref.ee_pose).max() < 1e-9
    for f in ("manipulability", "lyapunov", "psi"):
        assert np.abs(fresh.telemetry[f] - ref.telemetry[f]).max() < 1e-9


@pytest.mark.dds
def test_singularity_return_through_the_nodes_equals_the_offline_run(domain: int):
    """Out of reach and back through the three nodes over DDS, safe law, = offline."""
    fresh = _fresh_run("singularity_return", domain)
    offline = sm.run_scenario(sm.load_scenario("singularity_return"))
    assert len(fresh.t) == len(offline.t) == 800 and offline.stopped == ""
    assert np.abs(fresh.tau - offline.tau).max() < 1e-9
    assert np.abs(fresh.ee_pose - offline.ee_pose).max() < 1e-9
    for f in ("damping", "sigma_min", "self_motion_speed", "integral_frozen", "error_clamped",
              "out_of_reach"):
        assert np.abs(fresh.telemetry[f] - offline.telemetry[f]).max() < 1e-9, f
    assert fresh.telemetry["out_of_reach"].any()  # the guards did act in the node run
