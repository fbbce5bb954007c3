"""Environment steps per second: Acrobot-v1, FlexArm single env, FlexArm batched env.

Measures in one run, each as the median of ``--repeats`` timed runs (after a warm-up), the
envs' runs interleaved (a round runs each once; the ratios are medians of each round's):

- Gymnasium's ``Acrobot-v1`` (a rigid two-link arm in pure Python), ``gymnasium.make`` with
  its default wrappers, random actions, resets included;
- ``FlexArm2BT-v0`` (or ``--env-id``) single env, ``gymnasium.make`` (TimeLimit,
  OrderEnforcing, PassiveEnvChecker), random actions, resets included;
- the batched :class:`~flexarm_env.envs.vector.FlexArm2BTVectorEnv` at each ``--batch`` size,
  in arm-steps per second (batch size times batched steps per second), with the threads its
  physics runs on (a batch of ``FixedStepper.parallel_min_batch`` arms or more is split over
  ``FixedStepper.threads``, by default the host's cores up to 4; ``--kernel-threads``
  overrides it; Acrobot-v1 and the single env run on one);

then the ratios, and where one FlexArm step's time goes: the compiled physics
(``FixedStepper.step``), the observation/reward/termination arithmetic, the energies of
``info`` (``energy_info``), the rest of ``info`` and the wrappers; and the floor that the
physics sets: its measured cost a substep times the fewest substeps of its scheme that keep
the fastest mode stable, against a whole Acrobot-v1 step. Last, the PPO line: PPO at the
configs' settings through the batched env against SB3 PPO on ``CartPole-v1`` at the same
``n_envs``, ``n_steps``, batch size, epochs and network (``agents.throughput``; skip it with
``--ppo-timesteps 0``). Usage::

    python benchmarks/step_throughput.py [--repeats 5] [--steps 300] [--batch 16 256]
        [--batch-steps 8] [--env-id FlexArm2BT-v0] [--no-energy-info] [--substeps N]
        [--kernel-threads N] [--threads 1] [--ppo-timesteps 8192]

``--substeps N`` times the FlexArm envs at ``N`` substeps a period instead of the automatic
count (``benchmarks/substeps.py`` measures what that costs in accuracy).

BLAS runs single-threaded by default (``--threads 1``): on matrices this small threads only
add overhead. ``--threads 0`` keeps the library's default.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time

from _blas import add_threads_option, apply_threads


def _interleaved(runs: dict, repeats: int) -> dict[str, list[float]]:
    """Rates (count per second) of each ``run() -> (count, seconds)`` of `runs` over `repeats`
    rounds, each round running every one once in turn (after one warm-up call each: imports,
    compilation, caches), so that a slow stretch of a shared machine falls on all of a round's
    runs rather than on one env's."""
    for run in runs.values():
        run()
    rates: dict[str, list[float]] = {name: [] for name in runs}
    for _ in range(repeats):
        for name, run in runs.items():
            count, seconds = run()
            rates[name].append(count / seconds)
    return rates


def _ratio(rates: dict[str, list[float]], name: str, reference: str) -> float:
    """Median over rounds of ``name``'s rate over ``reference``'s in the same round."""
    return statistics.median(a / b for a, b in zip(rates[name], rates[reference], strict=True))


def _single(env_id: str, steps: int, seed: int, **kwargs):
    import gymnasium as gym

    env = gym.make(env_id, **kwargs)
    env.action_space.seed(seed)
    env.reset(seed=seed)
    actions = [env.action_space.sample() for _ in range(steps)]

    def run():
        start = time.perf_counter()
        for action in actions:
            _, _, terminated, truncated, _ = env.step(action)
            if terminated or truncated:
                env.reset()
        return steps, time.perf_counter() - start

    return env, run


def _batched(env_id: str, num_envs: int, steps: int, seed: int, kernel_threads=None,
             **kwargs):
    import gymnasium as gym
    import numpy as np

    envs = gym.make_vec(env_id, num_envs=num_envs, vectorization_mode="vector_entry_point",
                        **kwargs)
    stepper = envs.unwrapped.core.stepper
    if kernel_threads is not None:
        stepper.threads = kernel_threads
    envs.reset(seed=seed)
    rng = np.random.default_rng(seed)
    actions = rng.uniform(-1.0, 1.0, size=(steps, num_envs, 2)).astype(np.float32)

    def run():
        start = time.perf_counter()
        for action in actions:
            envs.step(action)
        return steps * num_envs, time.perf_counter() - start

    return envs, run


