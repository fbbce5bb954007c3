"""Train PPO or SAC (Stable-Baselines3) on a FlexArm environment.

Usage::

    python -m agents.train --algo ppo --env FlexArm2BT-v0 --timesteps 200000 --seed 0 \\
        --n-envs 8 --out runs/ppo [--resume | --force] [--hyperparams KEY=VALUE ...]

Hyperparameters come from ``configs/ppo.yaml`` / ``configs/sac.yaml`` keyed by env id (the
rl-baselines3-zoo layout: ``n_envs``, ``n_timesteps``, ``policy``, ``normalize``,
``env_kwargs``, ``policy_kwargs`` and the algorithm's own keywords); ``--hyperparams``,
``--n-envs``, ``--timesteps`` and ``--env-kwargs`` override them. Training runs on the natively
batched env through its SB3 adapter (:class:`flexarm_env.envs.sb3.FlexArmSB3VecEnv`;
``--vec-env dummy`` uses SB3's ``DummyVecEnv`` of single envs instead, for comparison).

Outputs in ``--out``:

``config.yaml``
    The resolved configuration (algorithm, env id and kwargs, every hyperparameter, seeds,
    vec env, versions, the command), written before training starts.
``model.zip``, ``vecnormalize.pkl``
    The final model and its observation/reward normalisation (also written on Ctrl-C).
``best_model.zip``, ``best_vecnormalize.pkl``
    The best model by ``EvalCallback`` (deterministic episodes on a separate, differently
    seeded env) and the normalisation it was evaluated with; ``evaluations.npz`` its log.
``checkpoints/``
    Periodic ``rl_model_<steps>_steps.zip`` with their ``VecNormalize``.
``replay_buffer.pkl``
    SAC only: the replay buffer at the end (or on Ctrl-C), so ``--resume`` loses nothing.
``tb/``
    TensorBoard logs: SB3's scalars plus ``reward_terms/*`` (the env's reward terms, mean
    per step) and ``rollout/success_rate``.
``timing.json``
    Throughput (env steps per second) and the share of wall time spent in the env.

``--resume`` continues a run from its ``model.zip``, ``vecnormalize.pkl`` (and replay buffer)
with the saved configuration, until the total ``--timesteps`` (default: the saved one) is
reached; the step count carries on. A folder holding a run is not overwritten unless
``--force`` is given. Ctrl-C saves the model and its normalisation before exiting (status 130).

Seeds: ``--seed`` (random when omitted) goes through SB3's ``set_random_seed`` and the model;
training env ``i`` is seeded ``seed + i`` and evaluation env ``i`` ``seed + 10000 + i``. The
seed is printed and saved in ``config.yaml``. torch runs single-threaded by default
(``--torch-threads``): on small MLPs more threads are slower on a shared 2-core machine.
"""

from __future__ import annotations

import argparse
import json
import os
import shlex
import shutil
import sys
import time
from collections.abc import Mapping, Sequence
from typing import Any

from agents.cliutils import OneLineErrorParser

__all__ = ["ALGOS", "RunPaths", "TrainingError", "build_parser", "load_hyperparams", "main",
           "resolve_config", "train"]

ALGOS = ("ppo", "sac")

def _config_dir() -> str:
    """Where ``<algo>.yaml`` lives: :data:`flexarm_env.config.CONFIG_DIR` (installed or
    checkout)."""
    from flexarm_env.config import CONFIG_DIR

    return str(CONFIG_DIR)

#: Keys of the hyperparameter files that are not keywords of the SB3 algorithm.
RUN_KEYS = ("n_envs", "n_timesteps", "policy", "normalize", "env_kwargs", "eval_freq",
            "eval_episodes", "checkpoint_freq", "save_replay_buffer")

#: Reward terms of the env's ``info`` logged to TensorBoard.
REWARD_TERMS = ("reward_tip", "reward_deflection", "reward_rate", "reward_control")

#: Seed offset of the evaluation env.
EVAL_SEED_OFFSET = 10_000

