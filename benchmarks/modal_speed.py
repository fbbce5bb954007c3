"""Time the modal analysis of the paper's Table 3 arm (space frame) at several mesh sizes.

Each figure is the median wall time of ``--repeats`` runs of the full pipeline: assembly of the
two-link frame (joints locked, theta2 = 0) and the generalised eigenproblem for all modes, or
for the lowest ``--count`` modes. Usage::

    python benchmarks/modal_speed.py [--elements 5 10 20] [--repeats 7] [--count K] [--threads T]

BLAS runs single-threaded by default (``--threads 1``): for matrices of a few hundred rows
threads only add overhead, and on a busy machine oversubscribed BLAS threads can make ``eigh``
tens of times slower. ``--threads 0`` keeps the BLAS library's own default.
"""

from __future__ import annotations

import argparse
import statistics
import time
from pathlib import Path

from _blas import add_threads_option, apply_threads

DEFAULT_CONFIG = Path(__file__).resolve().parents[1] / "configs" / "paper_table3.yaml"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--config", default=str(DEFAULT_CONFIG), help="arm config (YAML)")
    parser.add_argument(
        "--elements", type=int, nargs="+", default=[5, 10, 20], help="elements a link"
    )
    parser.add_argument("--repeats", type=int, default=7, help="runs per size (median)")
    parser.add_argument("--count", type=int, default=None, help="lowest modes only")
    add_threads_option(parser)
    args = parser.parse_args(argv)
    if args.repeats < 1 or any(n < 1 for n in args.elements):
        parser.error("--repeats and --elements must be >= 1")
    apply_threads(parser, args.threads)

    from flexarm_env.config import load_config
    from flexarm_env.fem.modal import arm_modes

    cfg = load_config(args.config).with_discretization(element="space")
    threads = args.threads or "default"
    print(
        f"{cfg.name}: space frame, joints locked, median of {args.repeats} runs, "
        f"BLAS threads: {threads}"
    )
    print(f"{'elements/link':>13}  {'DOF':>5}  {'median [ms]':>11}  {'min [ms]':>9}  f1 [Hz]")
    for n in args.elements:
        arm_modes(cfg, elements_per_link=n, count=args.count)  # warm-up (imports, caches)
        times = []
        for _ in range(args.repeats):
            t0 = time.perf_counter()
            res = arm_modes(cfg, elements_per_link=n, count=args.count)
            times.append(time.perf_counter() - t0)
        dof = res.assembly.ndof if res.assembly is not None else 0
        print(
            f"{n:>13}  {dof:>5}  {1e3 * statistics.median(times):>11.2f}  "
            f"{1e3 * min(times):>9.2f}  {res.frequencies_hz[0]:.5f}"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