def _breakdown(env, repeats: int) -> dict[str, float]:
    """Median microseconds of each part of one single-env step."""
    import numpy as np

    from flexarm_env.dynamics import kernel

    u = env.unwrapped
    core = u.core
    state, target, target_tip = u._state, u._target_theta, u._target_tip
    action = np.zeros((1, 2))
    m = core.measure(state, target, target_tip)
    flags = np.zeros(1, dtype=bool)
    elapsed = np.ones(1, dtype=int)
    _, terms = core.reward(m, action, flags, elapsed)
    parts = {
        "physics (FixedStepper.step)": lambda: core.stepper.step(state, action * u.torque_limits),
        "measure (kinematics)": lambda: core.measure(state, target, target_tip),
        "observation + reward + limits": lambda: (core.observation(m),
                                                  core.reward(m, action, flags, elapsed),
                                                  core.out_of_range(m)),
        "energies (kernel.energies)": lambda: kernel.energies(core.model, state),
        "info (with energies if on)": lambda: core.info(m, terms, action, flags, flags, flags,
                                                        np.zeros(1)),
        "whole unwrapped step": lambda: u.step(np.zeros(2, dtype=np.float32)),
        "whole wrapped step (gym.make)": lambda: env.step(np.zeros(2, dtype=np.float32)),
    }
    out = {}
    for name, fn in parts.items():
        fn()
        times = []
        for _ in range(repeats):
            n = 50
            start = time.perf_counter()
            for _ in range(n):
                fn()
            times.append((time.perf_counter() - start) / n * 1e6)
        out[name] = statistics.median(times)
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        description=__doc__.splitlines()[0],
        epilog="The project's targets (not met; README, Speed): the single env at least 0.3x "
               "Acrobot-v1 (a classic-control env an RL user compares with), the batched env "
               "at N = 256 at least 2x Acrobot-v1 in arm-steps per second; the PPO line "
               "(python -m agents.throughput) at least 0.8x SB3 PPO on CartPole-v1.")
    parser.add_argument("--env-id", default="FlexArm2BT-v0", help="FlexArm id to time")
    parser.add_argument("--repeats", type=int, default=5, help="timed runs each (median)")
    parser.add_argument("--steps", type=int, default=300, help="single-env steps a run")
    parser.add_argument("--acrobot-steps", type=int, default=5000, help="Acrobot steps a run")
    parser.add_argument("--batch", type=int, nargs="+", default=[16, 256],
                        help="batch sizes of the batched env")
    parser.add_argument("--batch-steps", type=int, default=8, help="batched steps a run")
    parser.add_argument("--no-energy-info", action="store_true",
                        help="time the FlexArm envs with energy_info=False")
    parser.add_argument("--substeps", type=int, default=None,
                        help="substeps a period of the FlexArm envs (default: automatic)")
    parser.add_argument("--kernel-threads", type=int, default=None,
                        help="threads the batched env's physics is split over (default: the "
                             "env's, the host's cores up to 4)")
    parser.add_argument("--seed", type=int, default=0, help="seed of envs and actions")
    parser.add_argument("--ppo-timesteps", type=int, default=8192,
                        help="timesteps of each PPO run of the PPO line (0: no PPO line)")
    add_threads_option(parser)
    args = parser.parse_args(argv)
    if min(args.repeats, args.steps, args.acrobot_steps, args.batch_steps, *args.batch,
           1 if args.substeps is None else args.substeps,
           1 if args.kernel_threads is None else args.kernel_threads) < 1:
        parser.error("--repeats, --steps, --acrobot-steps, --batch-steps, --batch, "
                     "--substeps and --kernel-threads must be >= 1")
    if args.ppo_timesteps < 0:
        parser.error("--ppo-timesteps must be >= 0")
    apply_threads(parser, args.threads)

    import flexarm_env  # noqa: F401  (registers the ids)
    from flexarm_env.dynamics import kernel

    kwargs = {"energy_info": False} if args.no_energy_info else {}
    if args.substeps is not None:
        kwargs["substeps"] = args.substeps
    print(f"median of {args.repeats} runs; BLAS threads: {args.threads or 'default'}; "
          f"compiled kernel: {kernel.available()}; energy_info: {not args.no_energy_info}")

    runs = {}
    _, runs["Acrobot-v1"] = _single("Acrobot-v1", args.acrobot_steps, args.seed)
    single_name = args.env_id + " single"
    env, runs[single_name] = _single(args.env_id, args.steps, args.seed, **kwargs)
    substeps = env.unwrapped.core.stepper.substeps
    batched = {}
    for n in args.batch:
        name = f"{args.env_id} batched N={n} (arm-steps)"
        batched[name], runs[name] = _batched(args.env_id, n, args.batch_steps, args.seed,
                                             args.kernel_threads, **kwargs)
    rates = _interleaved(runs, args.repeats)
    print(f"{'environment':<40} {'steps/s':>12} {'vs Acrobot':>11} {'vs single':>10}  "
          "(ratios: medians of each round's)")
    for name in runs:
        line = (f"{name:<40} {statistics.median(rates[name]):12.0f} "
                f"{_ratio(rates, name, 'Acrobot-v1'):11.4f} "
                f"{'' if name == 'Acrobot-v1' else f'{_ratio(rates, name, single_name):.2f}':>10}")
        if name in batched:
            stepper = batched[name].unwrapped.core.stepper
            n = batched[name].num_envs
            threads = stepper.threads if n >= stepper.parallel_min_batch else 1
            batched[name].close()
            line += f"  physics on {threads} thread{'s' if threads > 1 else ''}"
        print(line)

    stages = len(env.unwrapped.core.stepper.scheme.b)
    print(f"\none {args.env_id} step ({substeps} {env.unwrapped.core.stepper.scheme.name} "
          f"substeps, {stages * substeps} right-hand sides), median microseconds:")
    parts = _breakdown(env, args.repeats)
    for name, micros in parts.items():
        print(f"  {name:<32} {micros:10.1f}")
    _print_floor(env, parts, statistics.median(rates["Acrobot-v1"]))
    env.close()
    if args.ppo_timesteps:
        _print_ppo_line(args.env_id, args.ppo_timesteps, args.repeats)
    return 0