_ACTIVATIONS = {"tanh": "Tanh", "relu": "ReLU", "elu": "ELU", "leaky_relu": "LeakyReLU",
                "gelu": "GELU", "silu": "SiLU"}


class TrainingError(Exception):
    """A problem with the command line, the configuration or the output folder (one line)."""


class RunPaths:
    """The files of a training run folder."""

    def __init__(self, out: str):
        self.out = out
        self.config = os.path.join(out, "config.yaml")
        self.model = os.path.join(out, "model.zip")
        self.vecnormalize = os.path.join(out, "vecnormalize.pkl")
        self.best_model = os.path.join(out, "best_model.zip")
        self.best_vecnormalize = os.path.join(out, "best_vecnormalize.pkl")
        self.replay_buffer = os.path.join(out, "replay_buffer.pkl")
        self.checkpoints = os.path.join(out, "checkpoints")
        self.tensorboard = os.path.join(out, "tb")
        self.evaluations = os.path.join(out, "evaluations.npz")
        self.timing = os.path.join(out, "timing.json")

    def owned(self) -> list[str]:
        """Every path a run writes (what ``--force`` removes)."""
        return [self.config, self.model, self.vecnormalize, self.best_model,
                self.best_vecnormalize, self.replay_buffer, self.checkpoints, self.tensorboard,
                self.evaluations, self.timing]

    def holds_run(self) -> bool:
        return any(os.path.exists(p) for p in (self.config, self.model, self.best_model))


# --------------------------------------------------------------------------------------------
# Configuration
# --------------------------------------------------------------------------------------------


def _read_yaml(path: str) -> Any:
    import yaml

    try:
        with open(path, encoding="utf-8") as stream:
            return yaml.safe_load(stream)
    except FileNotFoundError:
        raise TrainingError(f"hyperparameter file not found: {path}") from None
    except yaml.YAMLError as exc:
        raise TrainingError(f"{path} is not valid YAML: {exc}".replace("\n", " ")) from None


def load_hyperparams(algo: str, env_id: str, path: str | None = None) -> dict[str, Any]:
    """The hyperparameters of `env_id` in ``configs/<algo>.yaml`` (or `path`)."""
    path = path or os.path.join(_config_dir(), f"{algo}.yaml")
    data = _read_yaml(path)
    if not isinstance(data, Mapping) or env_id not in data:
        known = ", ".join(map(str, data)) if isinstance(data, Mapping) else "none"
        raise TrainingError(f"{path} has no entry for env id {env_id!r} (entries: {known})")
    entry = data[env_id]
    if not isinstance(entry, Mapping):
        raise TrainingError(f"{path}: {env_id} must be a mapping of hyperparameters")
    return dict(entry)


def parse_assignments(items: Sequence[str] | None, flag: str) -> dict[str, Any]:
    """``KEY=VALUE`` strings to a dict, each value parsed as YAML (``1e-3``, ``[64, 64]``)."""
    import yaml

    out: dict[str, Any] = {}
    for item in items or ():
        key, sep, value = item.partition("=")
        if not sep or not key.strip():
            raise TrainingError(f"{flag} entries must be KEY=VALUE, got {item!r}")
        try:
            out[key.strip()] = yaml.safe_load(value)
        except yaml.YAMLError:
            raise TrainingError(f"{flag} {key.strip()}: cannot parse value {value!r}") from None
    return out


