"""Train an SB3 agent on a FlexArm environment through rl_zoo3, on the natively batched env.

Usage::

    python -m agents.train --algo ppo --env FlexArm2BT-v0 --timesteps 200000 --seed 0 \\
        --out runs/ppo [--resume | --force] [--hyperparams KEY=VALUE ...] [--residual lqr]
    python -m agents.train --algo sac --out runs/study -optimize --storage study.db \\
        --study-name sac-reach --n-trials 20 --timesteps 50000

rl_zoo3's :class:`~rl_zoo3.exp_manager.ExperimentManager` does the work: hyperparameters from
a zoo file keyed by env id (``configs/<algo>.yaml``, else zoo's own ``hyperparams/<algo>.yml``),
schedules, ``VecNormalize``, evaluation, checkpoints, loading a trained agent, and Optuna
(``-optimize``, ``--storage``, ``--study-name``, ``--n-jobs``, ...). Every algorithm of
``rl_zoo3.utils.ALGOS`` is accepted (``tqc`` and ``ppo_lstm`` come from sb3-contrib).
:class:`FlexArmExperiment` adds only what zoo lacks:

- the natively batched env through its SB3 adapter
  (:class:`flexarm_env.envs.sb3.FlexArmSB3VecEnv`; ``--vec-env dummy`` gives zoo's
  ``DummyVecEnv`` of single envs instead), evaluation envs seeded apart from training;
- ``--residual lqr``: the agent's action is a residual on the full-state LQR action
  (:mod:`agents.residual`), on either vec env;
- TensorBoard ``reward_terms/*`` (the env's reward terms, mean per step);
- a run folder that ``python -m agents.evaluate --policy <algo>:<folder>`` reads, ``--resume``
  that carries the step count on, and Ctrl-C that saves and says how to continue.

Outputs in ``--out``:

``config.yaml``
    The resolved run (algorithm, env id and kwargs, seed, vec env, residual, every
    hyperparameter as zoo read it, versions, the commands), written before training.
``model.zip``, ``vecnormalize.pkl``
    The final model and its normalisation (also written on Ctrl-C); ``replay_buffer.pkl``
    for off-policy algorithms unless ``--no-save-replay-buffer``.
``best_model.zip``, ``best_vecnormalize.pkl``, ``evaluations.npz``
    The best model by zoo's ``EvalCallback`` and the normalisation it was evaluated with.
``checkpoints/``
    ``rl_model_<steps>_steps.zip`` with their ``VecNormalize``.
``tb/``, ``train_<steps>.monitor.csv``, ``timing.json``
    TensorBoard logs, episode records (zoo's ``plot_train`` reads them), throughput and the
    share of wall time inside the env.
``<env id>/`` and ``<env id>.zip``
    zoo's own record (``config.yml``, ``args.yml``, ``command.txt``) and links to the final
    model and normalisation, so that ``rl_zoo3.enjoy`` finds a run folder named as zoo names
    its own (``--out logs/ppo/FlexArm2BT-v0_1``).

``--resume`` continues the run in ``--out`` with its saved configuration until the total
``--timesteps`` (default: the saved one); a folder holding a run is not overwritten without
``--force``. Ctrl-C saves the model and its normalisation and exits with status 130.

Seeds: ``--seed`` (random when omitted, printed and saved) goes through ``set_random_seed`` and
the model; training env ``i`` is seeded ``seed + steps done + i`` and evaluation env ``i``
``seed + 10000 + i``. torch runs single-threaded by default (``--torch-threads``).
"""

from __future__ import annotations

import argparse
import json
import os
import shlex
import shutil
import sys
import time
from collections.abc import Sequence
from typing import Any

from agents.cliutils import OneLineErrorParser

__all__ = ["FlexArmExperiment", "RunPaths", "TrainingError",  # noqa: F822 (lazy, see end)
           "build_parser", "config_file", "main"]

#: Reward terms of the env's ``info`` logged to TensorBoard.
REWARD_TERMS = ("reward_tip", "reward_deflection", "reward_rate", "reward_control")

#: Seed offset of the evaluation env.
EVAL_SEED_OFFSET = 10_000

#: rl_zoo3 algorithms for discrete actions only (the FlexArm action is a Box).
DISCRETE_ONLY = ("dqn", "qrdqn")

