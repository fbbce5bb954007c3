"""Time integration of the coupled model.

Three paths:

* :func:`simulate` — the analysis path: :func:`scipy.integrate.solve_ivp` (``RK45``, the
  paper's ode45 counterpart, for the reduced model; ``Radau``/``BDF`` for a stiff full FE
  model, with a Jacobian of the compiled right-hand side; tolerances configurable) or a
  fixed-step scheme of :data:`SCHEMES` on the compiled kernel, one call a step (for the
  undamped full FE model, whose kHz element modes any method must resolve; on the paper's
  Table 5 arm RK8 at its default step, at 0.005 % of the peak tip deflection, is 7 times
  faster than DOP853 and 23 times faster than Radau, both at rtol 1e-6), or the linearly
  implicit :data:`ROS34PW2` at a fixed step (for a damped full FE model, whose stiffness
  damping's real eigenvalues rule out an explicit step and make Radau slow). The
  input work and the damping dissipation are integrated along, so the energy balance
  ``E(t) - E(0) - W_in(t) + W_damp(t)`` is available for any run.
* :class:`FixedStepper` — the environments' path: a fixed-step explicit Runge-Kutta scheme
  (:data:`SCHEMES`; by default :data:`RK8`) that advances a batch of arms by one control
  period with the torque held constant (zero-order hold), in ``substeps`` equal steps sized by
  :func:`stable_substeps` from the model's highest frequency, on the compiled kernel
  (:func:`kernel.rk_period`, in blocks of :func:`kernel.lanes_for` arms); or
  :data:`ROS34PW2` at given substeps (:func:`kernel.rosenbrock_period`), for a basis whose
  stiff modes an explicit step would have to resolve (``configs/flexarm2bt_v0_fine.yaml``).
* :func:`rk_step` and :func:`rosenbrock_step` — the same methods on the numpy model,
  uncompiled: :class:`FixedStepper` falls back to them when numba is unavailable (or
  ``FLEXARM_NO_NUMBA=1``).

**The fixed-step scheme: RK8**, the 12-stage eighth-order tableau of Dormand and Prince's
DOP853 (Hairer, Norsett and Wanner, *Solving ODEs I*; the coefficients are scipy's,
``scipy.integrate._ivp.dop853_coefficients``) taken at a fixed step, chosen by measurement
against classical RK4 (``benchmarks/substeps.py``, DOP853 at rtol 1e-11 on the same model as
the reference, 3 s LQR ``reach`` and ``suppress`` episodes of FlexArm2BT-v0, fastest mode
140 Hz; energy drift undamped, unforced and without gravity over 5 s, relative to the initial
elastic energy; the tip quantity's error is that of the ``reach`` and the ``suppress``
episode):

| scheme, steps a period | right-hand sides | worst tip quantity [% of peak] | energy drift |
|---|---|---|---|
| RK4, 18 (the old default) | 72 | 0.17, 0.45 | 1.5e-4 |
| RK4, 12 | 48 | 0.82, 2.2 | 1.1e-3 |
| RK8, 4 (the default) | 48 | 0.006, 0.019 | 3.6e-6 |
| RK8, 3 | 36 | 0.061, 0.20 | 4.9e-5 |
| RK8, 2 | 24 | 1.7, 5.2 | 1.3e-3 |
| ROS34PW2, 4 | 16 (and 4 factorisations) | 39, 68 | 0.81 (a loss) |
| ROS34PW2, 8 | 32 (and 8) | 10, 23 | 0.11 (a loss) |

(ROS34PW2 rows: 2026-12-22, ``benchmarks/substeps.py --runs ros34pw2:4 ros34pw2:8``.) The
third-order, L-stable ROS34PW2 is no candidate for this basis, whose fastest mode (140 Hz)
RK8 resolves at 4 steps: at the same 24 right-hand sides a period (RK8 at 2, ROS34PW2 at
6) its worst errors are 7-11 times RK8's (19 and 38 % against 1.7 and 5.2 %), and it damps
the resolved 20-140 Hz modes (a quarter of the energy lost in 5 s at 6 steps). It pays
where a basis has stiff modes that need not be resolved (:data:`ROS34PW2`). Nor do explicit
steps whose stability polynomial is designed for oscillations pay
(``benchmarks/fewer_rhs.py``, 2026-12-25): a 12-stage polynomial, fourth order and
within 1.8e-8 of ``exp(i omega h)`` a step up to 50 Hz at 2 steps a period and stable past
the 140 Hz mode, realised in Jameson's form (second order on a nonlinear problem), errs by
1.1e-3 and 0.12 rad on the joints of the two episodes at RK8 at 2's 24 right-hand sides (RK8:
4.8e-7 and 4.4e-4 rad): the coupling is nonlinear and the nonlinear order sets the error.
Nor does Lawson's integrating factor on RK8's tableau (the linear elastic part propagated
exactly): at 1 step a period it diverges on ``reach``, and at 2 it errs by 5.5e-5 and 3.2e-4
rad, no better than plain RK8 at 2.

Its stability interval on the imaginary axis is 5.96 against RK4's 2.83, and its
amplification factor is below 1 on all of it, so unresolved fast modes lose energy slowly
rather than gain it. At the environments' bound ``omega h <= 2.5`` (2.2 on the env arm; the
library default for undamped arms is 2.0, :data:`RK8`) its phase error on the fastest mode is
5.8e-5 rad a step, 18 times less per simulated second than RK4's at 0.5. Three steps a
period would be 1.3 times faster again and still more accurate than RK4
at 18, but spun far outside small deformation (link 2 whirling at 98 rad/s with the limits
lifted) it leaves its stability interval, where four steps stay finite.
"""

