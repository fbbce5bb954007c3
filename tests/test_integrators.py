"""The fixed-step schemes (:data:`flexarm_env.dynamics.integrate.SCHEMES`) against what their
docstrings claim: consistent tableaux, their order on a linear oscillator, the stability
bounds stated, and the compiled period equal to the numpy one."""

from __future__ import annotations

import numpy as np
import pytest

from flexarm_env.config import ConfigError
from flexarm_env.dynamics import kernel
from flexarm_env.dynamics.integrate import (
    RK8,
    SCHEMES,
    FixedStepper,
    _rk_step,
    rk_step,
    scheme,
)
from flexarm_env.dynamics.model import FlexArmModel
from flexarm_env.envs.settings import load_env_config

#: The FlexArm2BT-v0 arm.
ARM = load_env_config("flexarm2bt_v0")[0]


def amplification(tab, z: complex) -> complex:
    """The scheme's stability function ``R(z) = 1 + z b^T (I - z A)^-1 1``."""
    s = len(tab.b)
    return 1.0 + z * tab.b @ np.linalg.solve(np.eye(s) - z * tab.a, np.ones(s))


@pytest.mark.parametrize("name", sorted(SCHEMES))
def test_tableau_is_explicit_and_consistent(name):
    tab = SCHEMES[name]
    assert np.allclose(np.triu(tab.a), 0.0)  # explicit
    np.testing.assert_allclose(tab.a.sum(axis=1), tab.c, atol=1e-14)
    assert tab.b.sum() == pytest.approx(1.0, abs=1e-14)
    assert tab.omega_h <= tab.damped_omega_h <= tab.max_omega_h < tab.stability


@pytest.mark.parametrize("name", sorted(SCHEMES))
def test_stated_stability_bound_is_where_the_imaginary_axis_leaves_the_region(name):
    """|R(iy)| <= 1 up to the stated bound (to 0.01), above 1 just past it; and below 1 on
    the whole interval (the scheme dissipates unresolved modes, never amplifies them)."""
    tab = SCHEMES[name]
    inside = np.linspace(0.05, tab.stability - 0.01, 400)
    assert max(abs(amplification(tab, 1j * y)) for y in inside) <= 1.0
    assert abs(amplification(tab, 1j * (tab.stability + 0.01))) > 1.0


@pytest.mark.parametrize("name", sorted(SCHEMES))
def test_order_on_a_harmonic_oscillator(name):
    """Global error at t = 1 of x'' = -x: halving the step divides it by about 2^order."""
    tab = SCHEMES[name]

    def f(t, y):
        return np.array([y[1], -y[0]])

    def error(steps):
        y, h = np.array([1.0, 0.0]), 1.0 / steps
        for k in range(steps):
            y = _rk_step(f, k * h, y, h, tab)
        return np.abs(y - [np.cos(1.0), -np.sin(1.0)]).max()

    coarse = 2 if tab.order >= 8 else 8
    ratio = error(coarse) / error(2 * coarse)
    assert ratio == pytest.approx(2.0 ** tab.order, rel=0.2)


def test_unknown_scheme_is_named():
    with pytest.raises(ValueError, match="unknown fixed-step scheme 'rk5'; known: rk4, rk8"):
        scheme("rk5")
    model = FlexArmModel(load_env_config()[0])
    with pytest.raises(ValueError, match="'rk5'"):
        FixedStepper(model, 0.01, scheme_name="rk5")
    with pytest.raises(ConfigError, match="substeps"):
        FixedStepper(model, 0.01, substeps=10**9)


def test_kernel_rejects_a_malformed_tableau():
    model = FlexArmModel(load_env_config()[0])
    x = np.zeros((1, model.nx))
    with pytest.raises(ValueError, match="a \\(S, S\\) and b \\(S,\\)"):
        kernel.rk_period(x, np.zeros((1, 2)), 0.01, 1, np.zeros((3, 3)), np.ones(4) / 4,
                         kernel.params(model))


