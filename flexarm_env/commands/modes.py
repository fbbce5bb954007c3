"""``flexarm modes``: natural frequencies and mode labels of an arm configuration."""

from __future__ import annotations

import argparse
import json
import math
from typing import Any

JOINTS = ("locked", "pinned", "free")

DESCRIPTION = """\
Modal analysis of the two-link arm of CONFIG linearised about fixed joint angles: the
generalised eigenproblem of the assembled finite-element model, frequencies in Hz (ascending)
with each mode labelled by the kind holding most of its strain energy (inplane bending,
outplane bending, torsion, axial; rigid for zero-frequency modes).

joints: locked = base clamped and joint 2 rigid; pinned = both joints free about Z (two rigid
modes); free = base clamped, joint 2 free about Z (one rigid mode).
"""


def add_parser(subparsers: Any) -> argparse.ArgumentParser:
    """Add the ``modes`` subcommand to the ``flexarm`` parser."""
    parser = subparsers.add_parser(
        "modes",
        help="natural frequencies and mode labels of an arm config",
        description=DESCRIPTION,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("config", metavar="CONFIG", help="arm configuration (YAML)")
    parser.add_argument(
        "--elements",
        metavar="N",
        help="elements a link (default: the config's discretization.elements_per_link)",
    )
    parser.add_argument(
        "--joints",
        metavar="{locked,pinned,free}",
        default="locked",
        help="joint boundary conditions (default: locked)",
    )
    parser.add_argument(
        "--theta2", metavar="DEG", default="0", help="joint-2 angle in degrees (default: 0)"
    )
    parser.add_argument("--count", metavar="K",
                        help="print only the lowest K modes (all of them if there are fewer)")
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.set_defaults(func=run)
    return parser


def _options(args: argparse.Namespace) -> tuple[int | None, int | None, str, float]:
    from flexarm_env.cli import UsageError, positive_int

    elements = positive_int(args.elements, "--elements")
    count = positive_int(args.count, "--count")
    if args.joints not in JOINTS:
        raise UsageError(f"--joints must be one of {', '.join(JOINTS)}, got {args.joints!r}")
    try:
        theta2 = float(args.theta2)
    except ValueError:
        raise UsageError(f"--theta2 must be a number of degrees, got {args.theta2!r}") from None
    if not math.isfinite(theta2):
        raise UsageError(f"--theta2 must be finite, got {args.theta2!r}")
    return elements, count, args.joints, theta2


def run(args: argparse.Namespace) -> int:
    """Compute and print the modes; returns the exit status."""
    elements, count, joints, theta2_deg = _options(args)

    from flexarm_env.cli import option_error
    from flexarm_env.config import ConfigError, load_config
    from flexarm_env.fem.link import check_mesh_size
    from flexarm_env.fem.modal import arm_modes

    cfg = load_config(args.config)
    if elements is not None:
        try:
            check_mesh_size(cfg.discretization.element, elements)
        except ConfigError as exc:
            raise option_error(exc, "--elements", args.elements) from None
    res = arm_modes(cfg, joints, math.radians(theta2_deg), elements_per_link=elements, count=count)
    asm = res.assembly
    assert asm is not None
    if args.json:
        out = {
            "config": str(args.config),
            "name": cfg.name,
            "element": asm.element,
            "elements_per_link": asm.elements_per_link,
            "axial": asm.axial,
            "joints": joints,
            "theta2_deg": theta2_deg,
            "dof": asm.ndof,
            "frequencies_hz": [float(f) for f in res.frequencies_hz],
            "labels": list(res.labels),
        }
        print(json.dumps(out))
        return 0
    print(
        f"{cfg.name}: {asm.element} frame, {asm.elements_per_link} element(s) a link, "
        f"axial {'on' if asm.axial else 'off'}, joints {joints}, theta2 = {theta2_deg:g} deg, "
        f"{asm.ndof} DOF"
    )
    print(f"{'#':>4}  {'f [Hz]':>12}  mode")
    for i, (f, label) in enumerate(zip(res.frequencies_hz, res.labels, strict=True), start=1):
        print(f"{i:>4}  {f:>12.6g}  {label}")
    return 0
