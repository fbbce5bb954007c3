"""Analysis layer: the amplitude spectrum, peak matching, the output table and its kinematics."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from flexarm_env.analysis.fft import amplitude_spectrum, find_peaks, match_peaks
from flexarm_env.analysis.run import (
    COLUMNS,
    OutputTable,
    build_model,
    energy_balance,
    modal_frequencies,
    output_table,
    read_csv,
    tip_angular_velocity,
    tip_velocity,
)
from flexarm_env.config import load_config
from flexarm_env.dynamics import kinematics as kin
from flexarm_env.dynamics.integrate import simulate

CONFIGS = Path(__file__).resolve().parents[1] / "configs"


# ----------------------------------------------------------------------------------- FFT
def test_spectrum_of_sum_of_sines_has_the_right_peaks() -> None:
    dt, n = 1e-3, 1000  # 1 Hz bins; every frequency below sits on a bin
    t = np.arange(n) * dt
    parts = [(7.0, 0.5), (40.0, 2.0), (300.0, 0.1)]
    x = 3.0 + sum(a * np.sin(2 * np.pi * f * t + 0.3 * f) for f, a in parts)
    f, amp = amplitude_spectrum(x, dt, detrend=None)
    assert f[1] == pytest.approx(1.0) and f[-1] == pytest.approx(500.0)
    assert amp[0] == pytest.approx(3.0)  # the mean
    for freq, a in parts:
        assert amp[np.argmin(np.abs(f - freq))] == pytest.approx(a, rel=1e-10)
    peaks = find_peaks(f, amp, count=3)
    assert [p.frequency for p in peaks] == [7.0, 40.0, 300.0]
    assert [p.amplitude for p in peaks] == pytest.approx([0.5, 2.0, 0.1], rel=1e-10)
    # Detrending removes the mean; the Hann window keeps peak heights (coherent gain).
    _, amp_d = amplitude_spectrum(x, dt)
    assert amp_d[0] == pytest.approx(0.0, abs=1e-12)
    _, amp_w = amplitude_spectrum(x, dt, window="hann")
    assert amp_w[40] == pytest.approx(2.0, rel=1e-6)


def test_spectrum_off_bin_and_linear_detrend() -> None:
    dt, n = 1e-3, 100  # the paper's window: 100 samples, 10 Hz bins
    t = np.arange(n) * dt
    x = 5.0 * t + np.sin(2 * np.pi * 70.0 * t)
    f, amp = amplitude_spectrum(x, dt, detrend="linear", window="hann")
    peaks = find_peaks(f, amp, count=1)
    assert peaks[0].frequency == pytest.approx(70.0)
    assert peaks[0].amplitude == pytest.approx(1.0, rel=0.05)
    matched = match_peaks(peaks, [0.0, 12.0, 68.5, 300.0])
    assert matched[0].mode_hz == 68.5
    assert matched[0].relative_error == pytest.approx(1.5 / 68.5)


@pytest.mark.parametrize(
    ("kwargs", "needle"),
    [({"signal": [1.0], "dt": 1e-3}, "at least 2"), ({"signal": [1.0, 2.0], "dt": 0.0}, "dt"),
     ({"signal": [1.0, np.nan], "dt": 1.0}, "non-finite"),
     ({"signal": [1.0, 2.0], "dt": 1.0, "window": "kaiser"}, "window")],
)
def test_spectrum_rejects_bad_input(kwargs, needle) -> None:
    with pytest.raises(ValueError, match=needle):
        amplitude_spectrum(**kwargs)


# ----------------------------------------------------------------------------------- table
def test_output_table_csv_round_trip(tmp_path) -> None:
    table = OutputTable({"t": np.array([0.0, 0.5]), "x": np.array([1.0 / 3.0, -2e-20])})
    table.to_csv(tmp_path / "a.csv")
    back = read_csv(tmp_path / "a.csv")
    assert back.names == ("t", "x") and len(back) == 2
    np.testing.assert_allclose(back["x"], table["x"], rtol=1e-14)
    with pytest.raises(ValueError, match="different lengths"):
        OutputTable({"a": np.zeros(2), "b": np.zeros(3)})


@pytest.fixture(scope="module")
def space_run():
    """A short bending-torsion run (Table 3 arm, reduced, 1 element a link) with an initial
    joint rate, so that every column moves."""
    cfg = load_config(CONFIGS / "paper_table3.yaml")
    model, cfg = build_model(cfg, elements=1, modes="reduced")
    x0 = np.zeros(model.nx)
    x0[1] = 0.6
    x0[model.nq: model.nq + 2] = (1.0, -2.0)
    traj = simulate(model, 0.02, x0=x0, method="RK45", dt_out=5e-4)
    return model, traj, output_table(model, traj)


def test_output_table_columns_and_kinematics(space_run) -> None:
    model, traj, tab = space_run
    assert tab.names == tuple(name for name, _, _ in COLUMNS)
    assert tab.units["tipB_x"] == "m" and tab.units["twist1"] == "rad"
    tip = tab.stack("tipB_x", "tipB_y", "tipB_z")
    np.testing.assert_allclose(tab["ob_flex"], np.linalg.norm(tip, axis=1), rtol=1e-14)
    np.testing.assert_allclose(tab["ob_error"], tab["ob_flex"] - tab["ob_rigid"], atol=1e-16)
    # Table 3's gravity and torques act in the plane: the space-frame arm stays planar.
    assert np.max(np.abs(tab["tipB_z"])) < 1e-9
    assert np.max(np.abs(tab.stack("twist1", "twist2"))) < 1e-9
    assert np.max(np.abs(tab["defl1_inplane"])) > 1e-6
    eb = energy_balance(tab)
    assert eb["relative"] < 1e-6


def test_tip_velocity_matches_the_time_derivative(space_run) -> None:
    model, traj, tab = space_run
    v = tab.stack("tipB_vx", "tipB_vy", "tipB_vz")
    tip = tab.stack("tipB_x", "tipB_y", "tipB_z")
    dt = traj.t[1] - traj.t[0]
    central = (tip[2:] - tip[:-2]) / (2 * dt)
    scale = np.abs(v).max()
    np.testing.assert_allclose(v[1:-1], central, atol=2e-3 * scale)
    np.testing.assert_allclose(tip_velocity(model, traj.states[:3]), v[:3], rtol=1e-12)


def test_tip_angular_velocity_of_the_rigid_motion() -> None:
    """Undeformed arm: the tip section turns at dtheta1 + dtheta2 about Z."""
    cfg = load_config(CONFIGS / "paper_table3.yaml")
    model, _ = build_model(cfg, elements=1, modes="reduced")
    x = np.zeros((2, model.nx))
    x[:, 1] = (0.3, -1.0)
    x[:, model.nq] = (1.5, 0.0)
    x[:, model.nq + 1] = (-0.5, 2.0)
    w = tip_angular_velocity(model, x)
    np.testing.assert_allclose(w, [[0, 0, 1.0], [0, 0, 2.0]], atol=1e-9)
    # and the tip velocity is that of the rigid arm
    v = tip_velocity(model, x)
    L = 0.5
    th1, th12 = x[:, 0], x[:, 0] + x[:, 1]
    w1, w12 = x[:, model.nq], x[:, model.nq] + x[:, model.nq + 1]
    vx = -L * np.sin(th1) * w1 - L * np.sin(th12) * w12
    vy = L * np.cos(th1) * w1 + L * np.cos(th12) * w12
    np.testing.assert_allclose(v, np.column_stack([vx, vy, 0 * vx]), atol=1e-9)
    np.testing.assert_allclose(kin.tip_position(model, x[:, : model.nq])[:, :2],
                               kin.rigid_tip_position(model, x[:, :2])[:, :2], atol=1e-15)


def test_modal_frequencies_match_the_pinned_fe_arm() -> None:
    """The full model linearised with the joints free and no gravity = arm_modes(pinned)."""
    from flexarm_env.fem.modal import arm_modes

    cfg = load_config(CONFIGS / "paper_table5.yaml")
    model, cfg = build_model(cfg, elements=2, modes="full")
    f = modal_frequencies(model)
    fe = arm_modes(cfg, "pinned", cfg.initial.theta[1])
    elastic = fe.frequencies_hz[~fe.rigid]
    np.testing.assert_allclose(f, elastic[: f.size], rtol=1e-6)