@pytest.mark.skipif(not kernel.available(), reason="needs the compiled kernel")
@pytest.mark.parametrize("name", sorted(SCHEMES))
def test_compiled_period_equals_the_numpy_one(name):
    """The env arm, two arms, one period: the kernel's tableau loop and the numpy model's
    :func:`rk_step` agree to round-off (1e-11 of the state's scale)."""
    model = FlexArmModel(load_env_config()[0])
    rng = np.random.default_rng(3)
    x = np.zeros((2, model.nx))
    x[:, :2] = rng.uniform(-1.0, 1.0, (2, 2))
    x[:, 2:model.nq] = 1e-3 * rng.standard_normal((2, model.nq - 2))
    x[:, model.nq:model.nq + 2] = rng.uniform(-2.0, 2.0, (2, 2))
    tau = rng.uniform(-0.3, 0.3, (2, 2))
    stepper = FixedStepper(model, 0.01, scheme_name=name)
    compiled = stepper.step(x, tau)
    numpy = np.stack([rk_step(model, x[i], tau[i], 0.01, stepper.substeps, name)
                      for i in range(2)])
    scale = np.maximum(np.abs(numpy).max(axis=0), 1e-3)
    assert np.abs((compiled - numpy) / scale).max() < 1e-11


def test_env_arm_default_substeps():
    """FlexArm2BT-v0's arm (fastest mode 140 Hz at rest): the library default for undamped
    arms (RK8, omega h <= 2.0) gives 5 steps a 10 ms period, the environments' rule 4."""
    from flexarm_env.envs.physics import shared_physics

    arm = load_env_config()[0]
    model = FlexArmModel(arm)
    assert FixedStepper(model, 0.01).substeps == 5
    assert FixedStepper(model, 0.01).scheme is RK8
    assert shared_physics(arm, 0.01, None).stepper.substeps == 4


# ------------------------------------------------------------------ ROS34PW2 (Rosenbrock-W)
def test_ros34pw2_coefficients_meet_the_order_conditions():
    """Rosenbrock order conditions up to the first of order 3 (Hairer and Wanner, Solving
    ODEs II, IV.7): ``sum b = 1``, ``sum b_i beta_i = 1/2 - g`` and ``sum b_i alpha_i^2 =
    1/3``; and stiffly accurate: ``b_j = alpha_sj + gamma_sj`` for the last stage ``s``, whose
    result is the solution."""
    from flexarm_env.dynamics.integrate import ROS34PW2 as ros

    alpha = ros.a.sum(axis=1)
    beta = (ros.a + ros.gamma).sum(axis=1)
    assert ros.b.sum() == pytest.approx(1.0, abs=1e-14)
    assert ros.b @ beta == pytest.approx(0.5 - ros.g, abs=1e-14)
    assert ros.b @ alpha**2 == pytest.approx(1.0 / 3.0, abs=1e-14)
    np.testing.assert_allclose(ros.b[:-1], ros.a[-1] + ros.gamma[-1], atol=1e-14)
    assert ros.b[-1] == ros.g


def test_ros34pw2_converges_at_third_order_on_the_env_arm():
    """0.02 s of the FlexArm2BT-v0 arm moving (joint rates 1 and -2 rad/s, torques on)
    against DOP853 at rtol 1e-13: halving the step divides the error by 2^3 (measured 9.2,
    8.8 at 64 -> 128 -> 256 steps; order 3 with ``W`` only the linear elastic part, the
    W-method property)."""
    from flexarm_env.dynamics.integrate import simulate

    model = FlexArmModel(ARM)
    x0 = np.zeros(model.nx)
    x0[:2], x0[2:model.nq], x0[model.nq:model.nq + 2] = [0.2, 1.0], 2e-3, [1.0, -2.0]

    def torque(t):
        return np.array([0.5, -0.1])

    ref = simulate(model, 0.02, x0=x0, torque=torque, method="DOP853", rtol=1e-13,
                   atol=1e-15, dt_out=0.02).states[-1]
    errors = [np.abs(simulate(model, 0.02, x0=x0, torque=torque, method="ros34pw2",
                              substeps=n, dt_out=0.02).states[-1] - ref).max()
              for n in (64, 128, 256)]
    for coarse, fine in zip(errors[:-1], errors[1:], strict=True):
        assert coarse / fine == pytest.approx(8.0, rel=0.25)


def test_ros34pw2_needs_its_substeps():
    from flexarm_env.dynamics.integrate import simulate

    with pytest.raises(ValueError, match="'ros34pw2' needs substeps"):
        simulate(FlexArmModel(ARM), 0.01, method="ros34pw2", dt_out=0.01)
    with pytest.raises(ValueError, match="substeps must be between 1"):
        simulate(FlexArmModel(ARM), 0.01, method="ros34pw2", substeps=0, dt_out=0.01)


