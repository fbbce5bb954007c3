"""Wall time per simulated second of the coupled model, on each integration path.

Prints, for the Table 3 arm (space frame, bending-torsion, as the paper states it) and the
Table 5 arm (plane frame): the full FE model at 5 and 10 elements a link on the reference path
(``solve_ivp``; DOP853 by default, which beats Radau on these undamped models because their
kHz element modes are excited and must be resolved by any method), and two modally reduced
models on the fixed-step path the environments use (one arm, 10 ms control periods; each
scheme of ``--schemes``, default RK8 and RK4): the
accuracy default ``ModalReduction()`` (5 in-plane, 5 out-of-plane, 1 torsion mode a link) and
the fast ``flexarm simulate --modes reduced`` model (2, 2, 1); and the default env arm
(``configs/flexarm2bt_v0.yaml``, its own 2, 1, 1 modes, damped) on the same path.
Medians of ``--repeats`` runs; the real-time factor is simulated seconds per wall second.

    python benchmarks/dynamics_speed.py [--duration 0.5] [--repeats 3] [--method Radau]
        [--schemes rk8 rk4] [--no-full] [--analysis-only]

Last, the analysis path (``simulate``, what ``flexarm simulate`` runs) on the Table 5 arm's
full FE model against its own converged solution over at least 1 s, with Exudyn's figure.
"""

from __future__ import annotations

import argparse
import statistics
import time
from pathlib import Path

from _blas import add_threads_option, apply_threads

CONFIGS = Path(__file__).resolve().parents[1] / "configs"


def time_reference(model, duration: float, repeats: int, method: str) -> tuple[float, int]:
    from flexarm_env.dynamics.integrate import simulate

    walls, nfev = [], 0
    for _ in range(repeats):
        traj = simulate(model, duration, method=method, rtol=1e-6, atol=1e-9)
        walls.append(traj.wall_time)
        nfev = traj.nfev
    return statistics.median(walls) / duration, nfev


def fixed_step_cases(model, duration: float, repeats: int, scheme_name: str
                     ) -> list[tuple[str, float, int, float]]:
    """Time the fixed-step path of `scheme_name` at the library's substeps (the scheme's
    ``omega h`` bound at rest) and, for the environments' scheme, at their rule
    (:func:`flexarm_env.envs.physics.auto_substeps`, which also bounds the fastest mode over
    elbow angles), each with its accuracy.

    Returns ``(label, wall s per simulated s, substeps, error)`` rows, the error being the
    largest tip-deflection difference from a DOP853 run of the same model (rtol 1e-11) over
    ``duration``, relative to the peak deflection.
    """
    import numpy as np

    from flexarm_env.dynamics.integrate import (
        DEFAULT_SCHEME,
        FixedStepper,
        initial_state,
        simulate,
        stable_substeps,
    )
    from flexarm_env.dynamics.kinematics import tip_deflections
    from flexarm_env.envs.physics import (
        QuasiStaticShape,
        auto_substeps,
        max_frequency_over_elbow_angles,
    )

    dt = 0.01
    steps = int(round(duration / dt))
    torque = np.array([[0.02, -0.01]])
    x0 = initial_state(model)[None]
    ref = simulate(model, steps * dt, x0=x0[0], torque=lambda t: torque[0], method="DOP853",
                   rtol=1e-11, atol=1e-13, dt_out=dt)

    def deflections(states):
        d = tip_deflections(model, states[:, : model.nq])
        return np.stack(d.inplane + d.outplane, axis=1)

    d_ref = deflections(ref.states)
    omega_max = max_frequency_over_elbow_angles(model, QuasiStaticShape(model))
    rows = []
    cases = [("library substeps", stable_substeps(model, dt, scheme_name=scheme_name))]
    if scheme_name == DEFAULT_SCHEME:
        cases.append(("env substeps", auto_substeps(model, dt, omega_max)))
    for label, substeps in cases:
        stepper = FixedStepper(model, dt, substeps=substeps, scheme_name=scheme_name)
        stepper.step(x0, torque)  # compile / warm up
        walls = []
        for _ in range(repeats):
            x, states = x0, [x0[0]]
            start = time.perf_counter()
            for _ in range(steps):
                x = stepper.step(x, torque)
                states.append(x[0])
            walls.append(time.perf_counter() - start)
        error = np.abs(deflections(np.array(states)) - d_ref).max() / np.abs(d_ref).max()
        rows.append((label, statistics.median(walls) / duration, substeps, float(error)))
    return rows


def print_fixed_step(name: str, model, args) -> None:
    """One row per substep rule of :func:`fixed_step_cases`."""
    for scheme_name in args.schemes:
        for label, per_s, substeps, error in fixed_step_cases(model, args.duration,
                                                              args.repeats, scheme_name):
            case = f"{name}, {scheme_name}, {label}"
            print(f"{case:60s} {per_s:15.4g} {1 / per_s:12.3g}"
                  f"  nq={model.nq}, {substeps} substeps / 10 ms, deflection error"
                  f" {error:.1e} of peak")


#: Exudyn's wall time a simulated second on the paper's Table 5 case (generalized-alpha,
#: 16 elements a link, 0.1 ms steps, one core), at 0.1 % of the peak tip deflection against
#: its own converged solution: the anchor the analysis path is measured against.
EXUDYN_WALL_PER_S = 0.74


