"""Arm-periods per second of the kernel by lanes a block.

Times :meth:`flexarm_env.dynamics.integrate.FixedStepper.period` with one lane (its scalar
specialisation, one arm at a time) and with blocks of ``L`` arms (SIMD across arms) on one
control period of a batch of ``B`` arms of an environment (realistic states: reset states
advanced by a few random-action steps), single thread. Prints the median of ``--repeats``
timed runs after a warm-up call, and the median over the runs of the ratio L lanes / 1 lane
per ``L`` and ``B`` (the variants take turns within each run, so that a shared machine's
changing load affects them alike). The first call of each specialisation includes numba
compilation or a cache load; both are reported. The ratios are what
:data:`flexarm_env.dynamics.kernel.LANE_SPEEDUP` records.

    python benchmarks/kernel_lanes_speed.py [--env FlexArm2BT-v0] [--batches 16 64 256]
        [--lanes 4 8 16 32] [--repeats 5] [--min-time 0.2]
"""

from __future__ import annotations

import argparse
import statistics
import time

from _blas import add_threads_option, apply_threads


def realistic_states(env_id: str, batch: int, seed: int = 0):
    import gymnasium as gym
    import numpy as np

    import flexarm_env  # noqa: F401  (registers the ids)

    venv = gym.make_vec(env_id, num_envs=batch, vectorization_mode="vector_entry_point",
                        task="suppress")
    _, info = venv.reset(seed=seed)
    rng = np.random.default_rng(seed)
    for _ in range(5):
        _, _, _, _, info = venv.step(rng.uniform(-1.0, 1.0, venv.action_space.shape))
    core = venv.unwrapped.core
    states = np.ascontiguousarray(info["state"], dtype=float)
    torques = rng.uniform(-1.0, 1.0, (batch, 2)) * core.torque_limits
    stepper = core.stepper
    venv.close()
    return states, torques, stepper.dt, stepper.substeps, stepper


def rates_interleaved(fns, args_list, repeats: int, min_time: float) -> list[list[float]]:
    """Arm-periods / s of each ``fn(*args)``, ``repeats`` rounds; within a round every function
    runs once in turn (each looping for at least ``min_time``), so that a change in the
    machine's load hits all of them alike. Returns ``rates[fn][round]``."""
    loops = []
    for fn, args in zip(fns, args_list, strict=True):
        fn(*args)  # warm-up (compilation or cache load)
        t0 = time.perf_counter()
        fn(*args)
        loops.append(max(1, int(min_time / max(time.perf_counter() - t0, 1e-9))))
    rates = [[] for _ in fns]
    for _ in range(repeats):
        for i, (fn, args) in enumerate(zip(fns, args_list, strict=True)):
            t0 = time.perf_counter()
            for _ in range(loops[i]):
                fn(*args)
            rates[i].append(args[0].shape[0] * loops[i] / (time.perf_counter() - t0))
    return rates


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--env", default="FlexArm2BT-v0", help="environment id")
    parser.add_argument("--batches", type=int, nargs="+", default=[16, 64, 256],
                        help="batch sizes B")
    parser.add_argument("--lanes", type=int, nargs="+", default=[4, 8, 16, 32],
                        help="block sizes L")
    parser.add_argument("--repeats", type=int, default=5, help="timed runs (median)")
    parser.add_argument("--min-time", type=float, default=0.2,
                        help="seconds a timed run lasts at least")
    add_threads_option(parser)
    args = parser.parse_args(argv)
    apply_threads(parser, args.threads)

    states, torques, dt, substeps, stepper = realistic_states(args.env, 1)
    for lanes, name in ((1, "one lane"), (args.lanes[0], "many lanes")):
        t0 = time.perf_counter()
        stepper.period(states, torques, lanes)
        print(f"# {args.env}: first call, {name} (compile or cache load) "
              f"{time.perf_counter() - t0:.1f} s")
    print(f"# {args.env}, dt {dt}, {substeps} {stepper.scheme.name} substeps; arm-periods/s "
          f"and ratio to one lane, medians of {args.repeats} runs")
    print(f"{'B':>5} {'L=1':>10} " + " ".join(f"{'L=' + str(L):>10} {'ratio':>6}"
                                               for L in args.lanes))
    for batch in args.batches:
        states, torques, dt, substeps, stepper = realistic_states(args.env, batch)
        common = (states, torques)
        rates = rates_interleaved([stepper.period] * (1 + len(args.lanes)),
                                  [common + (L,) for L in [1, *args.lanes]],
                                  args.repeats, args.min_time)
        row = f"{batch:>5} {statistics.median(rates[0]):>10.0f} "
        for i in range(len(args.lanes)):
            ratio = statistics.median(r / b for r, b in zip(rates[1 + i], rates[0], strict=True))
            row += f"{statistics.median(rates[1 + i]):>10.0f} {ratio:>6.2f} "
        print(row.rstrip(), flush=True)

if __name__ == "__main__":
    main()
