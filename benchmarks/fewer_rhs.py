"""Explicit steps that would take fewer right-hand sides a period than the env's RK8.

The env's step count is set by its fastest mode (140 Hz): RK8 needs 4 steps a 10 ms period
(48 right-hand sides) for its accuracy and 2 for its stability. Two ways to take fewer, each
timed and measured by ``benchmarks/substeps.py`` (the env's ``reach`` and ``suppress`` LQR
episodes against DOP853 at rtol 1e-11 on the same model, and, for the tableaux, the undamped
energy drift)::

    python benchmarks/fewer_rhs.py [--design 12:1.6:4.6:2 ...] [--control]
        [--lawson rk8:2 --lawson rk4:8 ...]

**A stability polynomial designed for oscillations** (``--design S:Y_BAND:Y_STABLE:SUBSTEPS``,
``y = omega h``): for ``s`` stages, ``R(z) = sum_k g_k z^k`` with ``g_k = 1 / k!`` up to ``k =
4`` (fourth order on linear oscillations) and the rest chosen (Nelder-Mead, then BFGS, from 20
starts) to minimise its error against ``exp(iy)`` on ``[0, y_band]`` (the modes a 10 ms
controller acts on, up to 50 Hz) while ``|R(iy)| <= 1`` on ``[0, y_stable]`` (the fastest
mode), realised in Jameson's form ``Y_j = y + a_j h f(Y_{j-1})``, which reproduces any such
polynomial with ``s`` right-hand sides but is second order on a nonlinear problem. Measured
(2026-12-25, FlexArm2BT-v0): 12 stages at 2 steps a period (24 right-hand sides, band error
1.8e-8 a step up to 50 Hz, stable to 146 Hz) err by 1.1e-3 rad on ``reach``'s joints and 0.12
rad on ``suppress``'s, 22 % of the tip's out-of-plane peak, and drift 7.5e-2 of the elastic
energy in 5 s, where RK8 at 2 steps (the same 24) errs by 4.8e-7 and 4.4e-4 rad, 0.18 % and
1.3e-3: the rigid-elastic coupling is nonlinear, and the method's second nonlinear order, not
its linear accuracy, sets the error (8 stages give the same joint errors). ``--control`` shows
it alone: RK4's own polynomial in Jameson's form errs by 3.7e-3 rad on ``suppress``'s joints
at 12 steps a period and 8.8e-4 at 24 (second order), classical RK4 by 2.0e-4 and 6.2e-6.

**Lawson's integrating factor** (``--lawson SCHEME:SUBSTEPS``, a numpy prototype): the linear
elastic part ``W = [[0, I], [-M^-1 K, -M^-1 D]]`` at each step's start propagated exactly
(``expm``) and the rest of the right-hand side by the scheme's tableau, so that the elastic
modes no longer bound the step. Measured (2026-12-25): RK8's tableau at 1 step a period (12
right-hand sides) diverges on ``reach`` (step 104) and errs by 0.10 rad on ``suppress``'s
joints; at 2 (24) by 5.5e-5 and 3.2e-4 rad and 11.5 % and 0.05 % of link 2's twist (plain RK8
at 2: 4.8e-7 and 4.4e-4 rad, 1.7 % and 5.2 %); RK4's at 8 (32) by 1.4e-4 and 3.2e-4 rad. The
configuration-dependent mass matrix and the stiffening keep the elastic frequencies in the
remainder, so it gains no step over RK8.

An explicit step for this arm needs a high nonlinear order and a step that resolves the
elastic modes, which RK8 at 4 has.
"""

from __future__ import annotations

import argparse
import math
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import scipy.optimize

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))


@dataclass(frozen=True)
class Design:
    stages: int
    y_band: float
    y_stable: float
    substeps: int

    @property
    def name(self) -> str:
        return f"j{self.stages}"


