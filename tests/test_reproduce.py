"""``flexarm reproduce --quick``: every artefact is produced and the key numbers sit where
docs/paper_reproduction.md says."""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pytest

from flexarm_env.analysis.paper_figures import PALETTE
from flexarm_env.analysis.spectra import match_mode, prominent_peaks
from flexarm_env.cli import main
from flexarm_env.config import load_config
from flexarm_env.dynamics.decoupled import DecoupledModel

CONFIGS = Path(__file__).resolve().parents[1] / "configs"

ARTEFACTS = (
    "report.json", "table4.md", "fig19_joint_angles.png", "fig20_21_tip_y.png",
    "fig3_5_deflections.png", "fig3_5_energy.png", "fig7_tip_velocity.png",
    "fig8_13_tip_velocities.png", "fig14_ob.png", "fig15_tip_path.png",
    "fig14_18_consistent.png", "fig15_consistent_path.png",
    "fig16_18_fft_full_paper.png", "fig16_18_fft_full_horizontal.png", "fig16_18_peaks.md",
)
DOCS = Path(__file__).resolve().parents[1] / "docs"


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


def _peaks(entry):
    return [(p["hz"], round(p["mode"]["mode_hz"], 1), p["mode"]["kind"]) for p in entry["peaks"]]


def test_full_fe_spectra(report) -> None:
    """Fig. 16-18 on the full FE model: the paper's window (100 samples at 1 kHz) is the same in
    --quick and in the full run, so its peaks are the ones docs/paper_reproduction.md quotes."""
    _, rep = report
    sp = rep["fig16_18"]
    paper, horiz = sp["paper"], sp["horizontal"]
    for case in (paper, horiz):
        assert case["nq"] == 52 and case["method"] == "DOP853"
        assert case["energy_balance"]["relative"] < 1e-8
        assert case["spectra"]["paper_100"]["X"]["samples"] == 100
        assert case["spectra"]["paper_100"]["X"]["bin_hz"] == pytest.approx(10.0)
    # The paper's loading is planar: only in-plane modes, tip Z exactly zero.
    assert paper["planar"] and paper["excited_kinds"] == ["inplane"]
    assert paper["spectra"]["paper_100"]["Z"]["peaks"] == []
    assert _peaks(paper["spectra"]["paper_100"]["Y"]) == [
        (10.0, 13.5, "inplane"), (210.0, 219.8, "inplane"), (250.0, 257.0, "inplane"),
        (350.0, 357.9, "inplane"), (430.0, 397.7, "inplane")]
    x = {p["hz"]: p["mode"] for p in paper["spectra"]["paper_100"]["X"]["peaks"]}
    assert sorted(x) == [10.0, 100.0, 150.0, 250.0, 470.0]
    assert x[470.0]["aliased"] and x[470.0]["mode_hz"] == pytest.approx(524.2, abs=0.05)
    # Out-of-plane modes of the paper's Table 4 (39.6, 60.46 Hz), gravity in plane.
    out = [m["hz"] for m in paper["modes"] if m["kind"] == "outplane"]
    assert min(abs(f - 39.59) for f in out) < 0.01 and min(abs(f - 60.46) for f in out) < 0.01
    # Out-of-plane load: Z rings in the out-of-plane modes.
    assert not horiz["planar"]
    assert _peaks(horiz["spectra"]["paper_100"]["Z"]) == [
        (40.0, 39.4, "outplane"), (240.0, 244.5, "outplane"), (300.0, 294.4, "outplane"),
        (360.0, 357.9, "inplane"), (440.0, 448.1, "outplane")]
    z = {m["paper_hz"]: m for m in horiz["paper_peaks"]["paper_100"]["Z"]}
    assert z[35.0]["found"] and z[350.0]["found"] and not z[56.0]["found"]
    y300 = paper["paper_peaks"]["paper_100"]["Y"][2]
    assert y300["paper_hz"] == 300.0 and not y300["found"]