#: Keys of a zoo hyperparameter entry that are not keywords of the algorithm.
ZOO_KEYS = ("n_envs", "n_timesteps", "policy", "normalize", "env_kwargs", "env_wrapper",
            "vec_env_wrapper", "callback", "frame_stack", "monitor_kwargs", "noise_type",
            "noise_std")


class TrainingError(Exception):
    """A problem with the command line, the configuration or the output folder (one line)."""


class RunPaths:
    """The files of a training run folder."""

    def __init__(self, out: str, env_id: str = "FlexArm2BT-v0"):
        self.out = out
        join = lambda name: os.path.join(out, name)  # noqa: E731
        self.config, self.model, self.vecnormalize = (
            join("config.yaml"), join("model.zip"), join("vecnormalize.pkl"))
        self.best_model, self.best_vecnormalize = join("best_model.zip"),\
            join("best_vecnormalize.pkl")
        self.replay_buffer, self.checkpoints = join("replay_buffer.pkl"), join("checkpoints")
        self.tensorboard, self.evaluations = join("tb"), join("evaluations.npz")
        self.timing = join("timing.json")
        self.zoo_params, self.zoo_model = join(env_id), join(f"{env_id}.zip")

    def owned(self) -> list[str]:
        """Every path a run writes (what ``--force`` removes)."""
        monitors = [os.path.join(self.out, name) for name in
                    (os.listdir(self.out) if os.path.isdir(self.out) else ())
                    if name.endswith(".monitor.csv")]
        return [self.config, self.model, self.vecnormalize, self.best_model,
                self.best_vecnormalize, self.replay_buffer, self.checkpoints, self.tensorboard,
                self.evaluations, self.timing, self.zoo_params, self.zoo_model, *monitors]

    def holds_run(self) -> bool:
        return any(os.path.exists(p) for p in (self.config, self.model, self.best_model))


def config_file(algo: str) -> str:
    """``configs/<algo>.yaml`` if there is one, else rl_zoo3's own ``hyperparams/<algo>.yml``."""
    from flexarm_env.config import CONFIG_DIR

    ours = os.path.join(str(CONFIG_DIR), f"{algo}.yaml")
    if os.path.isfile(ours):
        return ours
    import rl_zoo3

    return os.path.join(os.path.dirname(rl_zoo3.__file__), "hyperparams", f"{algo}.yml")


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


def _timed_vec_env(venv: Any) -> Any:
    """`venv` in a wrapper that adds up the wall time spent inside it (``env_time``)."""
    from stable_baselines3.common.vec_env import VecEnvWrapper

    class TimedVecEnv(VecEnvWrapper):
        def __init__(self, inner):
            super().__init__(inner)
            self.env_time = 0.0

        def _timed(self, call, *args):
            start = time.perf_counter()
            try:
                return call(*args)
            finally:
                self.env_time += time.perf_counter() - start

        def reset(self):
            return self._timed(self.venv.reset)

        def step_async(self, actions):
            self._timed(self.venv.step_async, actions)

        def step_wait(self):
            return self._timed(self.venv.step_wait)

    return TimedVecEnv(venv)


def find_timed(venv: Any) -> Any:
    """The timing wrapper inside `venv` (None if there is none)."""
    while venv is not None and not hasattr(venv, "env_time"):
        venv = getattr(venv, "venv", None)
    return venv


def _callback_classes():
    from stable_baselines3.common.callbacks import BaseCallback

    class RewardTermsCallback(BaseCallback):
        """Logs the mean of each reward term of ``info`` per step (``reward_terms/*``)."""

        def _on_step(self) -> bool:
            infos = self.locals.get("infos") or ()
            for key in REWARD_TERMS:
                values = [info[key] for info in infos if key in info]
                if values:
                    self.logger.record_mean(f"reward_terms/{key}", sum(values) / len(values))
            return True

    class SaveBestVecNormalize(BaseCallback):
        """Saves the training ``VecNormalize`` beside a new best model."""

        def __init__(self, path: str):
            super().__init__()
            self.path = path

        def _on_step(self) -> bool:
            norm = self.model.get_vec_normalize_env()
            if norm is not None:
                norm.save(self.path)
            return True

    return RewardTermsCallback, SaveBestVecNormalize


