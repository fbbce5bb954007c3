"""The best fixed reduced basis of a given size on the elbow-angle sweep, by optimisation.

Starts from a config's reduced basis (its own counts, or ``--modes``/``--modes2``) and lets
every entry of each link's basis columns vary (each column keeps its deformation kind), then
minimises, with L-BFGS on a p-norm (p = 20, 60, 200 in turn), the sweep's relative frequency
errors of ``benchmarks/reduced_basis.py``: every reduced frequency against the nearest and the
``n`` lowest of the full FE model at each elbow angle of ``--angles`` over [-2.5, 2.5], joint 1
held and joint 2 held or free, on the config's mesh and on ``--fine`` elements a link. The
reduced frequencies are the Ritz values of the projected stiffness and rest mass matrix, which
are the reduced model's own (``rest_frequencies``). Prints the start's and the optimum's worst
error; a local optimum, so an upper bound on what a fixed basis of that size can reach::

    python benchmarks/basis_optimum.py [--config configs/flexarm2b_v0.yaml] [--modes 2]
        [--modes2 3] [--basis coupled] [--angles 11 | --theta2 0.5 ...] [--fine 8]

``--theta2`` optimises at the given elbow angles alone: at one angle, the best that a basis
depending on the elbow angle could reach there.

Measured (2026-12-25, ``docs/model_reduction.md``): FlexArm2B-v0 at its 2 / 2 modes 4.03 %
-> 2.99 %, at 2 / 3 3.55 % -> 2.84 %, at 3 / 3 95.6 % -> 27.9 %; at 2 / 2 with ``--theta2``
alone 2.78-2.98 % over theta2 = 0, 0.5, ..., 2.5.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np
import scipy.linalg
import scipy.optimize
from reduced_basis import add_sweep_arguments, sweep_errors, sweep_models

CONFIGS = Path(__file__).resolve().parents[1] / "configs"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_sweep_arguments(parser, CONFIGS / "flexarm2b_v0.yaml")
    parser.add_argument("--theta2", type=float, action="append", default=None,
                        help="optimise at this elbow angle [rad] instead of the --angles sweep "
                             "(repeatable): the best basis for those angles alone")
    args = parser.parse_args(argv)

    from flexarm_env.dynamics.reduction import arm_mass_at_rest, rest_frequencies
    from flexarm_env.fem.modal import arm_modes

    cfg, model, full = sweep_models(args, parser)
    bodies = model.full_bodies
    n = model.nq - 2
    # (link, rows of a kind, the basis columns of that kind): the entries that vary.
    blocks = []
    for link in range(len(model.bases)):
        kinds = np.array(bodies[link].dof_kinds)
        for kind in sorted(set(model.mode_kinds[link])):
            cols = [j for j, k in enumerate(model.mode_kinds[link]) if k == kind]
            blocks.append((link, np.flatnonzero(kinds == kind), cols))
    cases = []
    angles = np.linspace(-2.5, 2.5, args.angles) if args.theta2 is None else args.theta2
    for theta2 in angles:
        for free in (False, True):
            res = arm_modes(cfg, "free" if free else "locked", theta2,
                            elements_per_link=args.fine, count=n + 5)
            refs = (rest_frequencies(full, theta2, free), res.frequencies_hz[~res.rigid])
            cases.append((free, arm_mass_at_rest(bodies, theta2, free), refs))
    stiffness = {free: scipy.linalg.block_diag(np.zeros((int(free), int(free))), bodies[0].K,
                                               bodies[1].K) for free in (False, True)}

    def unpack(x):
        bases, offset = [np.zeros_like(b) for b in model.bases], 0
        for link, rows, cols in blocks:
            size = rows.size * len(cols)
            bases[link][np.ix_(rows, cols)] = x[offset:offset + size].reshape(rows.size, -1)
            offset += size
        return bases

    def errors(x):
        b1, b2 = unpack(x)
        out = []
        for free, mass, refs in cases:
            T = scipy.linalg.block_diag(np.eye(int(free)), b1, b2)
            lam = scipy.linalg.eigh(T.T @ stiffness[free] @ T, T.T @ mass @ T, eigvals_only=True)
            red = np.sqrt(np.clip(lam, 0.0, None))[int(free):] / (2.0 * np.pi)
            for ref in refs:
                out.append(np.abs(red / ref[:red.size] - 1.0))
                out.append(np.array([sweep_errors(red, ref)[0]]))
        return np.concatenate(out)

    x = np.concatenate([model.bases[link][np.ix_(rows, cols)].ravel()
                        for link, rows, cols in blocks])
    print(f"{cfg.name}: basis {args.basis}, {n} elastic coordinates "
          f"({model.mode_kinds[0]} / {model.mode_kinds[1]}), {x.size} entries varied, "
          f"{len(angles)} elbow angles")
    print(f"start: worst error {100 * errors(x).max():.2f} %")
    start = time.perf_counter()
    for p in (20, 60, 200):
        res = scipy.optimize.minimize(lambda z, p=p: np.sum(errors(z) ** p) ** (1.0 / p), x,
                                      method="L-BFGS-B", options={"maxiter": 300})
        x = res.x
        print(f"p = {p}: worst error {100 * errors(x).max():.2f} % ({res.nit} iterations, "
              f"{time.perf_counter() - start:.0f} s)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