def _design(text: str) -> Design:
    try:
        s, band, stable, n = text.split(":")
        d = Design(int(s), float(band), float(stable), int(n))
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected S:Y_BAND:Y_STABLE:SUBSTEPS, got {text!r}") from None
    if d.stages < 5 or d.substeps < 1 or not 0 < d.y_band < d.y_stable:
        raise argparse.ArgumentTypeError(
            f"need at least 5 stages, a positive substep count and 0 < Y_BAND < Y_STABLE, "
            f"got {text!r}")
    return d


def polynomial(c: np.ndarray, y: np.ndarray) -> np.ndarray:
    """``R(iy)`` of the coefficients ``c``."""
    z = 1j * y
    return sum(ck * z ** k for k, ck in enumerate(c))


def stability_polynomial(d: Design, starts: int = 20, seed: int = 0) -> np.ndarray:
    """Coefficients ``g_0..g_s`` (:func:`polynomial`) of the design's optimised polynomial."""
    fixed = np.array([1.0 / math.factorial(k) for k in range(5)])
    band = np.linspace(0.0, d.y_band, 200)
    stable = np.linspace(0.0, d.y_stable, 800)

    def objective(x):
        c = np.concatenate([fixed, x])
        error = np.abs(polynomial(c, band) - np.exp(1j * band))
        excess = np.maximum(np.abs(polynomial(c, stable)) - 1.0, 0.0)
        return np.sum(error ** 8) ** (1 / 8) + 1e3 * np.sum(excess ** 2)

    rng = np.random.default_rng(seed)
    taylor = np.array([1.0 / math.factorial(k) for k in range(5, d.stages + 1)])
    best = None
    for trial in range(starts):
        x = taylor * (1 + 0.5 * rng.standard_normal(taylor.size)) if trial else taylor.copy()
        res = scipy.optimize.minimize(objective, x, method="Nelder-Mead",
                                      options={"maxiter": 20000, "xatol": 1e-12,
                                               "fatol": 1e-14})
        res = scipy.optimize.minimize(objective, res.x, method="BFGS")
        if best is None or res.fun < best.fun:
            best = res
    return np.concatenate([fixed, best.x])


def jameson_tableau(name: str, c: np.ndarray):
    """The explicit tableau of Jameson's form for the polynomial ``c``: ``a`` with only its
    subdiagonal, ``a[j, j - 1] = c[s - j + 1] / c[s - j]``, and ``b = c[1] e_s``."""
    from flexarm_env.dynamics.integrate import Tableau

    s = c.size - 1
    a = np.zeros((s, s))
    b = np.zeros(s)
    b[-1] = c[1] / c[0]
    for j in range(1, s):
        a[j, j - 1] = c[s - j + 1] / c[s - j]
    return Tableau(name, a, b, a.sum(axis=1), order=2, omega_h=1.0, damped_omega_h=1.0,
                   max_omega_h=1.0, stability=1.0)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--design", type=_design, action="append", default=None,
                        help="S:Y_BAND:Y_STABLE:SUBSTEPS (repeatable; default 8:1.6:4.6:2 and "
                             "12:1.6:4.6:2)")
    parser.add_argument("--control", action="store_true",
                        help="also RK4's own polynomial in Jameson's form against classical "
                             "RK4, at 12 and 24 steps a period: the nonlinear order alone")
    parser.add_argument("--lawson", type=_lawson, action="append", default=[],
                        help="SCHEME:SUBSTEPS of Lawson's integrating factor on that tableau "
                             "(rk4, rk8; repeatable)")
    parser.add_argument("--env", default="FlexArm2BT-v0")
    args = parser.parse_args(argv)
    if args.lawson and args.design is None and not args.control:
        return lawson_runs(args.env, args.lawson)
    designs = args.design or [_design("8:1.6:4.6:2"), _design("12:1.6:4.6:2")]
    if len({d.name for d in designs}) != len(designs):
        parser.error("give each stage count once")

    import substeps

    from flexarm_env.dynamics import integrate

    runs = ["rk8:4", "rk8:2"]
    for d in designs:
        c = stability_polynomial(d)
        tab = jameson_tableau(d.name, c)
        band = np.linspace(0.0, d.y_band, 200)
        stable = np.linspace(0.0, d.y_stable, 800)
        print(f"{d.name}: {d.stages} stages, {d.substeps} a period; error a step on "
              f"[0, {d.y_band}]: {np.abs(polynomial(c, band) - np.exp(1j * band)).max():.2e}, "
              f"max |R| on [0, {d.y_stable}]: {np.abs(polynomial(c, stable)).max():.6f}")
        # A prototype: registered for this process only, so that substeps.py can run it.
        integrate.SCHEMES[d.name] = tab
        runs.append(f"{d.name}:{d.substeps}")
    if args.control:
        taylor = np.array([1.0 / math.factorial(k) for k in range(5)])
        integrate.SCHEMES["jrk4"] = jameson_tableau("jrk4", taylor)
        runs += ["rk4:12", "jrk4:12", "rk4:24", "jrk4:24"]
    integrate.FIXED_STEP_METHODS = (*integrate.SCHEMES, integrate.ROS34PW2.name)
    status = substeps.main(["--env", args.env, "--runs", *runs])
    return lawson_runs(args.env, args.lawson) if args.lawson else status