from __future__ import annotations

import math
import os
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from flexarm_env.config import ConfigError
from flexarm_env.dynamics import kernel
from flexarm_env.dynamics.model import FlexArmModel
from flexarm_env.limits import (
    MAX_SUBSTEPS,
    linearisation_bytes,
    over_limit,
    trajectory_bytes,
)

TorqueFunction = Callable[[float], np.ndarray]


@dataclass(frozen=True, eq=False)
class Tableau:
    """An explicit Runge-Kutta scheme: stage coefficients ``a (S, S)`` (strictly lower
    triangular), weights ``b (S,)``, nodes ``c (S,)``, its order, and the bounds on
    ``omega h`` for the fastest mode ``omega``: ``omega_h``, the default accuracy bound of
    :func:`stable_substeps` (the fastest mode at rest), sized for undamped arms, on which
    errors accumulate; ``damped_omega_h``, the environments' (damped arms:
    :func:`flexarm_env.envs.physics.auto_substeps`); ``max_omega_h``, kept for the fastest
    mode over all elbow angles (about 0.64 of the stability bound); ``stability``, where the
    amplification factor on the imaginary axis passes 1."""

    name: str
    a: np.ndarray
    b: np.ndarray
    c: np.ndarray
    order: int
    omega_h: float
    damped_omega_h: float
    max_omega_h: float
    stability: float


def _dop853_tableau() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    from scipy.integrate._ivp import dop853_coefficients as d8

    n = d8.N_STAGES
    return (np.ascontiguousarray(d8.A[:n, :n], float), np.ascontiguousarray(d8.B, float),
            np.ascontiguousarray(d8.C[:n], float))


#: Classical RK4. At ``omega h = 0.5`` its per-step errors on the fastest mode are 1.1e-4 in
#: amplitude and 2.4e-4 rad in phase; halving ``omega_h`` cuts them about 16-fold.
RK4 = Tableau("rk4", np.array([[0.0, 0.0, 0.0, 0.0], [0.5, 0.0, 0.0, 0.0],
                               [0.0, 0.5, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0]]),
              np.array([1.0, 2.0, 2.0, 1.0]) / 6.0, np.array([0.0, 0.5, 0.5, 1.0]),
              order=4, omega_h=0.5, damped_omega_h=0.5, max_omega_h=1.8, stability=2.83)

#: DOP853's eighth-order tableau at a fixed step (module docstring). Its per-step errors on
#: the fastest mode (amplitude, a loss, and phase): 2.5e-4 and 1.6e-4 rad at ``omega h =
#: 2.5``, 7.1e-5 and 5.8e-5 at 2.2, 2.7e-5 and 2.7e-5 at 2.0; the error falls 256-fold per
#: halving of the step. Undamped, on the paper's Table 5 arm (hubless elbow, every mode
#: excited; ``benchmarks/dynamics_speed.py``, 0.5 s against DOP853 at rtol 1e-11), the
#: largest tip-deflection error is 0.45 % of its peak at ``omega h <= 2.0`` (5, 5, 1 modes;
#: 0.25 % with 2, 2, 1), 1.1 % at 2.2 and 2.8 % at 2.5 (RK4 at 0.5: 12 % and 7.6 %).
RK8 = Tableau("rk8", *_dop853_tableau(), order=8, omega_h=2.0, damped_omega_h=2.5,
              max_omega_h=3.8, stability=5.96)

#: The fixed-step schemes by name; :data:`DEFAULT_SCHEME` is the environments'.
SCHEMES = {t.name: t for t in (RK4, RK8)}
DEFAULT_SCHEME = "rk8"


@dataclass(frozen=True, eq=False)
class RosenbrockW:
    """A Rosenbrock-W method: ``(I - h g W) k_i = h f(y + sum_j a_ij k_j) + h W sum_j
    gamma_ij k_j``, ``y_new = y + sum_i b_i k_i``, with ``a`` and ``gamma`` (``(S, S - 1)``,
    the strictly lower parts), ``b (S,)`` and the diagonal ``g``; its order holds for any
    matrix ``W``."""

    name: str
    a: np.ndarray
    gamma: np.ndarray
    b: np.ndarray
    g: float
    order: int


