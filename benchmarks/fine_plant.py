"""Step time of the higher-fidelity plant (``configs/flexarm2bt_v0_fine.yaml``, 19 coordinates)
on each fixed-step integrator, against the default arm (8 coordinates), in one run.

Variants (single env, ``gymnasium.make``, random actions, resets included): the default arm
(RK8 at its automatic substeps); the fine plant on its shipped integrator (ROS34PW2 at 32
steps a period) and at 16; the fine plant on RK8 at its automatic substeps (103: its 4.26 kHz
mode). The variants' timed runs alternate, so machine noise hits them alike; each figure is
the median over ``--repeats`` runs. Usage::

    python benchmarks/fine_plant.py [--repeats 5] [--steps 100] [--threads 1]

The accuracy of each against the full FE model is in ``tests/test_env_full_model.py`` and
the fine config's header.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

from _blas import add_threads_option, apply_threads

FINE = Path(__file__).resolve().parents[1] / "configs" / "flexarm2bt_v0_fine.yaml"


def variants() -> dict[str, dict]:
    """``{label: gym.make keywords}``."""
    from flexarm_env.yamlio import read_yaml

    fine = dict(read_yaml(FINE))

    def fine_with(**env):
        return {"config": {**fine, "env": env}}

    return {
        "default arm, RK8 auto": {},
        "fine plant, ROS34PW2 32": fine_with(integrator="ros34pw2", substeps=32),
        "fine plant, ROS34PW2 16": fine_with(integrator="ros34pw2", substeps=16),
        "fine plant, RK8 auto": fine_with(),
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5, help="timed runs each (median)")
    parser.add_argument("--steps", type=int, default=100, help="single-env steps a run")
    parser.add_argument("--seed", type=int, default=0, help="seed of envs and actions")
    add_threads_option(parser)
    args = parser.parse_args(argv)
    apply_threads(parser, args.threads)
    import gymnasium as gym

    import flexarm_env  # noqa: F401 - registers the ids

    runs = {}
    for label, kwargs in variants().items():
        env = gym.make("FlexArm2BT-v0", **kwargs)
        env.action_space.seed(args.seed)
        env.reset(seed=args.seed)
        actions = [env.action_space.sample() for _ in range(args.steps)]

        def run(env=env, actions=actions):
            start = time.perf_counter()
            for action in actions:
                _, _, terminated, truncated, _ = env.step(action)
                if terminated or truncated:
                    env.reset()
            return (time.perf_counter() - start) / len(actions)

        start = time.perf_counter()
        run()  # warm-up: compilation
        stepper = env.unwrapped.core.stepper
        print(f"{label}: {env.unwrapped.model.nq - 2} elastic coordinates, "
              f"{stepper.scheme.name} at {stepper.substeps} steps a period; first run "
              f"(compile) {time.perf_counter() - start:.1f} s", flush=True)
        runs[label] = (run, [])
    for _ in range(args.repeats):
        for run, times in runs.values():
            times.append(run())
    base = statistics.median(runs["default arm, RK8 auto"][1])
    print(f"\nsingle-env step, median of {args.repeats} runs of {args.steps} steps:")
    for label, (_, times) in runs.items():
        t = statistics.median(times)
        print(f"  {label:26s} {t * 1e3:8.2f} ms   {t / base:6.1f}x the default arm")
    return 0


if __name__ == "__main__":
    sys.exit(main())
