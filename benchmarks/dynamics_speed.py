"""Wall time per simulated second of the coupled model, on each integration path.

Prints, for the Table 3 arm (space frame, bending-torsion, as the paper states it) and the
Table 5 arm (plane frame): the full FE model at 5 and 10 elements a link on the reference path
(``solve_ivp``; DOP853 by default, which beats Radau on these undamped models because their
kHz element modes are excited and must be resolved by any method), and the modally reduced
model on the fixed-step RK4 path the environments use (one arm, 10 ms control periods).
Medians of ``--repeats`` runs; the real-time factor is simulated seconds per wall second.

    python benchmarks/dynamics_speed.py [--duration 0.5] [--repeats 3] [--method Radau]
"""

from __future__ import annotations

import argparse
import statistics
import time
from pathlib import Path

from _blas import add_threads_option, apply_threads

CONFIGS = Path(__file__).resolve().parents[1] / "configs"
REDUCED = {"inplane": 2, "outplane": 1, "torsion": 1}


def time_reference(model, duration: float, repeats: int, method: str) -> tuple[float, int]:
    from flexarm_env.dynamics.integrate import simulate

    walls, nfev = [], 0
    for _ in range(repeats):
        traj = simulate(model, duration, method=method, rtol=1e-6, atol=1e-9)
        walls.append(traj.wall_time)
        nfev = traj.nfev
    return statistics.median(walls) / duration, nfev


def time_fixed_step(model, duration: float, repeats: int) -> tuple[float, int]:
    import numpy as np

    from flexarm_env.dynamics.integrate import FixedStepper, initial_state
    stepper = FixedStepper(model, 0.01)
    steps = int(round(duration / 0.01))
    torque = np.array([[0.02, -0.01]])
    x0 = initial_state(model)[None]
    stepper.step(x0, torque)  # compile / warm up
    walls = []
    for _ in range(repeats):
        x = x0
        start = time.perf_counter()
        for _ in range(steps):
            x = stepper.step(x, torque)
        walls.append(time.perf_counter() - start)
    return statistics.median(walls) / duration, stepper.substeps


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--duration", type=float, default=0.5, help="simulated seconds a run")
    parser.add_argument("--repeats", type=int, default=3, help="runs a case (median)")
    parser.add_argument("--method", default="DOP853", help="solve_ivp method of the reference")
    add_threads_option(parser)
    args = parser.parse_args(argv)
    apply_threads(parser, args.threads)

    from flexarm_env.config import load_config
    from flexarm_env.dynamics.model import FlexArmModel

    print(f"{'case':44s} {'wall s / sim s':>15s} {'x real time':>12s}  notes")
    for name in ("paper_table3", "paper_table5"):
        cfg = load_config(CONFIGS / f"{name}.yaml")
        for n in (5, 10):
            model = FlexArmModel(cfg, elements_per_link=n, modes=None)
            per_s, nfev = time_reference(model, args.duration, args.repeats, args.method)
            label = f"{name} full, {n} el/link, {args.method}"
            print(f"{label:44s} {per_s:15.4g} {1 / per_s:12.3g}"
                  f"  nq={model.nq}, nfev={nfev}")
        model = FlexArmModel(cfg, modes=REDUCED)
        per_s, substeps = time_fixed_step(model, args.duration, args.repeats)
        print(f"{name + ' reduced, RK4 fixed step, 1 arm':44s} {per_s:15.4g} {1 / per_s:12.3g}"
              f"  nq={model.nq}, {substeps} substeps / 10 ms")


if __name__ == "__main__":
    main()