def analysis_path(duration: float, repeats: int) -> None:
    """``simulate`` on the paper's Table 5 arm as ``flexarm simulate configs/paper_table5.yaml``
    builds it (full FE model, 4 elements a link, undamped), each method against the same
    model's converged solution (DOP853 at rtol 1e-10): wall time a simulated second and the
    largest in-plane tip deflection error over its peak, worst link."""
    import numpy as np

    from flexarm_env.analysis.run import default_method
    from flexarm_env.config import load_config
    from flexarm_env.dynamics.integrate import simulate
    from flexarm_env.dynamics.kinematics import tip_deflections
    from flexarm_env.dynamics.model import FlexArmModel

    model = FlexArmModel(load_config(CONFIGS / "paper_table5.yaml"))

    def inplane(traj):
        d = tip_deflections(model, traj.states[:, : model.nq])
        return np.stack([d.inplane[0], d.inplane[1]])

    want = inplane(simulate(model, duration, method="DOP853", rtol=1e-10, atol=1e-12))
    print(f"\nAnalysis path, paper_table5 (full FE, nq={model.nq}, {duration:g} s), against its "
          f"converged solution; Exudyn: {EXUDYN_WALL_PER_S} s / sim s at 0.1 %")
    cases = [("DOP853 rtol 1e-6", dict(method="DOP853", rtol=1e-6, atol=1e-9), 1),
             ("Radau rtol 1e-6 (the old default)", dict(method="Radau", rtol=1e-6, atol=1e-9), 1),
             (f"{default_method(model)} at its default substeps (the default)",
              dict(method=default_method(model)), repeats),
             ("rk8, 4 substeps / ms", dict(method="rk8", substeps=4), repeats),
             ("rk8, 3 substeps / ms", dict(method="rk8", substeps=3), repeats),
             ("rk4, 6 substeps / ms", dict(method="rk4", substeps=6), repeats)]
    simulate(model, 0.01, method="rk8")  # compile
    for label, kwargs, runs in cases:
        walls = []
        for _ in range(runs):
            traj = simulate(model, duration, **kwargs)
            walls.append(traj.wall_time)
        got = inplane(traj)
        error = float((np.abs(got - want).max(axis=1) / np.abs(want).max(axis=1)).max())
        per_s = statistics.median(walls) / duration
        print(f"  {label:58s} {per_s:15.4g} {1 / per_s:12.3g}  {100 * error:.4f} % of peak, "
              f"{per_s / EXUDYN_WALL_PER_S:.2f}x Exudyn's time, {traj.nfev} rhs")


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--duration", type=float, default=0.5, help="simulated seconds a run")
    parser.add_argument("--repeats", type=int, default=3, help="runs a case (median)")
    parser.add_argument("--method", default="DOP853", help="solve_ivp method of the reference")
    parser.add_argument("--schemes", nargs="+", default=["rk8", "rk4"],
                        help="fixed-step schemes (flexarm_env.dynamics.integrate.SCHEMES)")
    parser.add_argument("--no-full", action="store_true",
                        help="skip the full FE models on the reference path")
    parser.add_argument("--analysis-only", action="store_true",
                        help="only the analysis path on the Table 5 arm against Exudyn")
    add_threads_option(parser)
    args = parser.parse_args(argv)
    apply_threads(parser, args.threads)
    from flexarm_env.dynamics.integrate import SCHEMES

    unknown = [name for name in args.schemes if name not in SCHEMES]
    if unknown:
        parser.error(f"--schemes: unknown {', '.join(unknown)}; known: {', '.join(SCHEMES)}")

    from flexarm_env.analysis.run import REDUCED
    from flexarm_env.config import ModalReduction, load_config
    from flexarm_env.dynamics.model import FlexArmModel
    from flexarm_env.envs.settings import load_env_config

    reductions = {"default 5,5,1 modes": ModalReduction(), "fast 2,2,1 modes": REDUCED}
    if args.analysis_only:
        analysis_path(max(args.duration, 1.0), args.repeats)
        return

    print(f"{'case':60s} {'wall s / sim s':>15s} {'x real time':>12s}  notes")
    for name in ("paper_table3", "paper_table5"):
        cfg = load_config(CONFIGS / f"{name}.yaml")
        for n in () if args.no_full else (5, 10):
            model = FlexArmModel(cfg, elements_per_link=n, modes=None)
            per_s, nfev = time_reference(model, args.duration, args.repeats, args.method)
            label = f"{name} full, {n} el/link, {args.method}"
            print(f"{label:60s} {per_s:15.4g} {1 / per_s:12.3g}"
                  f"  nq={model.nq}, nfev={nfev}")
        for reduction, modes in reductions.items():
            model = FlexArmModel(cfg.with_discretization(modes=modes))
            print_fixed_step(f"{name} {reduction}", model, args)
    arm, _ = load_env_config()
    print_fixed_step("flexarm2bt_v0 (env arm, its modes)", FlexArmModel(arm), args)
    analysis_path(max(args.duration, 1.0), args.repeats)


if __name__ == "__main__":
    main()