def _experiment_class():
    import gymnasium as gym
    import yaml
    from rl_zoo3.exp_manager import ExperimentManager
    from stable_baselines3.common.callbacks import (
        CheckpointCallback,
        EvalCallback,
        ProgressBarCallback,
    )
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import DummyVecEnv, VecMonitor, VecNormalize

    class FlexArmExperiment(ExperimentManager):
        """zoo's ``ExperimentManager`` on the batched FlexArm env, writing an agents run folder.

        Parameters
        ----------
        args : argparse.Namespace
            Saved in zoo's ``args.yml``.
        out : str
            The run folder (zoo's ``save_path``; optimisation reports go to
            ``<out>/<algo>/``).
        vec_env : {"native", "dummy"}
            The batched env's SB3 adapter, or zoo's ``DummyVecEnv`` of single envs.
        residual : {None, "lqr"}
            Train a residual on the full-state LQR (:mod:`agents.residual`).
        residual_scale : float
            Multiplier of the residual action.
        saved_hyperparams : dict, optional
            A resumed run's hyperparameters (instead of reading the zoo file).
        seed_shift : int
            Added to the training envs' seed (the steps a resumed run has done).
        clear : bool
            Remove a previous run's files from `out` once the hyperparameters are read.
        **kwargs
            Keywords of ``ExperimentManager`` (``algo``, ``env_id``, ``seed``, ...).
        """

        def __init__(self, args: argparse.Namespace, out: str, vec_env: str = "native",
                     residual: str | None = None, residual_scale: float = 1.0,
                     saved_hyperparams: dict[str, Any] | None = None, seed_shift: int = 0,
                     clear: bool = False, **kwargs: Any):
            super().__init__(args, log_folder=out, **kwargs)
            self.paths = RunPaths(out, self.env_name.gym_id)
            self.save_path, self.params_path = out, self.paths.zoo_params
            self.native = vec_env == "native"
            self.residual, self.residual_scale = residual, residual_scale
            self.saved_hyperparams = saved_hyperparams
            self.seed_shift, self.clear = seed_shift, clear
            self.monitor_kwargs = {"info_keywords": ("is_success",)}
            self.interrupted = False
            self.timing: dict[str, Any] = {}

        # ---------------------------------------------------------------- hyperparameters
        def read_hyperparameters(self) -> tuple[dict[str, Any], dict[str, Any]]:
            if self.saved_hyperparams is not None:
                hyper = dict(self.saved_hyperparams)
                return hyper, dict(sorted(hyper.items()))
            try:
                hyper, saved = super().read_hyperparameters()
            except (OSError, ValueError, KeyError, yaml.YAMLError) as exc:
                raise TrainingError(f"{self.config}: {exc}".replace("\n", " ")) from None
            self._check_keys(hyper)
            return hyper, saved

        def _save_config(self, saved_hyperparams: dict[str, Any]) -> None:
            # zoo's record, as rl_zoo3.enjoy reads it: env kwargs as a dict, and the residual
            # as the single-env wrapper that reproduces it.
            saved = dict(saved_hyperparams)
            if self.residual and "env_wrapper" not in saved:
                saved["env_wrapper"] = [{"agents.residual.ResidualLQR": {
                    "scale": self.residual_scale}}]
            self.args = argparse.Namespace(**{**vars(self.args),
                                              "env_kwargs": dict(self.env_kwargs)})
            super()._save_config(saved)

        def _check_keys(self, hyper: dict[str, Any]) -> None:
            import inspect

            from rl_zoo3.utils import ALGOS

            allowed = set(inspect.signature(ALGOS[self.algo].__init__).parameters)
            unknown = sorted(set(hyper) - allowed - set(ZOO_KEYS))
            if unknown:
                raise TrainingError(f"unknown {self.algo.upper()} hyperparameter(s) "
                                    f"{', '.join(unknown)} in {self.config} or --hyperparams")

        def create_log_folder(self) -> None:
            for path in self.paths.owned() if self.clear else ():
                if os.path.isdir(path) and not os.path.islink(path):
                    shutil.rmtree(path)
                elif os.path.lexists(path):
                    os.remove(path)
            super().create_log_folder()

        # ---------------------------------------------------------------- envs
        def create_envs(self, n_envs: int, eval_env: bool = False, no_log: bool = False):
            from agents.residual import ResidualLQR, ResidualLQRVecEnv

            seed = self.seed + (EVAL_SEED_OFFSET if eval_env else self.seed_shift)
            env_kwargs = dict(self.eval_env_kwargs if eval_env else self.env_kwargs)
            monitor = None if eval_env or no_log else os.path.join(
                self.save_path, f"train_{self.seed_shift}")
            if self.native:
                from flexarm_env.envs.sb3 import FlexArmSB3VecEnv

                if self.env_wrapper is not None:
                    raise TrainingError("env_wrapper (single-env gym wrappers) needs "
                                        "--vec-env dummy")
                config = gym.spec(self.env_name.gym_id).kwargs.get("config")
                env = FlexArmSB3VecEnv(num_envs=n_envs, config=config, **env_kwargs)
                env.seed(seed)
                if self.residual:
                    env = ResidualLQRVecEnv(env, scale=self.residual_scale)
                env = VecMonitor(_timed_vec_env(env), filename=monitor,
                                 **self.monitor_kwargs)
            else:
                inner = self.env_wrapper
                wrapper = inner
                if self.residual:
                    def wrapper(env):
                        return ResidualLQR(inner(env) if inner else env, self.residual_scale)
                spec = gym.spec(self.env_name.gym_id)
                env = _timed_vec_env(make_vec_env(
                    spec.make, n_envs=n_envs, seed=seed, env_kwargs=env_kwargs,
                    monitor_dir=monitor and os.path.dirname(monitor), wrapper_class=wrapper,
                    vec_env_cls=DummyVecEnv, monitor_kwargs=self.monitor_kwargs))
            if self.vec_env_wrapper is not None:
                env = self.vec_env_wrapper(env)
            return self._maybe_normalize(env, eval_env)

        def _maybe_normalize(self, env: Any, eval_env: bool) -> Any:
            if not (self.continue_training and os.path.isfile(self.paths.vecnormalize)):
                return super()._maybe_normalize(env, eval_env)
            env = VecNormalize.load(self.paths.vecnormalize, env)
            env.training = not eval_env
            if eval_env:
                env.norm_reward = False
            return env

        # ---------------------------------------------------------------- callbacks
        def create_callbacks(self) -> None:
            super().create_callbacks()
            reward_terms, save_best = _callback_classes()
            for callback in self.callbacks:
                if isinstance(callback, CheckpointCallback):
                    callback.save_path = self.paths.checkpoints
                    callback.save_vecnormalize = True
                elif isinstance(callback, EvalCallback):
                    callback.callback_on_new_best = save_best(self.paths.best_vecnormalize)
                    callback.callback_on_new_best.parent = callback
            self.callbacks.append(reward_terms())

        # ---------------------------------------------------------------- training
        def learn(self, model: Any) -> None:
            done = int(model.num_timesteps) if self.continue_training else 0
            remaining = self.n_timesteps - done
            self.timing = {"algo": self.algo, "vec_env": "native" if self.native else "dummy",
                           "n_envs": self.n_envs, "start_timesteps": done}
            if remaining <= 0:
                print(f"{self.save_path}: already at {done} timesteps (target "
                      f"{self.n_timesteps}); nothing to do", flush=True)
                return
            timed = find_timed(model.get_env())
            started = time.perf_counter()
            try:
                model.learn(remaining, callback=self.callbacks,
                            reset_num_timesteps=not self.continue_training)
            except KeyboardInterrupt:
                self.interrupted = True
                for callback in self.callbacks:
                    if isinstance(callback, ProgressBarCallback):
                        callback.on_training_end()
            wall = time.perf_counter() - started
            steps = int(model.num_timesteps) - done
            self.timing.update({
                "end_timesteps": int(model.num_timesteps), "timesteps": steps,
                "wall_time_s": wall, "steps_per_second": steps / wall if wall > 0 else None,
                "env_time_s": timed.env_time if timed else None,
                "env_time_share": timed.env_time / wall if timed and wall > 0 else None,
                "interrupted": self.interrupted})

        def save_trained_model(self, model: Any) -> None:
            paths = self.paths
            model.save(paths.model)
            norm = model.get_vec_normalize_env()
            if norm is not None:
                norm.save(paths.vecnormalize)
            if hasattr(model, "save_replay_buffer") and self.save_replay_buffer:
                model.save_replay_buffer(paths.replay_buffer)
            for link, target in ((paths.zoo_model, "model.zip"),
                                 (os.path.join(paths.zoo_params, "vecnormalize.pkl"),
                                  os.path.join("..", "vecnormalize.pkl"))):
                if norm is None and target.endswith(".pkl"):
                    continue
                if not os.path.lexists(link):
                    os.symlink(target, link)
            if self.timing:
                history = []
                if os.path.exists(paths.timing):
                    with open(paths.timing, encoding="utf-8") as stream:
                        history = json.load(stream)
                with open(paths.timing, "w", encoding="utf-8") as stream:
                    json.dump([*history, self.timing], stream, indent=2)

    return FlexArmExperiment