#: ROS34PW2 (Rang and Angermann, BIT 45, 2005): 4 stages, order 3 for any ``W``, L-stable,
#: stiffly accurate (the last stage is the solution). :func:`simulate` and
#: :class:`FixedStepper` take it with ``W`` the linear elastic part ``[[0, I], [-M^-1 K,
#: -M^-1 D]]`` (``M`` at each step's start), which holds the stiff element modes and the
#: stiffness damping's fast real eigenvalues, so the step is set by the accuracy wanted on
#: the resolved modes, not by the fastest one. On the damped full FE model of FlexArm2BT-v0
#: (8 elements a link, real eigenvalues down to -5e7 1/s), 128 steps a 10 ms period track
#: Radau at rtol 1e-9 over the 3 s LQR episodes of ``tests/test_env_full_model.py`` within
#: 0.082 % (``suppress``) and 0.23 % (``reach``) of each output's peak, joint angles within
#: 1.3e-4 rad. Against Radau at matched accuracy, over the episodes' first 0.1 s, in one run
#: (``benchmarks/basis_tracking.py --variant 8:full --integrator radau@1e-4 --integrator
#: ros34pw2:128 --duration 0.1``, compiled): 128 steps 1.8 s (``reach``, within 0.02 %) and
#: 1.9 s (``suppress``, 0.08 %), Radau at rtol 1e-4 1.5 s and 4.1 s (0.02 %, 0.00 %); 64
#: steps 0.9 and 1.0 s (0.08 %, 0.42 %). Neither dominates, so Radau, error-controlled,
#: stays the analysis path's default. ROS34PW2's own place is a fixed step for a reduced
#: basis with stiff modes (docs/model_reduction.md): ``configs/flexarm2bt_v0_fine.yaml`` (19
#: coordinates, fastest mode 4.26 kHz) takes it at 32 steps a period where RK8 needs 103,
#: 3.95 against 31.9 ms a single-env step (``benchmarks/fine_plant.py``, one run, medians of
#: 5), and tracks the full FE model's ``suppress`` episode closer (joints 5.3e-4 against
#: 1.05e-3 rad). Undamped it only loses energy (L-stable: it damps what it does not
#: resolve): that plant, released, no torque, 0.34 % of the initial elastic energy by 0.5 s,
#: 0.72 % by 5 s. Compiled (:func:`kernel.rosenbrock_period`; :func:`rosenbrock_step` is its
#: numpy form); one factorisation ``M + h g D + (h g)^2 K`` a step.
ROS34PW2 = RosenbrockW(
    "ros34pw2",
    a=np.array([[0.0, 0.0, 0.0], [0.87173304301691801, 0.0, 0.0],
                [0.84457060015369423, -0.11299064236484185, 0.0], [0.0, 0.0, 1.0]]),
    gamma=np.array([[0.0, 0.0, 0.0], [-0.87173304301691801, 0.0, 0.0],
                    [-0.90338057013044082, 0.054180672388095326, 0.0],
                    [0.24212380706095346, -1.2232505839045147, 0.54526025533510214]]),
    b=np.array([0.24212380706095346, -1.2232505839045147, 1.5452602553351020,
                0.43586652150845900]),
    g=0.43586652150845900, order=3)

#: The fixed-step methods of :func:`simulate` (``substeps`` applies to these).
FIXED_STEP_METHODS = (*SCHEMES, ROS34PW2.name)


def scheme(name: str) -> Tableau:
    """The :class:`Tableau` called `name` (:data:`SCHEMES`)."""
    try:
        return SCHEMES[name]
    except KeyError:
        raise ValueError(f"unknown fixed-step scheme {name!r}; known: "
                         f"{', '.join(SCHEMES)}") from None


def fixed_step_method(name: str) -> Tableau | RosenbrockW:
    """The fixed-step method called `name`: a :class:`Tableau` of :data:`SCHEMES` or
    :data:`ROS34PW2` (:data:`FIXED_STEP_METHODS`)."""
    if name == ROS34PW2.name:
        return ROS34PW2
    try:
        return SCHEMES[name]
    except KeyError:
        raise ValueError(f"unknown fixed-step method {name!r}; known: "
                         f"{', '.join(FIXED_STEP_METHODS)}") from None


def config_torques(model: FlexArmModel) -> TorqueFunction:
    """The config's joint torque profiles as a function ``t -> (tau1, tau2)``."""
    profiles = model.config.torques

    def torque(t: float) -> np.ndarray:
        return np.array([float(profiles[0](t)), float(profiles[1](t))])

    return torque


