"""Explicit Runge-Kutta steps stabilised along the imaginary axis, against the env's RK8.

The env's step count is set by its fastest mode (140 Hz): RK8 needs 4 steps a 10 ms period
(48 right-hand sides) for its accuracy and 2 for its stability. A method whose stability
polynomial is designed for oscillations could take fewer right-hand sides a period: this
prototype builds, for ``s`` stages, the polynomial ``R(z) = sum_k g_k z^k`` with ``g_k = 1 / k!``
up to ``k = 4`` (fourth order on linear oscillations) and the rest chosen (Nelder-Mead, then
BFGS, from 20 starts) to minimise its error against ``exp(iy)`` on ``[0, y_band]`` (the modes
a 10 ms controller acts on, up to 50 Hz) while ``|R(iy)| <= 1`` on ``[0, y_stable]`` (the
fastest mode), and realises it in Jameson's form ``Y_j = y + a_j h f(Y_{j-1})``, which
reproduces any such polynomial with ``s`` right-hand sides but is second order on a nonlinear
problem. Each is then timed and measured by ``benchmarks/substeps.py`` (the env's ``reach``
and ``suppress`` LQR episodes against DOP853 at rtol 1e-11 on the same model, and the undamped
energy drift)::

    python benchmarks/stabilised_rk.py [--design 12:1.6:4.6:2 ...] [--control]

``--design S:Y_BAND:Y_STABLE:SUBSTEPS`` (``y = omega h``). Measured (2026-12-25,
FlexArm2BT-v0): 12 stages at 2 steps a period (24 right-hand sides, band error 1.8e-8 a step
up to 50 Hz, stable to 146 Hz) err by 1.1e-3 rad on ``reach``'s joints and 0.12 rad on
``suppress``'s, 22 % of the tip's out-of-plane peak, and drift 7.5e-2 of the elastic energy in
5 s, where RK8 at 2 steps (the same 24) errs by 4.8e-7 and 4.4e-4 rad, 0.18 % and 1.3e-3: the
rigid-elastic coupling is nonlinear, and the method's second nonlinear order, not its linear
accuracy, sets the error (8 stages give the same joint errors). ``--control`` shows it alone:
RK4's own polynomial in Jameson's form errs by 3.7e-3 rad on ``suppress``'s joints at 12 steps
a period and 8.8e-4 at 24 (second order), classical RK4 by 2.0e-4 and 6.2e-6. An explicit step
for this arm needs a high nonlinear order as well, which RK8 has.
"""

from __future__ import annotations

import argparse
import math
from dataclasses import dataclass

import numpy as np
import scipy.optimize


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
    parser.add_argument("--env", default="FlexArm2BT-v0")
    args = parser.parse_args(argv)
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
    return substeps.main(["--env", args.env, "--runs", *runs])


if __name__ == "__main__":
    raise SystemExit(main())