def resolve_config(args: argparse.Namespace) -> dict[str, Any]:
    """The full run configuration from the hyperparameter file and the command line."""
    import numpy as np

    hyper = load_hyperparams(args.algo, args.env, args.hyperparams_file)
    hyper.update(parse_assignments(args.hyperparams, "--hyperparams"))
    if args.n_envs is not None:
        hyper["n_envs"] = args.n_envs
    if args.timesteps is not None:
        hyper["n_timesteps"] = args.timesteps
    env_kwargs = dict(hyper.pop("env_kwargs", None) or {})
    env_kwargs.update(parse_assignments(args.env_kwargs, "--env-kwargs"))
    seed = args.seed
    if seed is None:
        seed = int(np.random.SeedSequence().entropy % (2**31))
    run = {key: hyper.pop(key) for key in RUN_KEYS if key in hyper}
    config = {
        "algo": args.algo,
        "env_id": args.env,
        "env_kwargs": env_kwargs,
        "seed": int(seed),
        "n_envs": int(run.get("n_envs", 8)),
        "n_timesteps": int(float(run.get("n_timesteps", 100_000))),
        "policy": run.get("policy", "MlpPolicy"),
        "normalize": run.get("normalize", True),
        "vec_env": args.vec_env,
        "eval_freq": int(float(args.eval_freq if args.eval_freq is not None
                               else run.get("eval_freq", 20_000))),
        "eval_episodes": int(args.eval_episodes if args.eval_episodes is not None
                             else run.get("eval_episodes", 8)),
        "checkpoint_freq": int(float(args.checkpoint_freq if args.checkpoint_freq is not None
                                     else run.get("checkpoint_freq", 50_000))),
        "save_replay_buffer": bool(run.get("save_replay_buffer", True)),
        "torch_threads": args.torch_threads,
        "device": args.device,
        "hyperparams": hyper,
    }
    _check_config(config)
    return config


def _check_config(config: dict[str, Any]) -> None:
    import inspect

    from stable_baselines3 import PPO, SAC

    for key in ("n_envs", "n_timesteps", "eval_episodes"):
        if config[key] < 1:
            raise TrainingError(f"{key} must be >= 1, got {config[key]}")
    for key in ("eval_freq", "checkpoint_freq"):
        if config[key] < 0:
            raise TrainingError(f"{key} must be >= 0 (0: off), got {config[key]}")
    algo = {"ppo": PPO, "sac": SAC}[config["algo"]]
    allowed = set(inspect.signature(algo.__init__).parameters) - {"self", "policy", "env"}
    unknown = sorted(set(config["hyperparams"]) - allowed)
    if unknown:
        raise TrainingError(f"unknown {config['algo'].upper()} hyperparameter(s) "
                            f"{', '.join(unknown)}")
    normalize = config["normalize"]
    if not isinstance(normalize, (bool, Mapping)):
        raise TrainingError(f"normalize must be true, false or a mapping of VecNormalize "
                            f"options, got {normalize!r}")


def _schedule(value: Any) -> Any:
    """``"lin_3e-4"`` (rl-zoo's notation) -> a linear schedule from 3e-4 to 0."""
    if isinstance(value, str) and value.startswith("lin_"):
        start = float(value[4:])
        return lambda progress_remaining: progress_remaining * start
    return value


def _algo_kwargs(config: dict[str, Any]) -> dict[str, Any]:
    """The SB3 keyword arguments of `config` (schedules and policy_kwargs made objects)."""
    import torch.nn as nn

    kwargs = dict(config["hyperparams"])
    for key in ("learning_rate", "clip_range", "clip_range_vf"):
        if key in kwargs:
            kwargs[key] = _schedule(kwargs[key])
    policy_kwargs = dict(kwargs.get("policy_kwargs") or {})
    act = policy_kwargs.get("activation_fn")
    if isinstance(act, str):
        name = _ACTIVATIONS.get(act.lower())
        if name is None:
            raise TrainingError(f"policy_kwargs.activation_fn must be one of "
                                f"{', '.join(_ACTIVATIONS)}, got {act!r}")
        policy_kwargs["activation_fn"] = getattr(nn, name)
    if policy_kwargs:
        kwargs["policy_kwargs"] = policy_kwargs
    return kwargs


# --------------------------------------------------------------------------------------------
# Environments and callbacks
# --------------------------------------------------------------------------------------------


