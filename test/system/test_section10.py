"""Section 10 of the paper, offline: 10.2.1 (mu != 0, uncertain masses), 10.2.2 (singularity)."""

import re
from pathlib import Path

import numpy as np
import pytest
from support_paths import DATA

import spacemanip_ros as sm
from spacemanip_ros.tools.report import singularity_rows, trapezoid_rows
from spacemanip_ros.tools.run_data import RunData

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def trapezoid():
    return sm.run_scenario(sm.load_scenario("trapezoid"))


@pytest.fixture(scope="module")
def singularity():
    return sm.run_scenario(sm.load_scenario("singularity"), safety="off")  # the paper's law


def test_10_2_1_converges_with_nonzero_momentum_and_wrong_masses(trapezoid):
    r = trapezoid
    assert r.stopped == "" and len(r.t) == sm.load_scenario("trapezoid").n_steps
    assert np.abs(r.mu_true[0]).max() > 1.0  # non-zero momentum (base spin)
    assert np.abs(r.mu_true - r.mu_true[0]).max() < 1e-12 * np.abs(r.mu_true).max()
    assert np.abs(r.mu_estimate - r.mu_true).max() > 1e-3  # Table 2 model, Table 3 plant
    pe = np.linalg.norm(r.ee_pose[:, :3, 3] - r.ref_pose[:, :3, 3], axis=1)
    assert pe[-1] < 1e-4 and r.telemetry["rotation_error"][-1] < 1e-3
    assert np.all(np.diff(r.telemetry["damping"]) == 0.0)  # well away from singularities


def test_10_2_1_numbers_are_of_the_papers_order(trapezoid):
    run = RunData.from_result(trapezoid, sm.load_robot().arm_joint_names)
    ve, pe = run.velocity_error, run.position_error
    assert np.isclose(ve[0, 4], -0.1, atol=0.005) and np.isclose(ve[0, 5], 0.17, atol=0.005)
    assert 0.5 < 100 * np.abs(pe[:, 0]).max() < 5.0  # paper: 1.66 cm
    assert 0.001 < np.abs(run.rotation_error[:, 2]).max() < 0.02  # paper: 0.0038 rad
    tau_max = np.abs(run.tau).max(axis=0)
    assert tau_max.argmax() == 0  # T7 the largest (paper)
    assert tau_max[3] < 1.5  # elbow within 1.5 Nm (paper)


#: Section 10.2's results text, quoted from the paper (header: where from).
EXCERPT = Path(DATA) / "paper_section10_2.txt"
#: The full paper, where it lies beside the repository (the project's shared seed folder).
PAPER = next((p for d in Path(__file__).resolve().parents
              for p in sorted((d / "shared" / "seed").glob("*.txt"))), None)


def _numbers(text: str) -> set[str]:
    """Unsigned decimal numbers of a text, figure references and formulas removed."""
    text = re.sub(r"\$[^$]*\$", " ", text)
    text = re.sub(r"\b(?:Figs?\.|Figures?)\s*\d+[a-d]?(?:\s*and\s*\d*[a-d])?", " ", text)
    return set(re.findall(r"\d+(?:\.\d+)?", text))


def _section(name: str) -> str:
    """Return the quoted results text of section ``name`` ("10.2.1" or "10.2.2")."""
    text = EXCERPT.read_text(encoding="utf-8")
    return text.split(f"[{name}]\n", 1)[1].split("\n[", 1)[0]


@pytest.mark.skipif(PAPER is None, reason="the full paper is not beside this repository")
def test_the_excerpt_is_quoted_verbatim():
    paper = PAPER.read_text(encoding="utf-8")
    lines = [x for name in ("10.2.1", "10.2.2") for x in _section(name).splitlines() if x]
    assert len(lines) >= 6 and all(x in paper for x in lines)


def test_10_2_1_table_holds_every_number_the_paper_states_and_no_other(trapezoid):
    """The report's rows are derived from the paper, in both directions.

    Each number of its 'paper' column is in 10.2.1's results text, and each number of that text
    is in a row (quantity, paper or note).
    """
    results = _numbers(_section("10.2.1"))
    rows = trapezoid_rows(RunData.from_result(trapezoid, sm.load_robot().arm_joint_names))
    stated = set().union(*(_numbers(r.paper) for r in rows))
    assert stated <= results, stated - results
    assert results <= set().union(*(_numbers(f"{r.quantity} {r.paper} {r.note}")
                                    for r in rows)), results


def test_10_2_2_damping_limits_torques_near_the_singularity(singularity):
    r = singularity
    w, lam = r.telemetry["manipulability"], r.telemetry["damping"]
    k = int(w.argmin())
    assert w[0] > 10 ** 0.5 > w.min()
    assert 0.3 < w[k] < 0.8 and 1.4 < r.t[k] < 1.8  # paper: 0.5 at 1.7 s
    assert 120.0 < lam.max() < 170.0  # paper: 142
    assert np.abs(r.tau_demand[k, :4]).max() < 10.0  # paper: within 10 Nm
    rows = singularity_rows(RunData.from_result(r))
    assert rows[1].ours.startswith(f"{w[k]:.3g}")
    stated = set().union(*(_numbers(row.paper) for row in rows))  # all stated in 10.2.2
    assert stated <= _numbers(_section("10.2.2")), stated - _numbers(_section("10.2.2"))


def test_10_2_2_plain_pseudo_inverse_demands_far_larger_torques(singularity):
    pinv = sm.run_scenario(sm.load_scenario("singularity"), lambda0=0.0, safety="off")
    k_sr = int(singularity.telemetry["manipulability"].argmin())
    sr_peak = np.abs(singularity.tau_demand[:k_sr + 1]).max()
    assert np.all(pinv.telemetry["damping"] == 0.0)
    assert np.abs(pinv.tau_demand).max() > 5.0 * sr_peak
    assert pinv.stopped  # the undamped arm trips its joint-speed limit
