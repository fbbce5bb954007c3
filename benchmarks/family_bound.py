"""The least frequency error any reduced basis of ``n`` coordinates can reach, by family counts.

With the arm at rest in its plane, its in-plane modes (axial, in-plane bending, the elbow) and
its out-of-plane modes (out-of-plane bending, torsion) are two families that do not mix
(``flexarm_env.dynamics.reduction.family_frequencies`` checks it). A basis whose shapes are
each of one family (every basis built from link modes, loaded modes or interface shapes of one
kind: clamped, coupled, Craig-Bampton, and any of them made to depend on the elbow angle, whose
counts cannot change with the angle without a shape that mixes the families) with ``a``
in-plane and ``n - a`` out-of-plane shapes has at least the error ``family_split_bound`` gives
on the criterion's "missing" part (its ``n`` frequencies against the full model's ``n``
lowest), at every elbow angle of the sweep, joint 1 held and joint 2 held or free. This prints,
for each ``n``, that bound for the best split and the others under 100 %; a size whose best
bound is above 2 % cannot meet the criterion with any such basis (one below it may or may not:
the bound assumes the family's lowest modes exactly, and one basis for both joint conditions)::

    python benchmarks/family_bound.py [--config configs/flexarm2bt_v0.yaml] [--angles 11]
        [--max-coordinates 14]

Measured (2026-12-25, same-mesh full model, 11 and 501 angles alike): FlexArm2BT-v0 at its 8
coordinates at least 30.7 % (split 5 + 3, the env's); 9, 10, 11 coordinates at least 8.4, 26.7,
6.3 %; the sizes that allow it are 4 (3 + 1), 7 (5 + 2) and 12 (8 + 4), 6 (4 + 2) at 1.1 %.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

CONFIGS = Path(__file__).resolve().parents[1] / "configs"
#: The criterion's tolerance (``tests/test_reduced_basis.py``).
TOL = 0.02


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--config", default=str(CONFIGS / "flexarm2bt_v0.yaml"))
    parser.add_argument("--angles", type=int, default=11, help="elbow angles over [-2.5, 2.5]")
    parser.add_argument("--max-coordinates", type=int, default=14,
                        help="largest basis size n to bound")
    args = parser.parse_args(argv)
    if args.angles < 1 or args.max_coordinates < 1:
        parser.error("--angles and --max-coordinates must be at least 1")

    from flexarm_env.dynamics.model import FlexArmModel
    from flexarm_env.dynamics.reduction import family_frequencies, family_split_bound
    from flexarm_env.envs.settings import load_env_config

    path = Path(args.config)
    if not path.is_file():
        parser.error(f"no config file {path}")
    start = time.perf_counter()
    full = FlexArmModel(load_env_config(path)[0], modes=None)
    spectra = [family_frequencies(full, theta2, free)
               for theta2 in np.linspace(-2.5, 2.5, args.angles) for free in (False, True)]
    sizes = {f: min(s[f].size for s in spectra) for f in ("inplane", "outofplane")}
    print(f"{path.name}: full model of the config's mesh, {args.angles} elbow angles, joint 2 "
          f"held and free; {sizes['inplane']} in-plane and {sizes['outofplane']} out-of-plane "
          "modes")
    print("n   best split (in + out)   bound     2 %?           other splits under 100 %")
    for n in range(1, args.max_coordinates + 1):
        bounds = {a: family_split_bound(spectra, n, a) for a in range(n + 1)}
        best = min(bounds, key=bounds.get)
        shown = "  ".join(f"{a} + {n - a}: {100 * b:.1f} %" for a, b in bounds.items()
                          if a != best and b < 1.0)
        verdict = "not ruled out" if bounds[best] <= TOL else "ruled out"
        print(f"{n:<3d} {best:>5d} + {n - best:<14d} {100 * bounds[best]:6.1f} %  {verdict:<14} "
              f"{shown}")
    print(f"({time.perf_counter() - start:.1f} s)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