def _torques_at(model: FlexArmModel, torque: TorqueFunction | None
                ) -> Callable[[np.ndarray], np.ndarray]:
    """``times (k,) -> torques (k, 2)``: the config's profiles, vectorised, or `torque`
    called at each time."""
    if torque is not None:
        return lambda times: np.array([torque(t) for t in times], dtype=float).reshape(-1, 2)
    profiles = model.config.torques
    return lambda times: np.stack([profiles[0](times), profiles[1](times)], axis=1)


def initial_state(model: FlexArmModel) -> np.ndarray:
    """The config's initial joint angles and rates with the links undeformed and at rest."""
    x0 = np.zeros(model.nx)
    init = model.config.initial
    x0[0:2] = init.theta
    x0[model.nq: model.nq + 2] = init.dtheta
    return x0


@dataclass
class Trajectory:
    """A simulated run: samples ``t (T,)``, ``states (T, nx)``, ``torques (T, 2)`` and the work
    integrals ``work_input``, ``work_damping`` (T,) [J]."""

    t: np.ndarray
    states: np.ndarray
    torques: np.ndarray
    work_input: np.ndarray
    work_damping: np.ndarray
    method: str
    wall_time: float
    nfev: int
    success: bool = True
    message: str = ""
    settings: dict = field(default_factory=dict)

    def energy_balance_error(self, model: FlexArmModel) -> np.ndarray:
        """``E(t) - E(0) - W_in(t) + W_damp(t)`` for every sample [J]."""
        total = kernel.energies(model, self.states).total
        return total - total[0] - self.work_input + self.work_damping


def check_linearisable(model: FlexArmModel) -> None:
    """Raise a :class:`~flexarm_env.config.ConfigError` naming ``elements_per_link`` when
    linearising ``model`` (:meth:`FlexArmModel.linearize`) would take more than
    :data:`flexarm_env.limits.MAX_ARRAY_BYTES` (the full FE model of a fine mesh)."""
    too_large = over_limit(linearisation_bytes(model.nq),
                           f"linearising the {model.nq}-coordinate model")
    if too_large:
        raise ConfigError(too_large, "elements_per_link", model.elements_per_link)


def max_frequency(model: FlexArmModel, state: np.ndarray | None = None) -> float:
    """Highest natural angular frequency [rad/s] of the model linearised at ``state`` (rest by
    default): the largest eigenvalue modulus, which is a damped mode's undamped frequency and
    also bounds an overdamped mode's real eigenvalues (stiff ones, which limit an explicit
    step as much as a fast oscillation does)."""
    check_linearisable(model)
    x = np.zeros(model.nx) if state is None else np.asarray(state, dtype=float)
    A, _ = model.linearize(x, np.zeros(2))
    return float(np.max(np.abs(np.linalg.eigvals(A))))


def stable_substeps(model: FlexArmModel, dt: float, omega_h: float | None = None,
                    scheme_name: str = DEFAULT_SCHEME) -> int:
    """Number of substeps of a period ``dt`` of the scheme `scheme_name` so that
    ``omega_max * h <= omega_h`` (default: the scheme's :attr:`Tableau.omega_h`), with
    ``omega_max`` the model's fastest mode at rest.

    Raises a :class:`~flexarm_env.config.ConfigError` naming ``control_period`` when that is
    more than :data:`flexarm_env.limits.MAX_SUBSTEPS`.
    """
    tab = scheme(scheme_name)
    omega_h = tab.omega_h if omega_h is None else omega_h
    needed = dt * max_frequency(model) / omega_h
    if not needed <= MAX_SUBSTEPS:
        raise ConfigError(f"needs {needed:.3g} {tab.name} substeps a period "
                          f"(omega h <= {omega_h:g}), "
                          f"above the limit of {MAX_SUBSTEPS} "
                          "(flexarm_env.limits.MAX_SUBSTEPS)", "control_period", dt)
    return max(1, math.ceil(needed))


def _rk_step(f: Callable[[float, np.ndarray], np.ndarray], t: float, y: np.ndarray, h: float,
             tab: Tableau) -> np.ndarray:
    """One step of the explicit Runge-Kutta scheme `tab` for ``y' = f(t, y)`` from ``t`` to
    ``t + h``."""
    k: list[np.ndarray] = []
    for i in range(len(tab.b)):
        yi = y
        for j in range(i):
            if tab.a[i, j] != 0.0:
                yi = yi + (h * tab.a[i, j]) * k[j]
        k.append(f(t + tab.c[i] * h, yi))
    out = y
    for j, w in enumerate(tab.b):
        if w != 0.0:
            out = out + (h * w) * k[j]
    return out


def rk_step(model: FlexArmModel, state: np.ndarray, torque: np.ndarray, dt: float,
            substeps: int = 1, scheme_name: str = DEFAULT_SCHEME) -> np.ndarray:
    """Advance ``state`` (nx,) or (B, nx) by ``dt`` with the torque held constant, in
    `substeps` steps of the scheme `scheme_name` (numpy model)."""
    tab = scheme(scheme_name)
    h = dt / substeps
    x = np.asarray(state, dtype=float)
    for _ in range(substeps):
        x = _rk_step(lambda t, y: model.rhs(y, torque), 0.0, x, h, tab)
    return x


