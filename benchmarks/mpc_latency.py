"""Time per action of the model-based controllers: is MPC real-time at 100 Hz?

Runs full-state MPC (:class:`agents.mpc.MPCPolicy`) and, in the same run for comparison,
full-state LQR (and, with ``--distilled``, the network distilled from MPC by
:mod:`agents.distill`, twice: ``net-sb3`` through SB3's ``predict``, ``net`` through
:class:`agents.numpy_actor.NumpyActorAgent`; both include the observation normalisation and
frame stack) on the same seeded episodes of each task, one
arm at a time (a single env, so every action is one controller call, as on a real arm), and
prints for each the median,
99th percentile and maximum time per action, the share of actions over the control period,
the QPs condensed and the solver fallbacks. BLAS runs single-threaded (``--threads 1``, one
core). The time covers everything an action costs: the target's LQR design on an episode's
first action, the operating point lookup, condensing a new (operating point, target) pair and
the OSQP solve. Usage::

    python benchmarks/mpc_latency.py [--episodes 10] [--seed 1000] [--task reach suppress]
        [--horizon H] [--mpc-config YAML] [--distilled 'runs/distill_{task}'] [--threads 1]
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
import time

from _blas import add_threads_option, apply_threads


def _episodes(policy, env, episodes: int, seed: int) -> list[float]:
    """Per-action wall times [s] of `policy` over `episodes` episodes of the single `env`."""
    import numpy as np

    times: list[float] = []
    for k in range(episodes):
        obs, _ = env.reset(seed=seed + k)
        start, done = True, False
        while not done:
            t0 = time.perf_counter()
            action, _ = policy.predict(obs, None, np.array([start]))
            times.append(time.perf_counter() - t0)
            start = False
            obs, _, terminated, truncated, _ = env.step(action)
            done = terminated or truncated
    return times


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--episodes", type=int, default=10, help="episodes a task (default 10)")
    parser.add_argument("--seed", type=int, default=1000, help="first episode seed")
    parser.add_argument("--task", nargs="+", default=["reach", "suppress"],
                        choices=["reach", "suppress"])
    parser.add_argument("--horizon", type=int, default=None,
                        help="MPC horizon (default: configs/mpc.yaml's)")
    parser.add_argument("--env-id", default="FlexArm2BT-v0")
    parser.add_argument("--mpc-config", default=None, metavar="YAML",
                        help="MPC settings keyed by env id (default configs/mpc.yaml)")
    parser.add_argument("--distilled", default=None, metavar="PATH",
                        help="distilled model folder or .zip, '{task}' replaced by the task")
    add_threads_option(parser)
    args = parser.parse_args(argv)
    if args.episodes < 1:
        parser.error("--episodes must be at least 1")
    if args.horizon is not None and args.horizon < 1:
        parser.error("--horizon must be at least 1")
    apply_threads(parser, args.threads)

    import gymnasium as gym
    import numpy as np

    import flexarm_env  # noqa: F401 - registers the ids
    from agents.controller_config import load_controller_config
    from agents.lqr import FullStateLQR
    from agents.mpc import MPCPolicy, load_mpc_config

    controller = load_controller_config(args.env_id)
    mpc = load_mpc_config(args.env_id, args.mpc_config)
    if args.horizon is not None:
        mpc = dataclasses.replace(mpc, horizon=args.horizon)
    print(f"{args.env_id}, {args.episodes} episodes a task from seed {args.seed}, MPC horizon "
          f"{mpc.horizon}, BLAS threads {args.threads or 'default'}")
    print(f"{'task':>9} {'policy':>7} {'median ms':>10} {'p99 ms':>8} {'max ms':>8} "
          f"{'> period':>9} {'QPs':>6} {'fallbacks':>10}")
    for task in args.task:
        env = gym.make(args.env_id, task=task)
        dt = env.unwrapped.dt
        built = time.perf_counter()
        policies = {"lqr": FullStateLQR.from_env(env, controller),
                    "mpc": MPCPolicy.from_env(env, controller, mpc)}
        if args.distilled is not None:
            import torch

            from agents.evaluate import UserError, load_sb3_agent, parse_policy

            torch.set_num_threads(max(args.threads, 1))
            from agents.numpy_actor import NumpyActorAgent

            try:
                agent = load_sb3_agent(
                    parse_policy("ppo:" + args.distilled.replace("{task}", task)),
                    args.env_id, {"task": task}, env.observation_space)
            except UserError as exc:
                parser.error(str(exc))
            policies["net-sb3"] = agent
            policies["net"] = NumpyActorAgent(agent)
        built = time.perf_counter() - built
        for name, policy in policies.items():
            times = 1e3 * np.array(_episodes(policy, env, args.episodes, args.seed))
            law = getattr(policy, "law", None)
            qps = f"{law.condensations}" if law is not None else "-"
            fallbacks = f"{law.fallbacks}/{law.solves}" if law is not None else "-"
            print(f"{task:>9} {name:>7} {np.median(times):10.3f} "
                  f"{np.percentile(times, 99):8.3f} {times.max():8.2f} "
                  f"{np.mean(times > 1e3 * dt):9.2%} {qps:>6} {fallbacks:>10}", flush=True)
        env.close()
        print(f"{'':>9} (building both policies, MPC's operating-point grid included: "
              f"{built:.2f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
