"""The env's fixed-step schemes against the exact solution of the same reduced model.

For each registered env arm: a 3 s ``reach`` episode under full-state LQR and a 3 s
``suppress`` episode (``tests/full_model_reference.py`` records the torques) are replayed
(torque held a period) with ``FixedStepper`` (scheme and substeps a period) and with DOP853 at
rtol 1e-11 on the same reduced model, which isolates the integrator's error from the model's.
Printed: the largest joint-angle error and each tip quantity's largest error over its peak.
Then the energy drift with damping and gravity off and no input, from the released
``suppress`` start, over 5 s, relative to the initial elastic energy.

    python benchmarks/substeps.py [--env FlexArm2BT-v0] [--runs rk8:2 rk8:3 rk8:4 rk4:18 rk4:12
        ros34pw2:4]

(``ros34pw2``, the linearly implicit Rosenbrock-W method, takes 4 right-hand sides and one
Cholesky factorisation a substep.)
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

LABELS = ("tip x", "tip y", "tip z", "inplane 1", "inplane 2", "outplane 1", "outplane 2",
          "twist 1", "twist 2")


def exact_run(model, x0, torques, dt):
    from scipy.integrate import solve_ivp

    from flexarm_env.dynamics.integrate import _single_rhs

    rhs = _single_rhs(model)
    states = [np.asarray(x0, dtype=float)]
    for tau in torques:
        sol = solve_ivp(lambda t, y, tau=tau: rhs(y, tau), (0.0, dt), states[-1],
                        method="DOP853", rtol=1e-11, atol=1e-13)
        states.append(sol.y[:, -1])
    return np.array(states)


def fixed_run(model, x0, torques, dt, substeps, scheme_name):
    from flexarm_env.dynamics.integrate import FixedStepper

    stepper = FixedStepper(model, dt, substeps=substeps, scheme_name=scheme_name)
    x = np.asarray(x0, dtype=float)[None].copy()
    states = [x[0]]
    start = time.perf_counter()
    for tau in torques:
        x = stepper.step(x, np.asarray(tau, dtype=float)[None])
        states.append(x[0])
    return np.array(states), (time.perf_counter() - start) / len(torques)


def energy_drift(model, x0, dt, substeps, scheme_name, duration=5.0):
    """``max |E(t) - E(0)| / E_elastic(0)`` of the undamped, unforced, gravity-free arm."""
    from flexarm_env.dynamics.integrate import FixedStepper
    from flexarm_env.dynamics.model import FlexArmModel

    cfg = model.config.replace(gravity=(0.0, 0.0, 0.0), damping={})
    free = FlexArmModel(cfg)
    stepper = FixedStepper(free, dt, substeps=substeps, scheme_name=scheme_name)
    x = np.asarray(x0, dtype=float)[None].copy()
    e0 = free.energies(x)
    elastic0 = float(e0.elastic[0])
    drift = 0.0
    for _ in range(int(round(duration / dt))):
        x = stepper.step(x, np.zeros((1, 2)))
        drift = max(drift, abs(float(free.energies(x).total[0] - e0.total[0])))
    return drift / elastic0


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--env", default="FlexArm2BT-v0")
    parser.add_argument("--runs", nargs="+", default=["rk8:2", "rk8:3", "rk8:4", "rk4:18",
                                                      "rk4:12"],
                        help="SCHEME:SUBSTEPS pairs (schemes: flexarm_env.dynamics.integrate."
                             "FIXED_STEP_METHODS)")
    args = parser.parse_args(argv)
    from flexarm_env.dynamics.integrate import FIXED_STEP_METHODS, fixed_step_method

    runs = []
    for run in args.runs:
        name, _, n = run.partition(":")
        if name not in FIXED_STEP_METHODS or not n.isdigit() or int(n) < 1:
            parser.error(f"--runs takes SCHEME:SUBSTEPS with a scheme of "
                         f"{', '.join(FIXED_STEP_METHODS)} and a positive count, got {run!r}")
        runs.append((name, int(n)))

    import gymnasium as gym
    from full_model_reference import outputs, record_episode

    import flexarm_env  # noqa: F401

    env = gym.make(args.env).unwrapped
    print(f"{args.env}: default {env.core.stepper.substeps} {env.core.stepper.scheme.name} "
          f"substeps, fastest mode "
          f"{env.core.omega_max / (2 * np.pi):.1f} Hz")
    for task, seed in (("reach", 3), ("suppress", 4)):
        torques, _, _, model, x0 = record_episode(args.env, task, seed, 3.0)
        dt = env.dt
        ref = outputs(model, exact_run(model, x0, torques, dt))
        peak = np.abs(ref[:, 2:]).max(axis=0)
        shown = peak > 0
        print(f"\n{task} (seed {seed}), error of the fixed-step scheme against DOP853 on the "
              "same model [joint: rad; others: % of peak]")
        print(f"{'scheme':>6} {'substeps':>8} {'rhs':>4} {'us/period':>9} {'joint':>8} "
              + " ".join(f"{name:>10}" for name, s in zip(LABELS, shown, strict=True) if s))
        for name, n in runs:
            states, seconds = fixed_run(model, x0, torques, dt, n, name)
            err = np.abs(outputs(model, states) - ref).max(axis=0)
            rel = 100 * err[2:][shown] / peak[shown]
            rhs = n * len(fixed_step_method(name).b)
            print(f"{name:>6} {n:>8} {rhs:>4} {1e6 * seconds:>9.0f} {err[:2].max():>8.1e} "
                  + " ".join(f"{r:>10.3f}" for r in rel))
        if task == "suppress":
            print("\nundamped, unforced, no gravity, 5 s from the released start: "
                  "max |E - E0| / E_elastic(0)")
            for name, n in runs:
                print(f"{name:>6} {n:>3} substeps: "
                      f"{energy_drift(model, x0, dt, n, name):.2e}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