def simulate(model: FlexArmModel, duration: float, *, x0: np.ndarray | None = None,
             torque: TorqueFunction | None = None, method: str = "RK45", rtol: float = 1e-8,
             atol: float = 1e-10, max_step: float = np.inf, dt_out: float = 1e-3,
             substeps: int | None = None, progress: bool = False) -> Trajectory:
    """Integrate the model for ``duration`` seconds and sample it every ``dt_out``.

    Parameters
    ----------
    method : "RK45", "DOP853", "Radau", "BDF", "LSODA" (:func:`scipy.integrate.solve_ivp`), a
        fixed-step scheme of :data:`SCHEMES` ("rk8", "rk4": one sample interval ``dt_out``
        split in ``substeps``, default :func:`stable_substeps`), or "ros34pw2"
        (:data:`ROS34PW2`, linearly implicit; ``substeps`` required: being L-stable it has
        no stability bound to size its step, only the accuracy wanted). On the compiled
        kernel a fixed step holds the torque at its midpoint value (the input work is then
        exact, the damping loss the trapezoidal rule over the steps), as "ros34pw2" does;
        the explicit schemes without the kernel (numpy) sample it at each stage.
    torque : ``t -> (tau1, tau2)``; the config's profiles by default.
    progress : show a progress bar (tqdm) on stderr.
    """
    if not (np.isfinite(duration) and duration > 0):
        raise ValueError(f"duration must be a positive number of seconds, got {duration!r}")
    if not (np.isfinite(dt_out) and dt_out > 0):
        raise ValueError(f"dt_out must be a positive number of seconds, got {dt_out!r}")
    too_large = over_limit(trajectory_bytes(duration / dt_out + 1, model.nx),
                           f"{duration / dt_out + 1:.3g} output samples")
    if too_large:
        raise ValueError(f"duration / dt_out {too_large}")
    if method in ("Radau", "BDF", "LSODA"):
        check_linearisable(model)
    user_torque = torque
    torque = torque or config_torques(model)
    x0 = initial_state(model) if x0 is None else np.asarray(x0, dtype=float)
    n_out = int(round(duration / dt_out)) + 1
    t_eval = np.linspace(0.0, dt_out * (n_out - 1), n_out)
    nq = model.nq
    bar = _progress_bar(duration, progress)
    start = time.perf_counter()

    rhs = _single_rhs(model)

    def aug_rhs(t: float, y: np.ndarray) -> np.ndarray:
        x = y[:-2]
        tau = torque(t)
        dx = rhs(x, tau)
        return np.concatenate([dx, [tau @ x[nq: nq + 2], model.damping_power(x)]])

    y0 = np.concatenate([x0, [0.0, 0.0]])
    if substeps is not None and method in FIXED_STEP_METHODS and not (
            1 <= substeps <= MAX_SUBSTEPS):
        raise ValueError(f"substeps must be between 1 and {MAX_SUBSTEPS} "
                         f"(flexarm_env.limits.MAX_SUBSTEPS), got {substeps!r}")
    if method == ROS34PW2.name:
        if substeps is None:
            raise ValueError("method 'ros34pw2' needs substeps (its steps a dt_out): it is "
                             "L-stable, so no stability bound sizes its step")
        ys, nfev = _rosenbrock_w(model, x0, _torques_at(model, user_torque), t_eval,
                                 substeps, ROS34PW2, bar)
        success, message = True, "fixed step"
        settings = {"substeps": substeps}
    elif method in SCHEMES:
        tab = SCHEMES[method]
        steps = substeps or stable_substeps(model, dt_out, scheme_name=method)
        if kernel.available():
            ys, nfev = _fixed_step_compiled(model, x0, _torques_at(model, user_torque), t_eval,
                                             steps, tab, bar)
        else:
            ys, nfev = _fixed_step_numpy(aug_rhs, y0, t_eval, steps, tab, bar)
        success, message = True, "fixed step"
        settings = {"substeps": steps}
    else:
        from scipy.integrate import solve_ivp

        def fun(t, y):
            if bar is not None and t > bar.n:
                bar.update(t - bar.n)
            return aug_rhs(t, y)

        kwargs = {}
        if method in ("Radau", "BDF", "LSODA"):
            kwargs["jac"] = lambda t, y: _aug_jacobian(model, y, torque(t))
        sol = solve_ivp(fun, (0.0, t_eval[-1]), y0, method=method, t_eval=t_eval, rtol=rtol,
                        atol=atol, max_step=max_step, **kwargs)
        ys = sol.y.T
        nfev, success, message = int(sol.nfev), bool(sol.success), str(sol.message)
        settings = {"rtol": rtol, "atol": atol, "max_step": max_step}
        if not success:
            raise FloatingPointError(f"{method} failed at t = {sol.t[-1]:.4g} s: {message}")
    if bar is not None:
        bar.close()
    wall = time.perf_counter() - start
    torques = np.array([torque(t) for t in t_eval[: len(ys)]])
    return Trajectory(t=t_eval[: len(ys)], states=ys[:, :-2], torques=torques,
                      work_input=ys[:, -2], work_damping=ys[:, -1], method=method,
                      wall_time=wall, nfev=nfev, success=success, message=message,
                      settings=settings)