def test_consistent_arm(report) -> None:
    """Fig. 14-18 on paper_table3_consistent.yaml beside paper_table3.yaml."""
    _, rep = report
    c = rep["consistent"]
    modes = c["modes_pinned"]
    # Same in-plane EI, 2.9 times lighter: in-plane modes up by sqrt(7850 / 2700).
    ratio = modes["consistent"]["inplane"][0] / modes["paper"]["inplane"][0]
    assert ratio == pytest.approx((7850 / 2700) ** 0.5, rel=0.01)
    assert modes["paper"]["outplane"][0] == pytest.approx(2.07, abs=0.01)
    assert modes["consistent"]["outplane"][0] == pytest.approx(45.8, abs=0.1)
    runs = c["runs"]
    for arm in ("paper", "consistent"):
        planar = runs[f"{arm}, paper's loading"]
        assert planar["tip_z_range_m"] < 1e-9 and planar["z_from_twist_share"] is None
    hp, hc = runs["paper, horizontal arm"], runs["consistent, horizontal arm"]
    assert hp["tip_z0_m"] < -0.09 and -1e-3 < hc["tip_z0_m"] < 0
    assert hc["ob_error_peak_m"] < 0.1 * hp["ob_error_peak_m"]
    # The torsion effect (link 1's twist makes a larger share of the consistent arm's
    # out-of-plane motion) needs the full run's 1 s to build up as theta2 drifts: with the
    # geometric stiffening the 0.15 s preview gives 31 % against 40 %, the full run 78 %
    # against 14 % (test_full_run_matches_the_report checks it there).
    assert hc["z_from_twist_share"] > 0 and hp["z_from_twist_share"] > 0
    assert hc["twist1_range_rad"] > 1e-6 and hc["tip_z_range_m"] > 1e-8
    assert c["spectra_z_horizontal"]["consistent"]["Z"]["peaks"]


def test_spectrum_helpers() -> None:
    dt = 1e-3
    t = np.arange(1000) * dt
    from flexarm_env.analysis.fft import amplitude_spectrum

    f, a = amplitude_spectrum(np.sin(2 * np.pi * 50 * t) + 0.01 * np.sin(2 * np.pi * 700 * t),
                              dt, window="hann")
    assert [round(p[0]) for p in prominent_peaks(f, a)] == [50, 300]
    modes, kinds = [50.0, 280.0, 700.0], ["inplane", "outplane", "inplane"]
    m = match_mode(300.0, modes, kinds, 500.0, ("inplane",), bin_hz=1.0)
    assert m["aliased"] and m["mode_hz"] == 700.0 and m["image_hz"] == pytest.approx(300.0)
    m = match_mode(300.0, modes, kinds, 500.0, ("inplane", "outplane"), bin_hz=25.0)
    assert not m["aliased"] and m["mode_hz"] == 280.0


def test_committed_figures_small() -> None:
    """The report shows every reproduction figure in docs/figures (fig*.png), each a palette
    PNG under 150 KB."""
    from PIL import Image

    doc = (DOCS / "paper_reproduction.md").read_text()
    shown = sorted(set(re.findall(r"\(figures/([\w.]+\.png)\)", doc)))
    assert shown == sorted(p.name for p in (DOCS / "figures").glob("fig*.png"))
    for name in shown:
        path = DOCS / "figures" / name
        assert path.stat().st_size < 150_000, name
        with Image.open(path) as image:
            assert image.mode == "P" and len(image.getcolors()) <= PALETTE, name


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


def _e(x: float) -> str:
    """``7.5e-7``: one decimal, exponent without a leading zero (as the report writes it)."""
    return f"{x:.1e}".replace("e-0", "e-").replace("e+0", "e+")