def _timed_vec_env_class():
    from stable_baselines3.common.vec_env import VecEnvWrapper

    class TimedVecEnv(VecEnvWrapper):
        """Accumulates the wall time spent inside the wrapped env (``reset`` and steps)."""

        def __init__(self, venv):
            super().__init__(venv)
            self.env_time = 0.0

        def reset(self):
            start = time.perf_counter()
            obs = self.venv.reset()
            self.env_time += time.perf_counter() - start
            return obs

        def step_async(self, actions):
            start = time.perf_counter()
            self.venv.step_async(actions)
            self.env_time += time.perf_counter() - start

        def step_wait(self):
            start = time.perf_counter()
            out = self.venv.step_wait()
            self.env_time += time.perf_counter() - start
            return out

    return TimedVecEnv


def make_vec_env(env_id: str, n_envs: int, seed: int, env_kwargs: Mapping[str, Any],
                 kind: str = "native") -> Any:
    """A seeded SB3 VecEnv of `env_id`: the batched env's adapter, or a ``DummyVecEnv``.

    Wrapped in a timing wrapper (``env_time``) and ``VecMonitor`` (episode returns, lengths
    and ``is_success`` for SB3's logger).
    """
    import gymnasium as gym
    from stable_baselines3.common.vec_env import DummyVecEnv, VecMonitor

    import flexarm_env  # noqa: F401 - registers the ids

    if kind == "native":
        from flexarm_env.envs.sb3 import FlexArmSB3VecEnv

        config = gym.spec(env_id).kwargs.get("config")
        raw = FlexArmSB3VecEnv(num_envs=n_envs, config=config, **dict(env_kwargs))
    elif kind == "dummy":
        raw = DummyVecEnv([lambda: gym.make(env_id, **dict(env_kwargs))
                           for _ in range(n_envs)])
    else:
        raise TrainingError(f"--vec-env must be native or dummy, got {kind!r}")
    raw.seed(seed)
    timed = _timed_vec_env_class()(raw)
    return VecMonitor(timed, info_keywords=("is_success",))


def _normalize_kwargs(normalize: Any, for_eval: bool = False) -> dict[str, Any] | None:
    if normalize is False:
        return None
    kwargs = {"norm_obs": True, "norm_reward": True}
    if isinstance(normalize, Mapping):
        kwargs.update(normalize)
    if for_eval:
        kwargs["norm_reward"] = False
    return kwargs


