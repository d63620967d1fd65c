"""
The main job's checks of a recorded run (``tools/main.py``): what it calls a disagreement.

The lockstep nodes equal the offline loop to ~1e-14 and the re-simulation to 0.0 Nm on one
machine; a run beside a test suite on a shared DDS domain once ended 3.4 m and 276 Nm off and
the job still exited 0. Now it exits 1 beyond 1e-9 (m, Nm). The lockstep-equals-offline and
re-simulation figures themselves are checked through the nodes by
``test/integration/test_nodes_lockstep.py`` and ``test_reference_bags_reproduced.py``.
"""

from __future__ import annotations

import math

import pytest

from spacemanip_ros.tools import main as main_job


def test_agreeing_runs_raise_nothing() -> None:
    assert main_job.disagreements("trapezoid", 3.77e-15, 0.0) == []
    assert main_job.disagreements("singularity", 1e-9, 1e-9) == []  # the bounds are inclusive


@pytest.mark.parametrize(("pose", "torque", "said"), [
    (3.36, 0.0, ["output pose differs from the offline closed loop by 3.36e+00"]),
    (0.0, 276.0, ["re-simulated torques differ from the recorded ones by 2.76e+02 Nm"]),
    (2e-9, 2e-9, ["output pose", "re-simulated torques"]),
    (math.nan, 0.0, ["output pose differs from the offline closed loop by nan"]),
])
def test_each_difference_beyond_its_bound_is_named(pose: float, torque: float,
                                                   said: list[str]) -> None:
    found = main_job.disagreements("singularity", pose, torque)
    assert len(found) == len(said)
    for line, words in zip(found, said, strict=True):
        assert line.startswith("singularity: ") and words in line, line
