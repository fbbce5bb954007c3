"""``flexarm simulate`` end to end on a short run, and its one-line errors (exit status 2)."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
import pytest

from flexarm_env.analysis.run import read_csv
from flexarm_env.cli import main

CONFIGS = Path(__file__).resolve().parents[1] / "configs"
TABLE5 = str(CONFIGS / "paper_table5.yaml")

REQUIRED = (
    "t theta1 theta2 dtheta1 dtheta2 tipB_x tipB_y tipB_z tipB_rigid_x tipB_rigid_y "
    "tipB_rigid_z ob_flex ob_rigid defl1_inplane defl1_outplane twist1 defl2_inplane "
    "defl2_outplane twist2 energy_kinetic energy_potential work_input work_damping "
    "tau1 tau2 tipB_vx tipB_vy tipB_vz"
).split()
PLOTS = ("joint_angles.png", "tip_deflections.png", "tip_velocity.png", "ob.png",
         "tip_path_3d.png", "tip_vibration_fft.png", "energy.png")


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    """Table 5 (plane element), 1 element a link, reduced, 0.1 s."""
    out = tmp_path_factory.mktemp("sim") / "out"
    status = main(["simulate", TABLE5, "--duration", "0.1", "--elements", "1",
                   "--modes", "reduced", "--out", str(out), "--quiet"])
    assert status == 0
    return out


def test_files_written(run_dir) -> None:
    names = {p.name for p in run_dir.iterdir()}
    assert {"timeseries.csv", "summary.json", *PLOTS} <= names
    for name in PLOTS:
        assert (run_dir / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_timeseries(run_dir) -> None:
    with open(run_dir / "timeseries.csv", newline="") as stream:
        header = next(csv.reader(stream))
    assert set(REQUIRED) <= set(header)
    tab = read_csv(run_dir / "timeseries.csv")
    assert len(tab) == 101
    np.testing.assert_allclose(tab["t"], np.linspace(0.0, 0.1, 101), atol=1e-15)
    assert tab["theta2"][0] == pytest.approx(np.radians(5.0), rel=1e-14)
    tip = tab.stack("tipB_x", "tipB_y", "tipB_z")
    np.testing.assert_allclose(tab["ob_flex"], np.linalg.norm(tip, axis=1), rtol=1e-13)
    rigid = tab.stack("tipB_rigid_x", "tipB_rigid_y", "tipB_rigid_z")
    np.testing.assert_allclose(tab["ob_rigid"], np.linalg.norm(rigid, axis=1), rtol=1e-13)
    # The plane element: exactly planar, no out-of-plane deflection or twist.
    for name in ("tipB_z", "tipB_rigid_z", "tipB_vz", "defl1_outplane", "defl2_outplane",
                 "twist1", "twist2"):
        assert np.all(tab[name] == 0.0), name
    # The half-sine torque of Table 5 and no damping.
    np.testing.assert_allclose(tab["tau1"], 2.0 * np.sin(np.pi * tab["t"]), atol=1e-12)
    assert np.all(tab["work_damping"] == 0.0)
    assert np.all(tab["defl1_inplane"][1:] != 0.0)
    total = tab["energy_kinetic"] + tab["energy_potential"]
    err = total - total[0] - tab["work_input"] + tab["work_damping"]
    assert np.max(np.abs(err)) < 1e-8 * np.max(tab["work_input"])


def test_summary(run_dir) -> None:
    s = json.loads((run_dir / "summary.json").read_text())
    assert {"settings", "resolved_config", "wall_time_s", "final", "peak_abs", "energy_balance",
            "modal_frequencies"} <= set(s)
    assert s["settings"]["method"] == "RK45" and s["settings"]["elements_per_link"] == 1
    assert s["settings"]["duration_s"] == 0.1 and s["settings"]["element"] == "plane"
    assert s["resolved_config"]["discretization"]["elements_per_link"] == 1
    assert s["resolved_config"]["discretization"]["modes"]["inplane"] == 2
    assert s["final"]["t"] == pytest.approx(0.1)
    assert len(s["final"]["theta"]) == 2 and s["wall_time_s"] > 0
    assert s["peak_abs"]["defl1_inplane"] > 0 and s["peak_abs"]["tipB_z"] == 0.0
    assert s["energy_balance"]["relative"] < 1e-8
    f = s["modal_frequencies"]["linearized_joints_free_hz"]
    assert f == sorted(f) and len(f) == 4  # 2 modes a link
    # Joints free = the pinned FE arm (1 element a link, reduced to all its bending modes).
    assert f == pytest.approx(s["modal_frequencies"]["fe_pinned_hz"][:4], rel=1e-8)
    assert set(s["plots"]) == set(PLOTS)


def test_refuses_existing_output_and_force_overwrites(run_dir, capsys) -> None:
    before = (run_dir / "summary.json").read_bytes()
    status = main(["simulate", TABLE5, "--duration", "0.01", "--elements", "1",
                   "--modes", "reduced", "--out", str(run_dir), "--quiet"])
    err = capsys.readouterr().err
    assert status == 2 and err.count("\n") == 1 and "not empty" in err and "--force" in err
    assert (run_dir / "summary.json").read_bytes() == before


@pytest.mark.parametrize("method", ["rk4", "rk8"])
def test_force_and_no_plots(tmp_path, capsys, method) -> None:
    out = tmp_path / "o"
    out.mkdir()
    (out / "keep.txt").write_text("x")
    assert main(["simulate", TABLE5, "--duration", "0.005", "--elements", "1", "--modes",
                 "reduced", "--out", str(out), "--force", "--no-plots",
                 "--method", method]) == 0
    stdout = capsys.readouterr().out
    assert "energy balance error" in stdout and method in stdout
    assert sorted(p.name for p in out.iterdir()) == ["keep.txt", "summary.json",
                                                     "timeseries.csv"]
    s = json.loads((out / "summary.json").read_text())
    assert s["settings"]["method"] == method and s["settings"]["integrator"]["substeps"] >= 1


def test_full_model_defaults_to_rk8_and_takes_substeps(tmp_path, capsys) -> None:
    """The Table 5 config (full FE model, undamped): auto is the compiled RK8; --substeps sets
    its steps an output interval."""
    for extra, method, substeps in (([], "rk8", 7), (["--method", "rk4", "--substeps", "9"],
                                                     "rk4", 9)):
        out = tmp_path / method
        assert main(["simulate", TABLE5, "--duration", "0.005", "--out", str(out),
                     "--no-plots", *extra]) == 0
        assert f"{method} ({substeps} steps a 0.001 s sample)" in capsys.readouterr().out
        s = json.loads((out / "summary.json").read_text())
        assert s["settings"]["method"] == method
        assert s["settings"]["integrator"]["substeps"] == substeps
        assert s["settings"]["rtol"] is None


@pytest.mark.parametrize(
    ("argv", "needle"),
    [
        (["missing.yaml"], "no such file: missing.yaml"),
        ([TABLE5, "--duration", "0"], "--duration must be a positive number"),
        ([TABLE5, "--duration", "-1"], "--duration must be a positive number"),
        ([TABLE5, "--duration", "nan"], "--duration must be a positive number"),
        ([TABLE5, "--duration", "inf"], "--duration must be a positive number"),
        ([TABLE5, "--duration", "abc"], "--duration must be a positive number"),
        ([TABLE5, "--method", "euler"], "--method must be one of"),
        ([TABLE5, "--modes", "some"], "--modes must be one of"),
        ([TABLE5, "--elements", "0"], "--elements must be an integer >= 1"),
        ([TABLE5, "--rtol=-1e-6"], "--rtol must be a positive number"),
        ([TABLE5, "--duration", "0.01", "--dt-out", "0.1"], "must not exceed --duration"),
        ([TABLE5, "--substeps", "3"], "--substeps needs --method rk4, rk8, ros34pw2"),
        ([TABLE5, "--method", "ros34pw2"], "--method ros34pw2 needs --substeps"),
        ([TABLE5, "--method", "rk8", "--substeps", "0"], "--substeps must be an integer >= 1"),
    ],
)
def test_errors_are_one_line(argv, needle, tmp_path, capsys) -> None:
    out = tmp_path / "never"
    status = main(["simulate", *argv, "--out", str(out), "--quiet"])
    err = capsys.readouterr().err
    assert status == 2
    assert err.count("\n") == 1 and err.startswith("flexarm simulate: error: ")
    assert needle in err
    assert not out.exists()


def test_out_is_a_file(tmp_path, capsys) -> None:
    target = tmp_path / "file"
    target.write_text("precious")
    assert main(["simulate", TABLE5, "--out", str(target), "--quiet"]) == 2
    assert "not a directory" in capsys.readouterr().err
    assert target.read_text() == "precious"


def test_invalid_mode_count_for_the_mesh(tmp_path, capsys) -> None:
    """Table 3 with 1 element a link has 1 torsion DOF: the config's reduction is checked."""
    cfg = tmp_path / "c.yaml"
    text = (CONFIGS / "paper_table3.yaml").read_text().replace(
        "modes: null            # full FE model",
        "modes: {inplane: 2, outplane: 2, torsion: 3}")
    cfg.write_text(text)
    out = tmp_path / "o"
    status = main(["simulate", str(cfg), "--elements", "1", "--out", str(out), "--quiet"])
    err = capsys.readouterr().err
    assert status == 2 and err.count("\n") == 1 and "torsion" in err
    assert not out.exists()