def _lawson(text: str) -> tuple[str, int]:
    name, _, n = text.partition(":")
    if name not in ("rk4", "rk8") or not n.isdigit() or int(n) < 1:
        raise argparse.ArgumentTypeError(f"expected rk4:N or rk8:N, N >= 1, got {text!r}")
    return name, int(n)


def lawson_period(model, rhs, x: np.ndarray, dt: float, substeps: int, tableau) -> np.ndarray:
    """One period of Lawson's integrating-factor method on `tableau` (an explicit
    :class:`~flexarm_env.dynamics.integrate.Tableau`) in `substeps` steps, ``W`` the linear
    elastic part at each step's start (``basis_tracking.lawson_step``)."""
    from basis_tracking import lawson_step, linear_elastic_jacobian

    h = dt / substeps
    for _ in range(substeps):
        x = lawson_step(rhs, linear_elastic_jacobian(model, x), x, h, tableau)
    return x


def lawson_runs(env_id: str, runs: list[tuple[str, int]]) -> int:
    """Replay the two episodes with each Lawson run and print its errors against DOP853."""
    import gymnasium as gym
    from full_model_reference import outputs, record_episode
    from substeps import LABELS, exact_run

    import flexarm_env  # noqa: F401
    from flexarm_env.dynamics.integrate import _single_rhs, scheme

    dt = gym.make(env_id).unwrapped.dt
    for task, seed in (("reach", 3), ("suppress", 4)):
        torques, _, _, model, x0 = record_episode(env_id, task, seed, 3.0)
        ref = outputs(model, exact_run(model, x0, torques, dt))
        peak = np.abs(ref[:, 2:]).max(axis=0)
        shown = peak > 0
        rhs = _single_rhs(model)
        print(f"\n{task} (seed {seed}), Lawson against DOP853 on the same model [joint: rad; "
              "others: % of peak]")
        print(f"{'scheme':>10} {'substeps':>8} {'rhs':>4} {'joint':>8} "
              + " ".join(f"{name:>10}" for name, s in zip(LABELS, shown, strict=True) if s))
        for name, n in runs:
            tab = scheme(name)
            states = [np.asarray(x0, dtype=float)]
            for tau in torques:
                x = lawson_period(model, lambda y, tau=tau, f=rhs: f(y, tau), states[-1], dt,
                                  n, tab)
                if not np.isfinite(x).all():
                    break
                states.append(x)
            label = f"lawson-{name}"
            if len(states) <= len(torques):
                print(f"{label:>10} {n:>8} {n * tab.b.size:>4} diverged at step {len(states)}")
                continue
            err = np.abs(outputs(model, np.array(states)) - ref).max(axis=0)
            rel = 100 * err[2:][shown] / peak[shown]
            print(f"{label:>10} {n:>8} {n * tab.b.size:>4} {err[:2].max():>8.1e} "
                  + " ".join(f"{r:>10.3f}" for r in rel))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
