"""``flexarm reproduce --quick``: every artefact is produced and the key numbers sit where
docs/paper_reproduction.md says."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from flexarm_env.cli import main
from flexarm_env.config import load_config
from flexarm_env.dynamics.decoupled import DecoupledModel

CONFIGS = Path(__file__).resolve().parents[1] / "configs"

ARTEFACTS = (
    "report.json", "table4.md", "fig19_joint_angles.png", "fig20_21_tip_y.png",
    "fig3_5_deflections.png", "fig3_5_energy.png", "fig7_tip_velocity.png",
    "fig8_13_tip_velocities.png", "fig14_ob.png", "fig15_tip_path.png",
    "fig16_18_fft_inplane_gravity_100.png", "fig16_18_fft_inplane_gravity_full.png",
    "fig16_18_fft_horizontal_100.png", "fig16_18_fft_horizontal_full.png",
)


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    out = tmp_path_factory.mktemp("rep") / "out"
    assert main(["reproduce", "--quick", "--out", str(out), "--quiet"]) == 0
    return out, json.loads((out / "report.json").read_text())


def test_every_artefact(report) -> None:
    out, rep = report
    for name in ARTEFACTS:
        assert (out / name).is_file(), name
    assert set(rep["files"]) | {"report.json"} == set(ARTEFACTS)


def test_table4_and_table5_numbers(report) -> None:
    _, rep = report
    t4 = rep["table4"]
    # Equal bending pairs (EIy = EIz), in-plane members equal to the paper's 2.1 and 7.1 Hz.
    f1 = t4["1_per_link"]["hz"]
    assert f1[0] == pytest.approx(f1[1], rel=1e-9) and f1[0] == pytest.approx(2.08, abs=0.01)
    assert f1[2] == pytest.approx(7.06, abs=0.01)
    assert t4["5_per_link"]["hz"][0] == pytest.approx(2.07, abs=0.01)
    t5 = rep["table5"]
    assert t5["locked_lowest_hz"][0] == pytest.approx(1.98, rel=0.01)
    assert t5["locked_lowest_hz"][1] == pytest.approx(12.4, rel=0.01)
    # After the torque ends the joints are free: the arm rings at its free-joint frequency
    # (about 27 Hz), not at the locked 2 Hz (the paper's claim).
    assert 15.0 < t5["ringing_after_torque_hz"] < 40.0
    assert t5["energy_balance"]["relative"] < 1e-6


def test_coupled_runs_past_the_papers_failure(report) -> None:
    _, rep = report
    f = rep["fig3_5"]
    assert f["completed"] and f["duration_s"] > max(f["paper_failure_times_s"])
    assert f["energy_balance"]["relative"] < 1e-6


def test_plane_and_out_of_plane(report) -> None:
    _, rep = report
    ob = rep["fig14_15"]
    planar = ob["bending-torsion, gravity in plane (paper)"]
    assert planar["tip_z_peak_m"] < 1e-12 and planar["twist1_peak_rad"] < 1e-12
    assert ob["bending only (plane element)"]["tip_z_peak_m"] == 0.0
    horiz = ob["bending-torsion, horizontal arm, gravity -Z, from static sag"]
    assert horiz["twist1_range_rad"] > 1e-6 and horiz["tip_z_range_m"] > 1e-8
    # The decoupled model's eq. 14 torque twists link 1 although every load is in plane.
    vel = rep["fig7_13"]["table3"]
    assert vel["coupled_peak"]["tipB_wx"] < 1e-10 < vel["decoupled_peak"]["tipB_wx"]


def test_decoupled_model_plane_case_is_planar() -> None:
    cfg = load_config(CONFIGS / "paper_table5.yaml")
    run = DecoupledModel(cfg, elements_per_link=1).simulate(0.05)
    assert np.all(run.tip[:, 2] == 0.0)
    assert np.abs(run.tip - run.tip_rigid).max() > 0
    with pytest.raises(ValueError, match="duration"):
        DecoupledModel(cfg, elements_per_link=1).simulate(0.0)


def test_refuses_non_empty_out(tmp_path, capsys) -> None:
    (tmp_path / "x").write_text("keep")
    assert main(["reproduce", "--quick", "--out", str(tmp_path), "--quiet"]) == 2
    assert "not empty" in capsys.readouterr().err
