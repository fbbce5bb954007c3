"""The analysis path's fixed-step schemes on the compiled kernel (``simulate(method="rk8")``,
``flexarm simulate --method rk8``): accuracy against DOP853 on the same model, the order of
the midpoint torque hold, the energy balance they report, the default method they back, and
the default reduced model on them against the full FE model.

The arm is the paper's Table 5 case (full FE model, 4 elements a link, undamped): its
element modes reach 14,000 rad/s, which any method has to resolve."""

from __future__ import annotations

import numpy as np
import pytest

from flexarm_env.analysis.run import default_method, run_scenario
from flexarm_env.config import CONFIG_DIR, load_config
from flexarm_env.dynamics import kernel
from flexarm_env.dynamics.integrate import simulate
from flexarm_env.dynamics.kinematics import tip_deflections
from flexarm_env.dynamics.model import FlexArmModel
from flexarm_env.envs.settings import load_env_config

pytestmark = pytest.mark.skipif(not kernel.available(), reason="needs the compiled kernel")

DURATION = 0.2


@pytest.fixture(scope="module")
def table5():
    return FlexArmModel(load_config(CONFIG_DIR / "paper_table5.yaml"))


@pytest.fixture(scope="module")
def reference(table5):
    """DOP853 at rtol 1e-10 on the same model, the torque continuous."""
    return simulate(table5, DURATION, method="DOP853", rtol=1e-10, atol=1e-12)


def inplane(model, traj) -> np.ndarray:
    """Both links' in-plane tip deflections over a trajectory, ``(2, T)``."""
    d = tip_deflections(model, traj.states[:, :model.nq])
    return np.stack([d.inplane[0], d.inplane[1]])


def link_errors(got_model, got, want_model, want) -> np.ndarray:
    """Largest in-plane tip deflection difference over each link's peak, ``(2,)``."""
    a, b = inplane(got_model, got), inplane(want_model, want)
    return np.abs(a - b).max(axis=1) / np.abs(b).max(axis=1)


def deflection_error(model, traj, ref) -> float:
    """:func:`link_errors` on one model, worst link."""
    return float(link_errors(model, traj, model, ref).max())


def test_rk8_at_its_default_substeps_tracks_dop853(table5, reference):
    """Measured: 7.5e-5 of the peak (0.0075 %) at 7 substeps a millisecond, joint angles
    5e-9 rad; the accuracy bar for the analysis path is 0.1 %."""
    traj = simulate(table5, DURATION, method="rk8")
    assert traj.settings["substeps"] == 7
    assert deflection_error(table5, traj, reference) < 2e-4
    np.testing.assert_allclose(traj.states[:, :2], reference.states[:, :2], atol=1e-7)


def test_midpoint_torque_hold_is_second_order(table5, reference):
    """Halving the step cuts the error at least 3-fold (the hold is second order: 4-fold;
    RK8's own error, eighth order, is far below it at these steps). Measured: 3 -> 6
    substeps, 3.9e-4 -> 1.04e-4 (3.8-fold)."""
    coarse = deflection_error(table5, simulate(table5, DURATION, method="rk8", substeps=3),
                              reference)
    fine = deflection_error(table5, simulate(table5, DURATION, method="rk8", substeps=6),
                            reference)
    assert coarse < 1e-3
    assert fine < coarse / 3.0


def test_energy_balance_undamped(table5):
    """The input work is exactly ``tau . dtheta`` a step for the held torque, so
    ``E(t) - E(0) - W_in`` is the scheme's own energy error: measured 6.6e-12 of the input
    work."""
    traj = simulate(table5, DURATION, method="rk8")
    e = table5.energies(traj.states)
    total = e.kinetic + e.elastic + e.gravity
    residual = total - total[0] - traj.work_input + traj.work_damping
    assert np.all(traj.work_damping == 0.0)
    assert np.abs(residual).max() < 1e-9 * np.abs(traj.work_input).max()


def test_damping_loss_is_the_second_order_trapezoidal_rule():
    """With mass-proportional damping (no stiff real eigenvalues) the dissipation is the
    trapezoidal rule over the steps, which the kHz element-mode velocities in the damping
    power make the coarsest part of the balance. Measured over 0.2 s against DOP853's
    integrated dissipation: 2.9 % of it at 7 substeps, 0.74 % at 14 (3.9-fold, second
    order); the energy balance closes to 1.8e-5 of the peak energy at 7, 4.4e-6 at 14."""
    cfg = load_config(CONFIG_DIR / "paper_table5.yaml").replace(damping={"rayleigh_alpha": 2.0})
    model = FlexArmModel(cfg)
    want = simulate(model, DURATION, method="DOP853", rtol=1e-10, atol=1e-12).work_damping[-1]
    errors = []
    for substeps in (7, 14):
        traj = simulate(model, DURATION, method="rk8", substeps=substeps)
        errors.append(abs(traj.work_damping[-1] - want) / want)
        e = model.energies(traj.states)
        total = e.kinetic + e.elastic + e.gravity
        residual = total - total[0] - traj.work_input + traj.work_damping
        assert np.abs(residual).max() < 5e-5 * np.abs(total).max()
    assert errors[0] < 0.05
    assert errors[1] < errors[0] / 3.0


def test_default_method(table5):
    """rk8 for the undamped full FE model; Radau where Rayleigh damping of the element modes
    gives real eigenvalues beyond a fixed explicit step's reach; RK45 for a reduced model."""
    assert default_method(table5) == "rk8"
    env_arm = load_env_config()[0]
    assert default_method(FlexArmModel(env_arm)) == "RK45"
    full = env_arm.with_discretization(modes=None)
    assert default_method(FlexArmModel(full)) == "Radau"


def test_substeps_only_for_fixed_step_methods():
    cfg = load_config(CONFIG_DIR / "paper_table5.yaml")
    with pytest.raises(ValueError, match="substeps are a fixed-step method's"):
        run_scenario(cfg, 0.01, method="DOP853", substeps=3)
    with pytest.raises(ValueError, match="substeps must be between 1 and"):
        simulate(FlexArmModel(cfg), 0.01, method="rk8", substeps=0)


def test_reduced_model_at_the_default_fixed_step_tracks_the_full_model(table5):
    """The undamped Table 5 case as the criterion states it: the default reduced model (5
    in-plane, 5 out-of-plane, 1 torsion mode a link of the config's 4-element mesh) on the
    fixed-step RK8 at its default substeps (4 a millisecond) against the full FE model (DOP853,
    rtol 1e-9) over 0.5 s, under the paper's torques: within 1 % of each link's peak tip
    deflection. Measured: 0.034 % (link 1), 0.26 % (link 2); against an 8-element full model
    0.13 % and 0.92 %, the difference being the mesh's."""
    from flexarm_env.config import ModalReduction

    reduced = FlexArmModel(table5.config.with_discretization(modes=ModalReduction()))
    got = simulate(reduced, 0.5, method="rk8")
    assert got.settings["substeps"] == 4
    want = simulate(table5, 0.5, method="DOP853", rtol=1e-9, atol=1e-11)
    error = link_errors(reduced, got, table5, want)
    assert np.all(error < 0.01), error