def _print_ppo_line(env_id: str, timesteps: int, repeats: int) -> None:
    """PPO at the configs' settings through the batched env against SB3 PPO on CartPole-v1
    at the same ``n_envs``, ``n_steps``, batch size, epochs and network
    (``agents.throughput``), alternating, medians of `repeats`; and the ceiling of that ratio
    were the env free (the batched run's rate over its share of time outside the env)."""
    import torch
    import yaml

    from agents.throughput import measure, measure_cartpole
    from agents.train import config_file

    torch.set_num_threads(1)
    with open(config_file("ppo"), encoding="utf-8") as stream:
        n_envs = int(yaml.safe_load(stream)[env_id]["n_envs"])
    measure("native", n_envs, 2048, env_id=env_id)  # warm-up: imports, caches
    native, cartpole = [], []
    for _ in range(repeats):
        native.append(measure("native", n_envs, timesteps, env_id=env_id))
        cartpole.append(measure_cartpole(n_envs, timesteps))
    rate = statistics.median(r["steps_per_second"] for r in native)
    share = statistics.median(r["env_time_share"] for r in native)
    reference = statistics.median(r["steps_per_second"] for r in cartpole)
    print(f"\nPPO line ({n_envs} envs, configs/ppo.yaml, {timesteps} timesteps a run, torch on "
          f"one thread): batched {env_id} {rate:.0f} steps/s ({100 * share:.0f} % in the env), "
          f"SB3 PPO on CartPole-v1 at the same settings {reference:.0f} steps/s: "
          f"{rate / reference:.2f}x; with the env free it would be at most "
          f"{rate / (1.0 - share) / reference:.2f}x")


def _print_floor(env, parts: dict[str, float], acrobot_rate: float) -> None:
    """What the physics alone costs at the fewest substeps of the env's scheme that stay stable
    (its ``Tableau.stability`` bound on ``omega h``), against one
    whole Acrobot-v1 step: the part of the gap that no Python-side work can close."""
    import math

    core = env.unwrapped.core
    substeps = core.stepper.substeps
    per_substep = parts["physics (FixedStepper.step)"] / substeps
    tab = core.stepper.scheme
    fewest = math.ceil(core.omega_max * env.unwrapped.dt / tab.stability)
    acrobot = 1e6 / acrobot_rate
    floor = fewest * per_substep
    print(f"\nfloor: fastest mode {core.omega_max / (2 * math.pi):.0f} Hz needs >= {fewest} "
          f"{tab.name} substeps to stay stable (omega h <= {tab.stability:.2f}); at the measured "
          f"{per_substep:.1f} us a substep that is {floor:.0f} us of physics a step, "
          f"{floor / acrobot:.1f}x a whole Acrobot-v1 step ({acrobot:.0f} us)")


if __name__ == "__main__":
    sys.exit(main())
