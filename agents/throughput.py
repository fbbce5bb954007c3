"""PPO training throughput: the batched env's SB3 adapter against SB3's ``DummyVecEnv``, and
against SB3 PPO on Gymnasium's ``CartPole-v1`` at the same settings.

Usage::

    python -m agents.throughput [--n-envs 8] [--timesteps 8192] [--repeats 3] [--json FILE]

Trains PPO (``configs/ppo.yaml`` through :class:`agents.train.FlexArmExperiment`, without
evaluation, checkpoints or TensorBoard logs) for ``--timesteps`` on ``--n-envs`` envs,
alternating the natively batched env
(:class:`flexarm_env.envs.sb3.FlexArmSB3VecEnv`) and a ``DummyVecEnv`` of single
``gymnasium.make`` envs in one process, ``--repeats`` times each, and prints the median env
steps per second and the median share of the wall time spent inside the env (reset and step,
measured around the raw VecEnv's calls). Each round also trains SB3 PPO on ``CartPole-v1``
(a ``DummyVecEnv``) with the config's ``n_envs``, ``n_steps``, batch size, epochs, network
and normalisation (``log_std_init`` dropped: CartPole's actions are discrete), the reference
a PPO user knows; the batched env's speed is printed as a ratio to it. torch and BLAS run
single-threaded.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import time
from collections.abc import Sequence
from typing import Any

__all__ = ["cartpole_model", "main", "measure", "measure_cartpole"]


def _time_env(venv: Any) -> dict[str, float]:
    """Patch the innermost VecEnv of `venv` to add up its wall time (``["env"]``, seconds)."""
    from stable_baselines3.common.vec_env import VecEnvWrapper

    while isinstance(venv, VecEnvWrapper):
        venv = venv.venv
    spent = {"env": 0.0}

    def timed(call):
        def wrapper(*args):
            start = time.perf_counter()
            try:
                return call(*args)
            finally:
                spent["env"] += time.perf_counter() - start
        return wrapper

    for name in ("reset", "step_async", "step_wait"):
        setattr(venv, name, timed(getattr(venv, name)))
    return spent


def measure(kind: str, n_envs: int, timesteps: int, seed: int = 0,
            env_id: str = "FlexArm2BT-v0") -> dict[str, Any]:
    """One timed PPO run on `kind` (``"native"`` or ``"dummy"``)."""
    import contextlib
    import io
    import tempfile

    from agents.train import FlexArmExperiment, config_file

    with tempfile.TemporaryDirectory() as out, contextlib.redirect_stdout(io.StringIO()):
        experiment = FlexArmExperiment(
            argparse.Namespace(), out=out, vec_env=kind, algo="ppo", env_id=env_id,
            eval_freq=0, save_freq=0, hyperparams={"n_envs": n_envs}, seed=seed, verbose=0,
            device="cpu", config=config_file("ppo"))
        model, _ = experiment.setup_experiment()
        return _timed_learn(model, kind, n_envs, timesteps)


def _timed_learn(model: Any, kind: str, n_envs: int, timesteps: int) -> dict[str, Any]:
    """Train `model` for `timesteps`, timing the whole run and its env calls; the env is
    closed after."""
    spent = _time_env(model.get_env())
    start = time.perf_counter()
    model.learn(timesteps)
    wall = time.perf_counter() - start
    model.get_env().close()
    return {"vec_env": kind, "n_envs": n_envs, "timesteps": int(model.num_timesteps),
            "wall_time_s": wall, "steps_per_second": model.num_timesteps / wall,
            "env_time_share": spent["env"] / wall}


def cartpole_model(n_envs: int, seed: int = 0):
    """SB3 PPO on ``CartPole-v1`` (a ``DummyVecEnv`` of `n_envs`) at the settings of
    ``configs/ppo.yaml``'s FlexArm2BT-v0 entry: its ``n_steps``, batch size, epochs, the other
    PPO keywords, network and ``VecNormalize``, without ``log_std_init`` (CartPole's actions
    are discrete)."""
    import ast

    import yaml
    from stable_baselines3 import PPO
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import VecNormalize
    from torch import nn

    from agents.train import config_file

    with open(config_file("ppo"), encoding="utf-8") as stream:
        hp = dict(yaml.safe_load(stream)["FlexArm2BT-v0"])
    # zoo's own reading of this string (an expression over dict and nn)
    policy_kwargs = eval(hp.pop("policy_kwargs"), {"dict": dict, "nn": nn})  # noqa: S307
    policy_kwargs.pop("log_std_init", None)
    normalize = ast.literal_eval(hp.pop("normalize", "{}"))
    for key in ("n_envs", "n_timesteps", "policy"):
        hp.pop(key, None)
    venv = make_vec_env("CartPole-v1", n_envs=n_envs, seed=seed)
    venv = VecNormalize(venv, gamma=hp.get("gamma", 0.99), **normalize)
    return PPO("MlpPolicy", venv, policy_kwargs=policy_kwargs, seed=seed, verbose=0,
               device="cpu", **hp)


def measure_cartpole(n_envs: int, timesteps: int, seed: int = 0) -> dict[str, Any]:
    """One timed run of :func:`cartpole_model`."""
    return _timed_learn(cartpole_model(n_envs, seed), "cartpole", n_envs, timesteps)


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m agents.throughput",
                                     description=__doc__.split("\n\n")[0])
    parser.add_argument("--n-envs", type=int, default=8)
    parser.add_argument("--timesteps", type=int, default=8192)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--env", default="FlexArm2BT-v0")
    parser.add_argument("--json", default=None, metavar="FILE", help="also write the runs")
    args = parser.parse_args(argv)
    os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
    import torch

    torch.set_num_threads(1)
    measure("native", args.n_envs, 2048, env_id=args.env)  # warm-up: imports, caches, JIT
    kinds = ("native", "dummy", "cartpole")
    runs: list[dict[str, Any]] = []
    for _ in range(args.repeats):
        for kind in kinds:
            runs.append(measure_cartpole(args.n_envs, args.timesteps) if kind == "cartpole"
                        else measure(kind, args.n_envs, args.timesteps, env_id=args.env))
            r = runs[-1]
            print(f"{kind:>6}: {r['steps_per_second']:7.0f} steps/s, "
                  f"{100 * r['env_time_share']:4.0f} % in the env", flush=True)
    summary = {}
    for kind in kinds:
        mine = [r for r in runs if r["vec_env"] == kind]
        summary[kind] = {
            "steps_per_second": statistics.median(r["steps_per_second"] for r in mine),
            "env_time_share": statistics.median(r["env_time_share"] for r in mine)}
    ratio = summary["native"]["steps_per_second"] / summary["dummy"]["steps_per_second"]
    print(f"PPO, {args.n_envs} envs, {args.timesteps} timesteps x {args.repeats}: batched "
          f"{summary['native']['steps_per_second']:.0f} steps/s "
          f"({100 * summary['native']['env_time_share']:.0f} % in the env), DummyVecEnv "
          f"{summary['dummy']['steps_per_second']:.0f} steps/s "
          f"({100 * summary['dummy']['env_time_share']:.0f} % in the env): {ratio:.2f}x")
    cartpole = summary["native"]["steps_per_second"] / summary["cartpole"]["steps_per_second"]
    print(f"SB3 PPO on CartPole-v1 at the same settings: "
          f"{summary['cartpole']['steps_per_second']:.0f} steps/s "
          f"({100 * summary['cartpole']['env_time_share']:.0f} % in the env); the batched env "
          f"trains at {cartpole:.2f}x that")
    if args.json:
        with open(args.json, "w", encoding="utf-8") as stream:
            json.dump({"runs": runs, "summary": summary, "ratio": ratio,
                       "ratio_to_cartpole": cartpole}, stream, indent=2)
    return 0


if __name__ == "__main__":
    sys.exit(main())