def _doc_numbers(rep):
    """(text the report must contain, what it is) for the numbers docs/paper_reproduction.md
    quotes from a full run."""
    sp = rep["fig16_18"]
    c = rep["consistent"]
    runs = c["runs"]
    hp, hc = runs["paper, horizontal arm"], runs["consistent, horizontal arm"]
    pc = runs["consistent, paper's loading"]
    m = c["modes_pinned"]
    paper_theta = sp["paper"]["theta_range_rad"]
    return [
        (_e(sp["paper"]["energy_balance"]["relative"]), "full-FE balance, paper"),
        (_e(sp["horizontal"]["energy_balance"]["relative"]), "full-FE balance, horiz"),
        (f"theta1 reaches {paper_theta[0][0]:.2f} rad", "paper case theta1"),
        (f"from {paper_theta[1][0]:.2f} to {paper_theta[1][1]:.2f} rad", "theta2 swing"),
        (", ".join(f"{f:.1f}" for f in m["paper"]["inplane"]), "paper in-plane modes"),
        (", ".join(f"{f:.1f}" for f in m["consistent"]["inplane"]), "consistent in-plane"),
        (f"{m['consistent']['outplane'][0]:.1f}, {m['consistent']['outplane'][1]:.0f}, "
         f"{m['consistent']['outplane'][2]:.0f}", "consistent out-of-plane modes"),
        (f"{m['consistent']['torsion'][0]:.1f}, {m['consistent']['torsion'][1]:.0f}, "
         f"{m['consistent']['torsion'][2]:.0f}", "consistent torsion modes"),
        (f"| {1e3 * runs['paper, paper' + chr(39) + 's loading']['ob_error_peak_m']:.1f} mm | "
         f"{1e3 * pc['ob_error_peak_m']:.1f} mm |", "OB error, paper's loading"),
        (f"{_e(pc['tip_z_range_m'])} m / {_e(pc['twist1_range_rad'])} rad", "planar residue"),
        (f"| {-1e3 * hp['tip_z0_m']:.1f} mm | {-1e3 * hc['tip_z0_m']:.3f} mm |", "sag"),
        (f"| {1e3 * hp['ob_error_peak_m']:.2f} mm | {1e3 * hc['ob_error_peak_m']:.3f} mm |",
         "OB error, horizontal"),
        (f"| {hp['theta2_range_rad']:.3f} rad | {hc['theta2_range_rad']:.3f} rad |", "theta2"),
        (f"| {1e3 * hp['twist1_range_rad']:.3f} mrad | {1e3 * hc['twist1_range_rad']:.3f} mrad |",
         "twist range"),
        (f"| {1e6 * hp['tip_z_range_m']:.1f} um | {1e6 * hc['tip_z_range_m']:.1f} um |",
         "out-of-plane range"),
        (f"| {100 * hp['z_from_twist_share']:.0f} % ({hp['z_twist_correlation']:.2f}) | "
         f"{100 * hc['z_from_twist_share']:.0f} % ({hc['z_twist_correlation']:.2f}) |",
         "twist share"),
        (f"theta2 drifts from 0 to {hc['theta2_start_end_rad'][1]:.3f} rad", "theta2 drift"),
        (_e(hc["energy_balance_relative"]), "consistent horizontal balance"),
    ]


@pytest.mark.slow
def test_full_run_matches_the_report(tmp_path) -> None:
    """The full ``flexarm reproduce`` (about 20 minutes on a loaded 2-core machine): the
    numbers and the Fig. 16-18 peak
    table that docs/paper_reproduction.md quotes are the ones it prints."""
    out = tmp_path / "full"
    assert main(["reproduce", "--out", str(out), "--quiet"]) == 0
    rep = json.loads((out / "report.json").read_text())
    runs = rep["consistent"]["runs"]
    hp, hc = runs["paper, horizontal arm"], runs["consistent, horizontal arm"]
    assert hc["z_from_twist_share"] > 2 * hp["z_from_twist_share"]  # the torsion effect
    doc = (DOCS / "paper_reproduction.md").read_text()
    for text, what in _doc_numbers(rep):
        assert text in doc, f"{what}: {text!r} not in the report"
    rows = [line for line in (out / "fig16_18_peaks.md").read_text().splitlines()
            if re.match(r"\| [XYZ] \| ", line)]
    assert len(rows) == 8
    for row in rows:
        assert row in doc, row