def _diverged(t: float) -> FloatingPointError:
    return FloatingPointError(f"the fixed-step solution diverged at t = {t:.4g} s; "
                              "use more substeps")


def _fixed_step_numpy(aug_rhs, y0: np.ndarray, t_eval: np.ndarray, steps: int, tab: Tableau,
                      bar) -> tuple[np.ndarray, int]:
    """The fixed-step scheme on the augmented state, the torque sampled at every stage."""
    h = (t_eval[1] - t_eval[0]) / steps if len(t_eval) > 1 else 0.0
    ys = np.empty((len(t_eval), y0.size))
    ys[0] = y = y0
    for i in range(1, len(t_eval)):
        for j in range(steps):
            y = _rk_step(aug_rhs, t_eval[i - 1] + j * h, y, h, tab)
        ys[i] = y
        if not np.all(np.isfinite(y)):
            raise _diverged(t_eval[i])
        if bar is not None:
            bar.update(t_eval[i] - t_eval[i - 1])
    return ys, len(tab.b) * steps * (len(t_eval) - 1)


def _held_torque_steps(model: FlexArmModel, x0: np.ndarray,
                       torques_at: Callable[[np.ndarray], np.ndarray], t_eval: np.ndarray,
                       steps: int, step: Callable[[np.ndarray, np.ndarray, float], np.ndarray],
                       bar) -> np.ndarray:
    """``steps`` fixed steps an output interval, ``step(x, tau, h) -> x_new`` each with the
    torque held at its value at the step's midpoint (second order in the step from the
    continuous profile, ``h^2 tau'' / 24`` on average): the augmented states ``(len(t_eval),
    nx + 2)``, the input work exactly ``tau . dtheta`` a step and the damping dissipation the
    trapezoidal rule over the steps."""
    damped = bool(np.any(model.D))
    h = (t_eval[1] - t_eval[0]) / steps if len(t_eval) > 1 else 0.0
    ys = np.empty((len(t_eval), model.nx + 2))
    ys[0, :-2] = x = np.ascontiguousarray(x0, dtype=float)
    ys[0, -2:] = 0.0
    midpoints = (np.arange(steps) + 0.5) * h
    work_in = work_damp = 0.0
    power = float(model.damping_power(x)) if damped else 0.0
    for i in range(1, len(t_eval)):
        taus = np.ascontiguousarray(torques_at(t_eval[i - 1] + midpoints), dtype=float)
        for j in range(steps):
            tau = taus[j]
            new = step(x, tau, h)
            work_in += float(tau @ (new[:2] - x[:2]))
            if damped:
                previous, power = power, float(model.damping_power(new))
                work_damp += 0.5 * h * (previous + power)
            x = new
        ys[i, :-2] = x
        ys[i, -2:] = work_in, work_damp
        if not np.all(np.isfinite(x)):
            raise _diverged(t_eval[i])
        if bar is not None:
            bar.update(t_eval[i] - t_eval[i - 1])
    return ys


def _rosenbrock_w(model: FlexArmModel, x0: np.ndarray,
                  torques_at: Callable[[np.ndarray], np.ndarray], t_eval: np.ndarray,
                  steps: int, method: RosenbrockW, bar) -> tuple[np.ndarray, int]:
    """A Rosenbrock-W method with ``W`` the linear elastic part (:data:`ROS34PW2`), stepped by
    :func:`_held_torque_steps`: on the compiled kernel (:func:`kernel.rosenbrock_period`)
    when available, else :func:`rosenbrock_step` on the numpy model."""
    if kernel.available():
        params = kernel.params(model)

        def step(x: np.ndarray, tau: np.ndarray, h: float) -> np.ndarray:
            return kernel.rosenbrock_period(x.reshape(1, -1), tau.reshape(1, 2), h, 1, method,
                                            params)[0]
    else:
        def step(x: np.ndarray, tau: np.ndarray, h: float) -> np.ndarray:
            return rosenbrock_step(model, x, tau, h, method)

    ys = _held_torque_steps(model, x0, torques_at, t_eval, steps, step, bar)
    return ys, len(method.b) * steps * (len(t_eval) - 1)