def _callbacks(config: dict[str, Any], paths: RunPaths, eval_env: Any) -> list[Any]:
    from stable_baselines3.common.callbacks import (
        BaseCallback,
        CheckpointCallback,
        EvalCallback,
    )

    class RewardTermsCallback(BaseCallback):
        """Logs the mean of each reward term of ``info`` per step (``reward_terms/*``)."""

        def _on_step(self) -> bool:
            infos = self.locals.get("infos") or ()
            for key in REWARD_TERMS:
                values = [info[key] for info in infos if key in info]
                if values:
                    self.logger.record_mean(f"reward_terms/{key}", float(sum(values))
                                            / len(values))
            return True

    class SaveVecNormalizeCallback(BaseCallback):
        """Saves the training VecNormalize next to a new best model."""

        def _on_step(self) -> bool:
            norm = self.model.get_vec_normalize_env()
            if norm is not None:
                norm.save(paths.best_vecnormalize)
            return True

    n_envs = config["n_envs"]
    callbacks: list[Any] = [RewardTermsCallback()]
    if config["checkpoint_freq"] > 0:
        callbacks.append(CheckpointCallback(
            save_freq=max(config["checkpoint_freq"] // n_envs, 1),
            save_path=paths.checkpoints, save_vecnormalize=True))
    if config["eval_freq"] > 0 and eval_env is not None:
        callbacks.append(EvalCallback(
            eval_env, callback_on_new_best=SaveVecNormalizeCallback(),
            n_eval_episodes=config["eval_episodes"],
            eval_freq=max(config["eval_freq"] // n_envs, 1), log_path=paths.out,
            best_model_save_path=paths.out, deterministic=True, verbose=1))
    return callbacks


def _versions() -> dict[str, str]:
    import gymnasium
    import numpy
    import stable_baselines3
    import torch

    import flexarm_env

    return {"python": sys.version.split()[0], "flexarm_env": flexarm_env.__version__,
            "stable_baselines3": stable_baselines3.__version__,
            "gymnasium": str(gymnasium.__version__), "torch": str(torch.__version__),
            "numpy": str(numpy.__version__)}


def _write_yaml(path: str, data: Any) -> None:
    import yaml

    tmp = path + ".tmp"
    with open(tmp, "w", encoding="utf-8") as stream:
        yaml.safe_dump(data, stream, sort_keys=False)
    os.replace(tmp, path)


# --------------------------------------------------------------------------------------------
# Training
# --------------------------------------------------------------------------------------------


def train(config: dict[str, Any], out: str, resume: bool = False, progress_bar: bool = True,
          verbose: int = 1) -> dict[str, Any]:
    """Train (or continue) the run `config` in the folder `out`; returns the timing record.

    Raises
    ------
    KeyboardInterrupt
        After saving the model, its normalisation (and SAC's replay buffer).
    """
    import torch
    from stable_baselines3 import PPO, SAC
    from stable_baselines3.common.utils import set_random_seed
    from stable_baselines3.common.vec_env import VecNormalize

    paths = RunPaths(out)
    if config["torch_threads"] and config["torch_threads"] > 0:
        torch.set_num_threads(int(config["torch_threads"]))
    algo_cls = {"ppo": PPO, "sac": SAC}[config["algo"]]
    seed, n_envs = config["seed"], config["n_envs"]
    env_id, env_kwargs = config["env_id"], config["env_kwargs"]
    set_random_seed(seed)

    model = None
    start_steps = 0
    if resume:
        # Load first to know how far the run got; continue the env seeds from there.
        model = algo_cls.load(paths.model, device=config["device"])
        start_steps = int(model.num_timesteps)
    env_seed = seed + start_steps
    venv = make_vec_env(env_id, n_envs, env_seed, env_kwargs, config["vec_env"])
    norm_kwargs = _normalize_kwargs(config["normalize"])
    if norm_kwargs is not None:
        if resume and os.path.exists(paths.vecnormalize):
            venv = VecNormalize.load(paths.vecnormalize, venv)
            venv.training = True
        else:
            venv = VecNormalize(venv, gamma=config["hyperparams"].get("gamma", 0.99),
                                **norm_kwargs)
    eval_env = None
    if config["eval_freq"] > 0:
        eval_env = make_vec_env(env_id, min(config["eval_episodes"], 8),
                                seed + EVAL_SEED_OFFSET, env_kwargs, config["vec_env"])
        eval_kwargs = _normalize_kwargs(config["normalize"], for_eval=True)
        if eval_kwargs is not None:
            eval_env = VecNormalize(eval_env, training=False, **eval_kwargs)

    if model is None:
        model = algo_cls(config["policy"], venv, seed=seed, device=config["device"],
                         tensorboard_log=paths.tensorboard, verbose=0,
                         **_algo_kwargs(config))
    else:
        model.set_env(venv)
        model.tensorboard_log = paths.tensorboard
        if config["algo"] == "sac" and os.path.exists(paths.replay_buffer):
            model.load_replay_buffer(paths.replay_buffer)
    remaining = config["n_timesteps"] - start_steps
    timing = {"algo": config["algo"], "vec_env": config["vec_env"], "n_envs": n_envs,
              "start_timesteps": start_steps}
    if remaining <= 0:
        print(f"{out}: already at {start_steps} timesteps (target {config['n_timesteps']}); "
              "nothing to do")
        return timing
    callbacks = _callbacks(config, paths, eval_env)
    timed = _find_timed(venv)
    started = time.perf_counter()
    interrupted = False
    try:
        model.learn(remaining, callback=callbacks, reset_num_timesteps=not resume,
                    progress_bar=progress_bar, tb_log_name=config["algo"].upper())
    except KeyboardInterrupt:
        interrupted = True
    wall = time.perf_counter() - started
    _save(model, paths, config)
    steps = int(model.num_timesteps) - start_steps
    timing.update({
        "end_timesteps": int(model.num_timesteps), "timesteps": steps,
        "wall_time_s": wall, "steps_per_second": steps / wall if wall > 0 else None,
        "env_time_s": timed.env_time if timed else None,
        "env_time_share": (timed.env_time / wall) if timed and wall > 0 else None,
        "interrupted": interrupted, "torch_threads": torch.get_num_threads(),
    })
    _append_timing(paths.timing, timing)
    venv.close()
    if eval_env is not None:
        eval_env.close()
    if interrupted:
        print(f"\ninterrupted at {model.num_timesteps} timesteps; saved {paths.model} and "
              f"its normalisation. Continue with --resume.", flush=True)
        raise KeyboardInterrupt
    if verbose:
        share = timing["env_time_share"]
        print(f"trained {steps} timesteps in {wall:.1f} s ({timing['steps_per_second']:.0f} "
              f"steps/s, {100 * share:.0f} % of the time in the env); total "
              f"{model.num_timesteps}; saved {paths.model}", flush=True)
    return timing


def _find_timed(venv: Any) -> Any:
    env = venv
    while env is not None:
        if hasattr(env, "env_time"):
            return env
        env = getattr(env, "venv", None)
    return None


def _save(model: Any, paths: RunPaths, config: dict[str, Any]) -> None:
    model.save(paths.model)
    norm = model.get_vec_normalize_env()
    if norm is not None:
        norm.save(paths.vecnormalize)
    if config["algo"] == "sac" and config["save_replay_buffer"]:
        model.save_replay_buffer(paths.replay_buffer)


def _append_timing(path: str, record: dict[str, Any]) -> None:
    history = []
    if os.path.exists(path):
        with open(path, encoding="utf-8") as stream:
            history = json.load(stream)
    history.append(record)
    with open(path, "w", encoding="utf-8") as stream:
        json.dump(history, stream, indent=2)


# --------------------------------------------------------------------------------------------
# Command line
# --------------------------------------------------------------------------------------------



def build_parser() -> argparse.ArgumentParser:
    parser = OneLineErrorParser(
        prog="python -m agents.train",
        description="Train PPO or SAC (Stable-Baselines3) on a FlexArm environment with "
                    "hyperparameters from configs/<algo>.yaml.",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog="example: python -m agents.train --algo ppo --timesteps 200000 --seed 0 "
               "--out runs/ppo\n         python -m agents.train --algo ppo --out runs/ppo "
               "--resume --timesteps 400000")
    parser.add_argument("--algo", choices=ALGOS, help="algorithm (required unless --resume)")
    parser.add_argument("--env", default="FlexArm2BT-v0", help="env id (default %(default)s)")
    parser.add_argument("--timesteps", type=int, default=None,
                        help="total timesteps (default: the config's n_timesteps)")
    parser.add_argument("--seed", type=int, default=None,
                        help="random seed (default: drawn at random, printed and saved)")
    parser.add_argument("--n-envs", type=int, default=None,
                        help="parallel envs (default: the config's n_envs)")
    parser.add_argument("--out", required=True, metavar="DIR", help="run folder")
    group = parser.add_mutually_exclusive_group()
    group.add_argument("--resume", action="store_true",
                       help="continue the run in --out (its saved configuration)")
    group.add_argument("--force", action="store_true",
                       help="overwrite a run already in --out")
    parser.add_argument("--hyperparams", nargs="+", metavar="KEY=VALUE",
                        help="override hyperparameters (values in YAML: 1e-3, [64, 64])")
    parser.add_argument("--env-kwargs", nargs="+", metavar="KEY=VALUE",
                        help="env keyword arguments (e.g. task=suppress)")
    parser.add_argument("--hyperparams-file", default=None, metavar="YAML",
                        help="hyperparameter file (default configs/<algo>.yaml)")
    parser.add_argument("--vec-env", choices=("native", "dummy"), default="native",
                        help="native: the batched env's SB3 adapter; dummy: SB3 DummyVecEnv "
                             "of single envs (default %(default)s)")
    parser.add_argument("--eval-freq", type=int, default=None,
                        help="timesteps between evaluations, 0: none (default: config, 20000)")
    parser.add_argument("--eval-episodes", type=int, default=None,
                        help="episodes an evaluation (default: config, 8)")
    parser.add_argument("--checkpoint-freq", type=int, default=None,
                        help="timesteps between checkpoints, 0: none (default: config, 50000)")
    parser.add_argument("--torch-threads", type=int, default=1,
                        help="torch.set_num_threads (default %(default)s; 0: torch's default)")
    parser.add_argument("--device", default="cpu", help="torch device (default %(default)s)")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    args = build_parser().parse_args(argv)
    try:
        return _main(args, argv)
    except TrainingError as exc:
        print(f"python -m agents.train: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 130


def _main(args: argparse.Namespace, argv: list[str]) -> int:
    import gymnasium as gym

    import flexarm_env

    paths = RunPaths(args.out)
    if os.path.exists(args.out) and not os.path.isdir(args.out):
        raise TrainingError(f"--out {args.out} exists and is not a folder")
    if args.resume:
        config = _resume_config(args, paths)
    else:
        if args.algo is None:
            raise TrainingError("--algo is required (ppo or sac) unless --resume is given")
        if args.env not in gym.registry:
            raise TrainingError(f"unknown env id {args.env!r} (FlexArm ids: "
                                f"{', '.join(flexarm_env.ENV_IDS)})")
        if paths.holds_run() and not args.force:
            raise TrainingError(f"{args.out} already holds a run; pass --resume to continue "
                                "it or --force to overwrite it")
        config = resolve_config(args)
        if args.force:
            for path in paths.owned():
                if os.path.isdir(path):
                    shutil.rmtree(path)
                elif os.path.exists(path):
                    os.remove(path)
    os.makedirs(args.out, exist_ok=True)
    record = dict(config)
    record["versions"] = _versions()
    record["command"] = "python -m agents.train " + " ".join(shlex.quote(a) for a in argv)
    if args.resume:
        previous = _read_yaml(paths.config) or {}
        record["commands"] = list(previous.get("commands", [previous.get("command")])) + [
            record["command"]]
    _write_yaml(paths.config, record)
    print(f"{config['algo'].upper()} on {config['env_id']} {config['env_kwargs'] or ''}: "
          f"seed {config['seed']}, {config['n_envs']} envs ({config['vec_env']}), target "
          f"{config['n_timesteps']} timesteps, run folder {args.out}", flush=True)
    try:
        train(config, args.out, resume=args.resume, progress_bar=not args.no_progress)
    except KeyboardInterrupt:
        return 130
    return 0


def _resume_config(args: argparse.Namespace, paths: RunPaths) -> dict[str, Any]:
    if not os.path.exists(paths.config) or not os.path.exists(paths.model):
        raise TrainingError(f"--resume: {args.out} holds no run to resume (needs config.yaml "
                            "and model.zip)")
    saved = _read_yaml(paths.config)
    if not isinstance(saved, Mapping) or "algo" not in saved:
        raise TrainingError(f"--resume: {paths.config} is not a run configuration")
    if args.algo is not None and args.algo != saved["algo"]:
        raise TrainingError(f"--resume: the run in {args.out} is {saved['algo']}, not "
                            f"{args.algo}")
    config = {key: value for key, value in saved.items()
              if key not in ("versions", "command", "commands")}
    if args.timesteps is not None:
        config["n_timesteps"] = int(args.timesteps)
    config["torch_threads"] = args.torch_threads
    return config


if __name__ == "__main__":
    sys.exit(main())