def __getattr__(name: str) -> Any:
    # FlexArmExperiment subclasses rl_zoo3's ExperimentManager (torch, SB3, optuna): built on
    # first use so that importing this module stays cheap.
    if name == "FlexArmExperiment":
        cls = _experiment_class()
        globals()[name] = cls
        return cls
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


# --------------------------------------------------------------------------------------------
# Command line
# --------------------------------------------------------------------------------------------


def build_parser() -> argparse.ArgumentParser:
    from rl_zoo3.utils import ALGOS

    from agents.residual import RESIDUALS

    parser = OneLineErrorParser(
        prog="python -m agents.train",
        description="Train an SB3 / sb3-contrib agent on a FlexArm environment through "
                    "rl_zoo3 (hyperparameters: configs/<algo>.yaml), on the batched env.",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog="example: python -m agents.train --algo ppo --timesteps 200000 --seed 0 "
               "--out runs/ppo\n         python -m agents.train --out runs/ppo --resume "
               "--timesteps 400000\n         python -m agents.train --algo sac --out "
               "runs/study -optimize --storage study.db --study-name sac-reach")
    add = parser.add_argument
    add("--algo", choices=sorted(set(ALGOS) - set(DISCRETE_ONLY)),
        help="algorithm (required unless --resume)")
    add("--env", default="FlexArm2BT-v0", help="env id (default %(default)s)")
    add("--timesteps", type=int, default=None,
        help="total timesteps (a trial's, with -optimize; default: the config's n_timesteps)")
    add("--seed", type=int, default=None,
        help="random seed (default: drawn at random, printed and saved)")
    add("--n-envs", type=int, default=None, help="parallel envs (default: the config's)")
    add("--out", required=True, metavar="DIR", help="run folder")
    group = parser.add_mutually_exclusive_group()
    group.add_argument("--resume", action="store_true",
                       help="continue the run in --out (its saved configuration)")
    group.add_argument("--force", action="store_true", help="overwrite a run already in --out")
    add("--hyperparams", nargs="+", metavar="KEY=VALUE",
        help="override hyperparameters (values in YAML: 1e-3, [64, 64], "
             "'dict(net_arch=[64])')")
    add("--env-kwargs", nargs="+", metavar="KEY=VALUE",
        help="env keyword arguments (e.g. task=suppress); they replace the config's")
    add("--hyperparams-file", default=None, metavar="YAML",
        help="zoo hyperparameter file (default configs/<algo>.yaml, else zoo's own)")
    add("--vec-env", choices=("native", "dummy"), default="native",
        help="native: the batched env's SB3 adapter; dummy: zoo's DummyVecEnv of single "
             "envs (default %(default)s)")
    add("--residual", choices=RESIDUALS, default=None,
        help="learn a residual on this controller's action (agents.residual)")
    add("--residual-scale", type=float, default=1.0,
        help="multiplier of the residual action (default %(default)s)")
    add("--eval-freq", type=int, default=20_000,
        help="timesteps between evaluations, 0: none (default %(default)s)")
    add("--eval-episodes", type=int, default=8,
        help="episodes an evaluation (default %(default)s)")
    add("--checkpoint-freq", type=int, default=50_000,
        help="timesteps between checkpoints, 0: none (default %(default)s)")
    add("--save-replay-buffer", action=argparse.BooleanOptionalAction, default=True,
        help="off-policy algorithms: save the replay buffer with the model (default: yes)")
    add("--torch-threads", type=int, default=1,
        help="torch.set_num_threads (default %(default)s; 0: torch's default)")
    add("--device", default="cpu", help="torch device (default %(default)s)")
    add("--no-progress", action="store_true", help="no progress bar")
    opt = parser.add_argument_group("hyperparameter optimisation (rl_zoo3 and Optuna)")
    opt.add_argument("-optimize", "--optimize-hyperparameters", action="store_true",
                     help="run an Optuna study instead of one training run")
    opt.add_argument("--storage", default=None,
                     help="Optuna storage shared by workers: a file (sqlite:///study.db, or "
                          "a path ending .log for a journal file) or an RDB URL")
    opt.add_argument("--study-name", default=None, help="the study (workers share it)")
    opt.add_argument("--n-trials", type=int, default=500, help="trials of this worker")
    opt.add_argument("--max-total-trials", type=int, default=None,
                     help="trials of the whole study, over all workers")
    opt.add_argument("--n-jobs", type=int, default=1, help="threads of this worker")
    opt.add_argument("--sampler", choices=("random", "tpe", "auto"), default="tpe")
    opt.add_argument("--pruner", choices=("halving", "median", "none"), default="median")
    opt.add_argument("--n-startup-trials", type=int, default=10)
    opt.add_argument("--n-evaluations", type=int, default=None,
                     help="evaluations a trial (pruning points)")
    opt.add_argument("--optimization-log-path", default=None,
                     help="save each trial's evaluations and best model here")
    opt.add_argument("--trial-id", type=int, default=None,
                     help="train with this trial's hyperparameters from --storage/--study-name")
    opt.add_argument("--no-optim-plots", action="store_true", help="no Optuna plots")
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


