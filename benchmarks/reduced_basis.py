"""Sweep the elbow angle and compare a reduced model's natural frequencies with the full model's.

For each elbow angle, with joint 1 held and joint 2 held ("locked") or free ("pinned"), prints
the reduced model's frequencies next to the lowest frequencies of the full FE model of the same
mesh and of a finer mesh (``flexarm_env.fem.modal.arm_modes``). Then the sweep's worst errors:

* spurious: the largest distance of a reduced frequency from the nearest full-model frequency;
* missing: the largest mismatch between the reduced model's ``n`` frequencies and the full
  model's ``n`` lowest (a full-model mode below the highest kept one that the reduced model
  lacks);

the number of elastic coordinates, and the fastest mode of the free-joint arm at rest over
elbow angles with the substeps it sets at the control period for the env's default scheme
(``flexarm_env.envs.physics.auto_substeps``, the environments' rule). Usage::

    python benchmarks/reduced_basis.py [--config configs/flexarm2bt_v0.yaml]
        [--basis clamped|coupled] [--modes 2,1,1] [--modes2 3,0,1] [--angles 11]
        [--fine 8] [--dt 0.01]

``--modes`` are the in-plane, out-of-plane and torsion modes of link 1 (both links without
``--modes2``); the config's counts by default.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

CONFIGS = Path(__file__).resolve().parents[1] / "configs"
KINDS = ("inplane", "outplane", "torsion")


def _counts(text: str) -> dict[str, int]:
    values = [int(v) for v in text.split(",")]
    if len(values) > len(KINDS) or any(v < 0 for v in values):
        raise argparse.ArgumentTypeError(f"expected up to 3 counts >= 0, got {text!r}")
    return dict(zip(KINDS, values + [0] * (len(KINDS) - len(values)), strict=True))


def sweep_errors(reduced: np.ndarray, full: np.ndarray) -> tuple[float, float]:
    """(spurious, missing) relative errors of one reduced spectrum against the full one."""
    spurious = max(float(np.min(np.abs(full / f - 1.0))) for f in reduced)
    missing = float(np.max(np.abs(reduced / full[: reduced.size] - 1.0)))
    return spurious, missing


def add_sweep_arguments(parser: argparse.ArgumentParser, config: Path) -> None:
    """The arm, basis, mode counts and sweep of this benchmark and ``basis_optimum.py``."""
    parser.add_argument("--config", default=str(config))
    parser.add_argument("--basis", default="coupled", choices=("clamped", "coupled"))
    parser.add_argument("--modes", type=_counts, default=None, help="link 1 (or both) counts")
    parser.add_argument("--modes2", type=_counts, default=None, help="link 2 counts")
    parser.add_argument("--angles", type=int, default=11, help="elbow angles over [-2.5, 2.5]")
    parser.add_argument("--fine", type=int, default=8, help="elements a link of the finer mesh")


def sweep_models(args: argparse.Namespace, parser: argparse.ArgumentParser):
    """``(config, reduced model, full FE model)`` of :func:`add_sweep_arguments`' values."""
    from flexarm_env.dynamics.model import FlexArmModel
    from flexarm_env.envs.settings import load_env_config

    cfg = load_env_config(Path(args.config))[0]
    if args.modes is None:
        if cfg.discretization.modes is None:
            parser.error(f"{args.config} is the full model: give --modes")
        modes = "config"
    else:
        modes = args.modes if args.modes2 is None else (args.modes, args.modes2)
    return cfg, FlexArmModel(cfg, modes=modes, basis=args.basis), FlexArmModel(cfg, modes=None)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_sweep_arguments(parser, CONFIGS / "flexarm2bt_v0.yaml")
    parser.add_argument("--dt", type=float, default=0.01, help="control period [s]")
    args = parser.parse_args(argv)

    from flexarm_env.dynamics.reduction import rest_frequencies
    from flexarm_env.envs.physics import (
        QuasiStaticShape,
        auto_substeps,
        max_frequency_over_elbow_angles,
    )
    from flexarm_env.fem.modal import arm_modes

    cfg, model, full = sweep_models(args, parser)
    n = model.nq - 2
    print(f"{cfg.name}: basis {args.basis}, {n} elastic coordinates, link modes "
          f"{model.mode_kinds[0]} / {model.mode_kinds[1]}")
    print("clamped-link Ritz frequencies [Hz]: "
          + " / ".join(" ".join(f"{f:.1f}" for f in fr) for fr in model.mode_frequencies_hz))
    worst = {"spurious": (0.0, None), "missing": (0.0, None)}
    fine_gap = 0.0
    for joints in ("locked", "pinned"):
        free = joints == "pinned"
        print(f"\njoint 1 held, joint 2 {'free' if free else 'held'}: reduced | full "
              f"({model.elements_per_link} elements) | full ({args.fine} elements), Hz")
        for theta2 in np.linspace(-2.5, 2.5, args.angles):
            red = rest_frequencies(model, theta2, free)
            ref = rest_frequencies(full, theta2, free)
            fine = arm_modes(cfg, "free" if free else "locked", theta2,
                             elements_per_link=args.fine, count=n + 3).frequencies_hz
            fine = fine[fine > 0.0][: n + 1]
            fine_gap = max(fine_gap, float(np.max(np.abs(ref[: n + 1] / fine - 1.0))))
            sp, miss = sweep_errors(red, ref)
            for key, value in (("spurious", sp), ("missing", miss)):
                if value > worst[key][0]:
                    worst[key] = (value, f"{joints}, theta2 = {theta2:+.2f}")
            row = " ".join(f"{f:6.1f}" for f in red)
            print(f"{theta2:+5.2f}  {row} | {' '.join(f'{f:6.1f}' for f in ref[: n + 1])}"
                  f" | {' '.join(f'{f:6.1f}' for f in fine)}")
    static = QuasiStaticShape(model)
    omega = max_frequency_over_elbow_angles(model, static)
    substeps = auto_substeps(model, args.dt, omega)
    print()
    for key, (value, where) in worst.items():
        print(f"worst {key}: {100 * value:.2f} % ({where})")
    print(f"mesh convergence of the reference: {100 * fine_gap:.2f} % (lowest {n + 1} modes, "
          f"{model.elements_per_link} vs {args.fine} elements)")
    print(f"fastest free-joint mode over elbow angles: {omega / (2 * np.pi):.1f} Hz; RK8 "
          f"substeps a {1000 * args.dt:g} ms period: {substeps}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