def rosenbrock_step(model: FlexArmModel, x: np.ndarray, tau: np.ndarray, h: float,
                    method: RosenbrockW | None = None) -> np.ndarray:
    """One step ``h`` of the Rosenbrock-W method `method` (default :data:`ROS34PW2`) from the
    state ``x (nx,)`` with ``tau`` held, ``W = [[0, I], [-M^-1 K, -M^-1 D]]`` (``M`` at ``x``),
    on the numpy model: the readable form of the compiled :func:`kernel.rosenbrock_period`.

    A stage's ``2 nq`` system reduces to the symmetric positive definite ``(M + h g D + (h
    g)^2 K) k_v = h (M f_v - K s_q - D s_v) - h g K r_q`` and ``k_q = r_q + h g k_v`` (``r_q =
    h (f_q + s_v)``, ``s = sum_j gamma_ij k_j``): one Cholesky factorisation a step and no
    inverse of ``M``."""
    import scipy.linalg

    method = ROS34PW2 if method is None else method
    nq, K, D = model.nq, model.K, model.D
    x = np.asarray(x, dtype=float)
    k = np.zeros((len(method.b), model.nx))
    gh = method.g * h
    M = model.mass_matrix(x[:nq])
    factor = scipy.linalg.cho_factor(M + gh * D + gh * gh * K)
    for st in range(len(method.b)):
        f = model.rhs(x + method.a[st] @ k[:-1], tau)
        s = method.gamma[st] @ k[:-1]
        r_q = h * (f[:nq] + s[nq:])
        k_v = scipy.linalg.cho_solve(factor, h * (M @ f[nq:] - K @ s[:nq] - D @ s[nq:])
                                     - gh * (K @ r_q))
        k[st, :nq] = r_q + gh * k_v
        k[st, nq:] = k_v
    return x + method.b @ k


def _fixed_step_compiled(model: FlexArmModel, x0: np.ndarray,
                         torques_at: Callable[[np.ndarray], np.ndarray], t_eval: np.ndarray,
                         steps: int, tab: Tableau, bar) -> tuple[np.ndarray, int]:
    """The fixed-step scheme on the compiled kernel, one call a step (on the Table 5 arm at
    the default step, 2.0 s of wall time a simulated second where stepping stage by stage in
    numpy on the same kernel's right-hand side took 10.5 s), by :func:`_held_torque_steps`."""
    params = kernel.params(model)

    def step(x: np.ndarray, tau: np.ndarray, h: float) -> np.ndarray:
        return kernel.rk_period(x.reshape(1, -1), tau.reshape(1, 2), h, 1, tab.a, tab.b,
                                params)[0]

    ys = _held_torque_steps(model, x0, torques_at, t_eval, steps, step, bar)
    return ys, len(tab.b) * steps * (len(t_eval) - 1)


def _single_rhs(model: FlexArmModel) -> Callable[[np.ndarray, np.ndarray], np.ndarray]:
    """``(x, tau) -> xdot`` for one state: the compiled kernel when available, else numpy."""
    if not kernel.available():
        return model.rhs
    params = kernel.params(model)

    def rhs(x: np.ndarray, tau: np.ndarray) -> np.ndarray:
        X = np.ascontiguousarray(x, dtype=float).reshape(1, -1)
        T = np.ascontiguousarray(tau, dtype=float).reshape(1, 2)
        return kernel.rhs_batch(X, T, params)[0]

    return rhs


def _state_jacobian(model: FlexArmModel, x: np.ndarray, tau: np.ndarray) -> np.ndarray:
    """``d rhs / d state`` for the implicit solvers: central differences of the compiled
    right-hand side, all ``2 nx`` evaluations in one batch (steps ``1e-6 max(1, |x_i|)``;
    about 1e-8 relative, ample for a Newton iteration, whose Jacobian sets only its
    convergence), or the numpy model's exact complex step without the kernel."""
    if not kernel.available():
        return model.linearize(x, tau)[0]
    nx = model.nx
    steps = 1e-6 * np.maximum(1.0, np.abs(x))
    X = np.concatenate([x + np.diag(steps), x - np.diag(steps)])
    T = np.broadcast_to(np.asarray(tau, dtype=float), (2 * nx, 2))
    F = kernel.rhs_batch(X, T, kernel.params(model))
    return ((F[:nx] - F[nx:]) / (2.0 * steps[:, None])).T


def _aug_jacobian(model: FlexArmModel, y: np.ndarray, tau: np.ndarray) -> np.ndarray:
    """Jacobian of the work-augmented right-hand side (:func:`_state_jacobian`)."""
    x = y[:-2]
    nq, nx = model.nq, model.nx
    A = _state_jacobian(model, x, tau)
    jac = np.zeros((nx + 2, nx + 2))
    jac[:nx, :nx] = A
    jac[nx, nq: nq + 2] = tau
    jac[nx + 1, nq:nx] = 2.0 * (model.D @ x[nq:])
    return jac