def _run_settings(args: argparse.Namespace, paths: RunPaths) -> dict[str, Any]:
    """What a run is made of: from the command line, or the saved run for ``--resume``."""
    import numpy as np

    if not args.resume:
        if args.algo is None:
            raise TrainingError("--algo is required unless --resume is given")
        custom = parse_assignments(args.hyperparams, "--hyperparams")
        if args.n_envs is not None:
            custom["n_envs"] = args.n_envs
        seed = args.seed if args.seed is not None else int(
            np.random.SeedSequence().entropy % (2**31))
        return {"algo": args.algo, "env_id": args.env, "seed": int(seed),
                "vec_env": args.vec_env, "residual": args.residual,
                "residual_scale": args.residual_scale, "eval_freq": args.eval_freq,
                "eval_episodes": args.eval_episodes, "checkpoint_freq": args.checkpoint_freq,
                "save_replay_buffer": args.save_replay_buffer,
                "hyperparams_file": args.hyperparams_file or config_file(args.algo),
                "custom": custom or None,
                "env_kwargs": parse_assignments(args.env_kwargs, "--env-kwargs")}
    if not (os.path.isfile(paths.config) and os.path.isfile(paths.model)):
        raise TrainingError(f"--resume: {args.out} holds no run to resume (needs config.yaml "
                            "and model.zip)")
    import yaml

    with open(paths.config, encoding="utf-8") as stream:
        saved = yaml.safe_load(stream)
    if not isinstance(saved, dict) or "hyperparams" not in saved or "algo" not in saved:
        raise TrainingError(f"--resume: {paths.config} is not a run configuration of this "
                            "version of agents.train")
    if args.algo is not None and args.algo != saved["algo"]:
        raise TrainingError(f"--resume: the run in {args.out} is {saved['algo']}, not "
                            f"{args.algo}")
    return {**saved, "custom": None}


