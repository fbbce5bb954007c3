"""``flexarm simulate``: run a config's torque profiles and write the time series, a summary
and plots."""

from __future__ import annotations

import argparse
import sys
import time
from typing import Any

DESCRIPTION = """\
Simulate the two-link flexible arm of CONFIG (coupled rigid-flexible Lagrangian dynamics) from
the config's initial state under its joint torque profiles, and write into DIR:

  timeseries.csv   one row a sample (every --dt-out seconds), SI units, angles in rad: joint
                   angles, rates and torques; tip B of the flexible and of the rigid arm and
                   its linear and angular velocity (world axes); |OB| of both (paper eq. 16);
                   tip deflections (in-plane, out-of-plane) and twists of each link in its own
                   hub frame; energies, input work, damping loss, energy-balance error
  summary.json     settings and resolved config, wall time, final state, peak deflections,
                   energy-balance error, modal frequencies
  *.png            joint angles, tip deflections and twists, tip B velocity, OB flexible vs
                   rigid, 3-D path of tip B, energy balance, and the amplitude spectrum of tip
                   B's X, Y, Z vibration (flexible minus rigid tip) with the natural
                   frequencies of the simulated model (linearised at the initial state, joints
                   free) marked

The default method (auto) is RK45 for a modally reduced model (--modes reduced, or a config
with discretization.modes). The full FE model is stiff (kHz element modes): for it auto is the
compiled fixed-step RK8 (the torque held at each step's midpoint), sized by the fastest mode,
or Radau where damping gives it real eigenvalues too fast for a fixed explicit step.
--method ros34pw2 --substeps N is a linearly implicit fixed step (Rosenbrock-W) for such
damped full models: on the FlexArm2BT-v0 arm at 8 elements a link, 12,800 steps a simulated
second tracked Radau at rtol 1e-9 within 0.23 % of the tip quantities' peaks over two 3 s LQR
episodes. At matched accuracy neither it nor Radau at --rtol 1e-4 dominates (over 0.1 s of
those episodes: 128 steps a 10 ms period 1.8-1.9 s within 0.02-0.08 %, Radau 1.5-4.1 s
within 0.00-0.02 %); Radau, error-controlled, stays auto's choice for damped full models.
"""

METHODS = ("auto", "RK45", "DOP853", "Radau", "BDF", "LSODA", "rk8", "rk4", "ros34pw2")

#: Smallest ``--rtol``: what :func:`scipy.integrate.solve_ivp` raises smaller ones to.
MIN_RTOL = 100 * sys.float_info.epsilon

#: Smallest ``--atol``: below about 1e-200 the implicit integrators' error norm overflows.
MIN_ATOL = 1e-30