@pytest.mark.skipif(not kernel.available(), reason="needs the compiled kernel")
def test_compiled_rosenbrock_period_equals_the_numpy_steps():
    """The kernel's ROS34PW2 period (:func:`kernel.rosenbrock_period`) and the numpy
    :func:`rosenbrock_step`, the env arm in motion, two arms, 4 steps a period: equal to
    round-off (1e-11 of the state's scale; measured 2e-14)."""
    from flexarm_env.dynamics.integrate import ROS34PW2, rosenbrock_step

    model = FlexArmModel(ARM)
    rng = np.random.default_rng(5)
    x = np.zeros((2, model.nx))
    x[:, :2] = rng.uniform(-2.0, 2.0, (2, 2))
    x[:, 2:model.nq] = 1e-3 * rng.standard_normal((2, model.nq - 2))
    x[:, model.nq:] = 0.5 * rng.standard_normal((2, model.nq))
    tau = rng.uniform(-1.0, 1.0, (2, 2))
    compiled = kernel.rosenbrock_period(x, tau, 0.01, 4, ROS34PW2, kernel.params(model))
    numpy = x.copy()
    for i in range(2):
        for _ in range(4):
            numpy[i] = rosenbrock_step(model, numpy[i], tau[i], 0.0025)
    scale = np.maximum(np.abs(numpy).max(axis=0), 1e-3)
    assert np.abs((compiled - numpy) / scale).max() < 1e-11
    stepper = FixedStepper(model, 0.01, substeps=4, scheme_name="ros34pw2")
    np.testing.assert_array_equal(stepper.step(x, tau), compiled)
    # the path without the kernel (FLEXARM_NO_NUMBA) takes the numpy steps
    np.testing.assert_allclose(stepper._numpy_period(x, tau), numpy, rtol=0, atol=0)


def test_fixed_stepper_ros34pw2_needs_its_substeps():
    model = FlexArmModel(ARM)
    with pytest.raises(ConfigError, match="substeps.*must be given for the ros34pw2"):
        FixedStepper(model, 0.01, scheme_name="ros34pw2")
    with pytest.raises(ValueError, match="unknown fixed-step method 'rk5'; known: rk4, rk8, "
                                         "ros34pw2"):
        FixedStepper(model, 0.01, scheme_name="rk5")


def test_ros34pw2_steps_past_the_explicit_bound_and_never_gains_energy():
    """The fine plant (``configs/flexarm2bt_v0_fine.yaml``, 19 coordinates, fastest mode
    4.26 kHz) undamped, released from a ``suppress`` start, no torque, 0.5 s at its 32 steps
    a period (``omega h = 8.4``, past RK8's stability bound 5.96: RK8 there diverges).
    ROS34PW2 is L-stable: it damps the stiff modes it does not resolve, so the energy, which
    the exact solution keeps, may only fall. Measured: 0.34 % of the initial elastic energy
    lost by 0.5 s, falling at every period (seed 0; 0.72 % by 5 s, most of it the stiff modes'
    share in the first periods); bound 1 %."""
    import dataclasses

    import gymnasium as gym

    import flexarm_env  # noqa: F401 - registers the ids
    from flexarm_env.config import Damping

    fine = "configs/flexarm2bt_v0_fine.yaml"
    env = gym.make("FlexArm2BT-v0", config=fine, task="suppress").unwrapped
    env.reset(seed=0)
    x0 = env.get_state().copy()[None]
    model = FlexArmModel(dataclasses.replace(load_env_config(fine)[0], damping=Damping()))
    assert not np.any(model.D)

    def total(x):
        e = model.energies(x[0])
        return float(e.kinetic + e.elastic + e.gravity)

    def run(name):
        stepper = FixedStepper(model, 0.01, substeps=32, scheme_name=name)
        x, energies = x0, []
        with np.errstate(all="ignore"):
            for _ in range(50):
                x = stepper.step(x, np.zeros((1, 2)))
                energies.append(total(x))
        return np.array(energies)

    energies = run("ros34pw2")
    assert np.all(np.isfinite(energies))
    assert np.all(np.diff(np.concatenate([[total(x0)], energies])) <= 1e-12 * abs(total(x0)))
    elastic0 = float(model.energies(x0[0]).elastic)
    assert 0.0 < (total(x0) - energies[-1]) / elastic0 < 0.01
    assert not np.all(np.isfinite(run("rk8")))