def _progress_bar(total: float, enabled: bool):
    if not enabled:
        return None
    from tqdm.auto import tqdm

    return tqdm(total=total, unit="s sim", bar_format="{l_bar}{bar}| {n:.3f}/{total:.3f} s "
                "[{elapsed}<{remaining}]", leave=False)


class FixedStepper:
    """Advances batches of arms by one control period ``dt`` (torque held constant).

    The environments' physics path: ``substeps`` steps a period of the method `scheme_name`:
    an explicit Runge-Kutta scheme of :data:`SCHEMES` (default :data:`DEFAULT_SCHEME`), sized
    by :func:`stable_substeps` unless given, or the linearly implicit :data:`ROS34PW2`, whose
    ``substeps`` must be given (L-stable, no stability bound sizes it; for a basis with stiff
    modes the step need not resolve). ``step`` takes ``states (B, nx)`` and ``torques (B, 2)``
    and returns the new states (a new array; the input is not modified). Each arm is
    integrated independently, so a batch gives bit-identical results to stepping its arms one
    by one, serial or threaded: :func:`kernel.rk_period` (:func:`kernel.rosenbrock_period`)
    runs a few arms on its scalar specialisation and larger batches in blocks of
    :func:`kernel.lanes_for` arms (SIMD across arms, the same arithmetic), each
    specialisation compiled on first use.
    """

    def __init__(self, model: FlexArmModel, dt: float, substeps: int | None = None,
                 omega_h: float | None = None, scheme_name: str = DEFAULT_SCHEME):
        if not (np.isfinite(dt) and dt > 0):
            raise ValueError(f"dt must be a positive number of seconds, got {dt!r}")
        self.model = model
        self.dt = float(dt)
        if substeps and not 1 <= substeps <= MAX_SUBSTEPS:
            raise ConfigError(f"must be between 1 and {MAX_SUBSTEPS} "
                              "(flexarm_env.limits.MAX_SUBSTEPS)", "substeps", substeps)
        self.scheme = fixed_step_method(scheme_name)
        self.implicit = isinstance(self.scheme, RosenbrockW)
        if self.implicit and not substeps:
            raise ConfigError(f"must be given for the {self.scheme.name} integrator: it is "
                              "L-stable, so no stability bound sizes its step, only the "
                              "accuracy wanted", "substeps", substeps)
        self.substeps = (int(substeps) if substeps
                         else stable_substeps(model, dt, omega_h, scheme_name))
        self._params = kernel.params(model) if kernel.available() else None
        #: Batches at least this large are split over ``threads`` threads.
        self.parallel_min_batch = 64
        self.threads = max(1, min(4, os.cpu_count() or 1))
        self._executor = None

    def step(self, states: np.ndarray, torques: np.ndarray) -> np.ndarray:
        """New states ``(B, nx)`` one period later (compiled kernel when available)."""
        if self._params is None:
            return self._numpy_period(states, torques)
        X = np.ascontiguousarray(states, dtype=float)
        T = np.ascontiguousarray(np.broadcast_to(torques, (X.shape[0], 2)), dtype=float)
        if X.shape[0] < self.parallel_min_batch or self.threads < 2:
            return self.period(X, T)
        # The compiled kernels release the GIL: split the batch over threads.
        chunks = np.array_split(np.arange(X.shape[0]), self.threads)
        futures = [self._pool().submit(self.period, X[c], T[c]) for c in chunks]
        return np.concatenate([f.result() for f in futures])

    def period(self, X: np.ndarray, T: np.ndarray, lanes: int | None = None) -> np.ndarray:
        """The compiled period of ``X (B, nx)``, ``T (B, 2)`` (C-contiguous float64) in
        blocks of `lanes` arms (default :func:`kernel.lanes_for`), in this thread."""
        if self.implicit:
            return kernel.rosenbrock_period(X, T, self.dt, self.substeps, self.scheme,
                                            self._params, lanes)
        return kernel.rk_period(X, T, self.dt, self.substeps, self.scheme.a, self.scheme.b,
                                self._params, lanes)

    def _numpy_period(self, states: np.ndarray, torques: np.ndarray) -> np.ndarray:
        """The period on the numpy model (no compiled kernel)."""
        if not self.implicit:
            return rk_step(self.model, states, torques, self.dt, self.substeps,
                           self.scheme.name)
        X = np.array(states, dtype=float, ndmin=2)
        T = np.broadcast_to(np.asarray(torques, dtype=float), (X.shape[0], 2))
        h = self.dt / self.substeps
        for b in range(X.shape[0]):
            for _ in range(self.substeps):
                X[b] = rosenbrock_step(self.model, X[b], T[b], h, self.scheme)
        return X.reshape(np.shape(states))

    def _pool(self):
        if self._executor is None:
            from concurrent.futures import ThreadPoolExecutor

            self._executor = ThreadPoolExecutor(max_workers=self.threads)
        return self._executor

    def __getstate__(self):
        state = self.__dict__.copy()
        state["_executor"] = None
        return state