def add_parser(subparsers: Any) -> argparse.ArgumentParser:
    """Add the ``simulate`` subcommand to the ``flexarm`` parser."""
    parser = subparsers.add_parser(
        "simulate",
        help="simulate an arm config and write time series, summary and plots",
        description=DESCRIPTION,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("config", metavar="CONFIG", help="arm configuration (YAML)")
    parser.add_argument("--duration", metavar="S", default="1.0",
                        help="simulated time in seconds (default: 1.0)")
    parser.add_argument("--elements", metavar="N",
                        help="elements a link (default: the config's discretization)")
    parser.add_argument("--modes", metavar="{config,full,reduced}", default="config",
                        help="config: the config's discretization.modes; full: the full FE "
                             "model; reduced: 2 in-plane, 2 out-of-plane, 1 torsion mode a "
                             "link (default: config)")
    parser.add_argument("--method", metavar="M", default="auto",
                        help=f"integrator, one of {', '.join(METHODS)} (default: auto = RK45 "
                             "for a reduced model; rk8, or Radau if too stiff, for the full FE "
                             "model)")
    parser.add_argument("--substeps", metavar="N",
                        help="rk8, rk4, ros34pw2 only: steps a --dt-out interval (rk8, rk4 "
                             "default: the scheme's accuracy bound on the fastest mode; "
                             "ros34pw2, linearly implicit for stiff damped full models: "
                             "required)")
    parser.add_argument("--rtol", metavar="R", default="1e-8",
                        help="relative tolerance, 2.2e-14 to below 1 (default: 1e-8)")
    parser.add_argument("--atol", metavar="A", default="1e-10",
                        help="absolute tolerance, >= 1e-30 (default: 1e-10)")
    parser.add_argument("--dt-out", metavar="S", default="0.001",
                        help="sample interval of the outputs in seconds (default: 0.001)")
    parser.add_argument("--out", metavar="DIR",
                        help="output directory (default: runs/<config name>)")
    parser.add_argument("--force", action="store_true",
                        help="write into an existing non-empty DIR (overwriting our files)")
    parser.add_argument("--no-plots", action="store_true", help="skip the PNG plots")
    parser.add_argument("--quiet", action="store_true",
                        help="no progress bar and no report on stdout")
    parser.set_defaults(func=run)
    return parser


def _options(args: argparse.Namespace) -> dict[str, Any]:
    from flexarm_env.analysis.run import FIXED_STEP_METHODS, MODES
    from flexarm_env.cli import UsageError, positive_float, positive_int

    opts = {
        "duration": positive_float(args.duration, "--duration"),
        "elements": positive_int(args.elements, "--elements"),
        "rtol": positive_float(args.rtol, "--rtol"),
        "atol": positive_float(args.atol, "--atol"),
        "dt_out": positive_float(args.dt_out, "--dt-out"),
    }
    if not opts["rtol"] < 1.0 or opts["rtol"] < MIN_RTOL:
        raise UsageError(f"--rtol must be in [{MIN_RTOL:.3g}, 1) (solve_ivp's smallest), "
                         f"got {args.rtol!r}")
    if opts["atol"] < MIN_ATOL:
        raise UsageError(f"--atol must be >= {MIN_ATOL:g} (smaller ones underflow the "
                         f"integrators' error norm), got {args.atol!r}")
    if args.method not in METHODS:
        raise UsageError(f"--method must be one of {', '.join(METHODS)}, got {args.method!r}")
    if args.modes not in MODES:
        raise UsageError(f"--modes must be one of {', '.join(MODES)}, got {args.modes!r}")
    if opts["dt_out"] > opts["duration"]:
        raise UsageError(f"--dt-out ({args.dt_out} s) must not exceed --duration "
                         f"({args.duration} s)")
    opts["method"] = None if args.method == "auto" else args.method
    opts["substeps"] = positive_int(args.substeps, "--substeps")
    if opts["substeps"] is not None and args.method not in FIXED_STEP_METHODS:
        raise UsageError(f"--substeps needs --method {', '.join(FIXED_STEP_METHODS)}, got "
                         f"--method {args.method}")
    if opts["substeps"] is None and args.method == "ros34pw2":
        raise UsageError("--method ros34pw2 needs --substeps (its steps an output interval; "
                         "being L-stable, no stability bound sizes them)")
    opts["modes"] = args.modes
    return opts


def _progress_available() -> bool:
    try:
        import tqdm  # noqa: F401
    except ImportError:
        return False
    return sys.stderr.isatty()


def run(args: argparse.Namespace) -> int:
    """Run the simulation and write the outputs; returns the exit status."""
    opts = _options(args)

    from pathlib import Path

    from flexarm_env.analysis.run import build_model, check_out_dir, run_scenario, write_outputs
    from flexarm_env.cli import UsageError, option_error
    from flexarm_env.config import ConfigError, load_config
    from flexarm_env.limits import over_limit, trajectory_bytes

    cfg = load_config(args.config)
    out = args.out if args.out is not None else str(Path("runs") / cfg.name)
    try:
        out_dir = check_out_dir(out, args.force)
    except FileExistsError as exc:
        raise UsageError(str(exc)) from None
    try:
        model, resolved = build_model(cfg, elements=opts["elements"], modes=opts["modes"])
    except ConfigError as exc:
        if opts["elements"] is None or not exc.path.endswith("elements_per_link"):
            raise
        raise option_error(exc, "--elements", args.elements) from None
    too_large = over_limit(trajectory_bytes(opts["duration"] / opts["dt_out"] + 1, model.nx),
                           f"{opts['duration'] / opts['dt_out'] + 1:.3g} output samples")
    if too_large:
        raise UsageError(f"--duration / --dt-out {too_large}")
    start = time.perf_counter()
    try:
        sc = run_scenario(resolved, opts["duration"], model=model, method=opts["method"],
                          rtol=opts["rtol"], atol=opts["atol"], dt_out=opts["dt_out"],
                          substeps=opts["substeps"],
                          progress=not args.quiet and _progress_available(),
                          source=str(args.config))
    except FloatingPointError as exc:
        print(f"flexarm simulate: error: integration failed: {exc}", file=sys.stderr)
        return 1
    # Check again: another process may have filled the folder during a long run.
    try:
        check_out_dir(out_dir, args.force)
    except FileExistsError as exc:
        raise UsageError(str(exc)) from None
    files = write_outputs(sc, out_dir, plots=not args.no_plots,
                          wall_time=time.perf_counter() - start)
    if not args.quiet:
        from flexarm_env.analysis.run import energy_balance

        eb = energy_balance(sc.table)
        traj = sc.trajectory
        rel = "n/a" if eb["relative"] is None else f"{eb['relative']:.2e}"
        steps = (f" ({traj.settings['substeps']} steps a {opts['dt_out']:g} s sample)"
                 if "substeps" in traj.settings else "")
        print(f"{cfg.name}: {model.element} frame, {model.elements_per_link} element(s) a link, "
              f"{'reduced' if model.modes else 'full'} model ({model.nq} coordinates), "
              f"{traj.method}{steps}, {traj.t[-1]:g} s simulated in {traj.wall_time:.2f} s "
              f"({traj.nfev} rhs calls)")
        print(f"energy balance error: {eb['max_abs_J']:.3e} J ({rel} of peak energy)")
        print(f"wrote {len(files)} files to {out_dir}")
    return 0