def _main(args: argparse.Namespace, argv: list[str]) -> int:
    import gymnasium as gym
    import torch
    import yaml
    from stable_baselines3.common.utils import set_random_seed

    import flexarm_env

    if os.path.exists(args.out) and not os.path.isdir(args.out):
        raise TrainingError(f"--out {args.out} exists and is not a folder")
    if args.env not in gym.registry:
        raise TrainingError(f"unknown env id {args.env!r} (FlexArm ids: "
                            f"{', '.join(flexarm_env.ENV_IDS)})")
    paths = RunPaths(args.out, args.env)
    run = _run_settings(args, paths)
    paths = RunPaths(args.out, run["env_id"])
    optimize = args.optimize_hyperparameters
    if not (args.resume or optimize or args.force) and paths.holds_run():
        raise TrainingError(f"{args.out} already holds a run; pass --resume to continue it "
                            "or --force to overwrite it")
    if args.torch_threads > 0:
        torch.set_num_threads(args.torch_threads)
    set_random_seed(run["seed"])
    done = 0
    if args.resume:
        from rl_zoo3.utils import ALGOS

        done = int(ALGOS[run["algo"]].load(paths.model, device="cpu").num_timesteps)
    timesteps = args.timesteps if args.timesteps is not None else (
        run["n_timesteps"] if args.resume else 0)
    experiment = _experiment_class()(
        args, out=args.out, vec_env=run["vec_env"], residual=run["residual"],
        residual_scale=run["residual_scale"],
        saved_hyperparams=run["hyperparams"] if args.resume else None, seed_shift=done,
        clear=args.force and not optimize,
        algo=run["algo"], env_id=run["env_id"], tensorboard_log=paths.tensorboard,
        n_timesteps=int(timesteps), eval_freq=run["eval_freq"],
        n_eval_episodes=run["eval_episodes"], n_eval_envs=min(run["eval_episodes"], 8),
        save_freq=run["checkpoint_freq"], hyperparams=run["custom"],
        env_kwargs=run["env_kwargs"], trained_agent=paths.model if args.resume else "",
        optimize_hyperparameters=optimize, storage=args.storage, study_name=args.study_name,
        n_trials=args.n_trials, max_total_trials=args.max_total_trials, n_jobs=args.n_jobs,
        sampler=args.sampler, pruner=args.pruner,
        optimization_log_path=args.optimization_log_path,
        n_startup_trials=args.n_startup_trials, n_evaluations=args.n_evaluations,
        seed=run["seed"], save_replay_buffer=run["save_replay_buffer"], verbose=1,
        device=args.device, config=run["hyperparams_file"],
        show_progress=not args.no_progress, trial_id=args.trial_id)
    setup = experiment.setup_experiment()
    if setup is None:
        experiment.hyperparameters_optimization()
        return 0
    model, saved_hyperparams = setup
    command = "python -m agents.train " + " ".join(shlex.quote(a) for a in argv)
    previous = run.get("commands", [])
    record = {key: run[key] for key in ("algo", "env_id", "seed", "vec_env", "residual",
                                        "residual_scale", "eval_freq", "eval_episodes",
                                        "checkpoint_freq", "save_replay_buffer",
                                        "hyperparams_file")}
    record.update({"env_kwargs": dict(experiment.env_kwargs), "n_envs": experiment.n_envs,
                   "n_timesteps": experiment.n_timesteps,
                   "hyperparams": dict(saved_hyperparams), "versions": _versions(),
                   "commands": [*previous, command]})
    with open(paths.config, "w", encoding="utf-8") as stream:
        yaml.safe_dump(record, stream, sort_keys=False)
    print(f"{run['algo'].upper()} on {run['env_id']} {record['env_kwargs'] or ''}"
          f"{' residual on ' + run['residual'] if run['residual'] else ''}: seed {run['seed']}, "
          f"{experiment.n_envs} envs ({run['vec_env']}), target {experiment.n_timesteps} "
          f"timesteps, run folder {args.out}", flush=True)
    experiment.learn(model)
    experiment.save_trained_model(model)
    model.get_env().close()
    timing = experiment.timing
    if experiment.interrupted:
        print(f"\ninterrupted at {model.num_timesteps} timesteps; saved {paths.model} and its "
              "normalisation. Continue with --resume.", flush=True)
        return 130
    if timing.get("timesteps"):
        print(f"trained {timing['timesteps']} timesteps in {timing['wall_time_s']:.1f} s "
              f"({timing['steps_per_second']:.0f} steps/s, "
              f"{100 * timing['env_time_share']:.0f} % of the time in the env); total "
              f"{model.num_timesteps}; saved {paths.model}", flush=True)
    return 0


def _versions() -> dict[str, str]:
    import gymnasium
    import rl_zoo3
    import sb3_contrib
    import stable_baselines3
    import torch

    import flexarm_env

    return {"python": sys.version.split()[0], "flexarm_env": flexarm_env.__version__,
            "rl_zoo3": rl_zoo3.__version__, "stable_baselines3": stable_baselines3.__version__,
            "sb3_contrib": sb3_contrib.__version__, "gymnasium": str(gymnasium.__version__),
            "torch": str(torch.__version__)}


if __name__ == "__main__":
    sys.exit(main())
