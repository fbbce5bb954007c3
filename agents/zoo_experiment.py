"""rl_zoo3's ``ExperimentManager`` for the FlexArm environments (:class:`FlexArmExperiment`)
and its callbacks: what :mod:`agents.train` adds to zoo.

Imports torch, SB3, rl_zoo3 and Optuna at module level, so :mod:`agents.train` imports this
module only when it trains (``agents.train.FlexArmExperiment`` loads it on first use).
"""

from __future__ import annotations

import argparse
import contextlib
import os
import pickle
import shutil
import signal
import threading
import time
from collections.abc import Iterator
from typing import Any

import gymnasium as gym
import numpy as np
import yaml
from rl_zoo3.exp_manager import ExperimentManager
from rl_zoo3.utils import ALGOS
from stable_baselines3.common.callbacks import (
    BaseCallback,
    CheckpointCallback,
    EvalCallback,
    ProgressBarCallback,
)
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.vec_env import (
    DummyVecEnv,
    VecEnvWrapper,
    VecFrameStack,
    VecMonitor,
    VecNormalize,
)

from agents.residual import ResidualLQR, ResidualLQRVecEnv
from agents.run_folder import (
    EVAL_SEED_OFFSET,
    REWARD_TERMS,
    VALIDATION_SEED,
    ZOO_KEYS,
    RunPaths,
    TrainingError,
)

__all__ = ["FlexArmExperiment", "RewardTermsCallback", "SameEpisodesVecEnv",
           "SaveBestVecNormalize", "StopOnSignal"]

#: Algorithms whose policy is a diagonal Gaussian with a state-independent ``log_std_init``:
#: the tuner adds it to zoo's search space.
GAUSSIAN_ON_POLICY = ("a2c", "ppo", "ppo_lstm", "trpo")
#: Ranges the tuner adds to zoo's samplers: the initial log standard deviation of the action
#: (on-policy algorithms; uniform in the log, so log-uniform in the standard deviation), and
#: the residual's scale (``--residual``; log-uniform).
LOG_STD_INIT_RANGE = (-4.0, -0.5)
RESIDUAL_SCALE_RANGE = (0.1, 1.0)
#: Off-policy algorithms whose gradient steps a trial sets from its sampled replay ratio.
OFF_POLICY = ("ddpg", "sac", "td3", "tqc")
#: Gradient steps per collected transition the tuner searches for :data:`OFF_POLICY`
#: (log-uniform). zoo's sampler sets ``gradient_steps = train_freq``, one update per
#: transition for one env but one per ``n_envs`` transitions for ``n_envs`` of them.
REPLAY_RATIO_RANGE = (0.125, 2.0)
#: Value of one successful evaluation episode in a trial's score (:func:`tuning_score`).
SUCCESS_VALUE = 1000.0


class RewardTermsCallback(BaseCallback):
    """Logs the mean of each reward term of ``info`` per step (``reward_terms/*``)."""

    def _on_step(self) -> bool:
        infos = self.locals.get("infos") or ()
        for key in REWARD_TERMS:
            values = [info[key] for info in infos if key in info]
            if values:
                self.logger.record_mean(f"reward_terms/{key}", sum(values) / len(values))
        return True


class StopOnSignal(BaseCallback):
    """Ends ``model.learn`` at the next environment step after SIGINT or SIGTERM.

    Inside :meth:`installed` the two signals only set :attr:`received`; the callback then
    returns False, so SB3 leaves its loop normally (``on_training_end`` included) and the run
    is saved. A signal raised as ``KeyboardInterrupt`` wherever it lands can break library
    code in the middle: landing in the lock tqdm creates in SB3's log dump, it came out as an
    ``AttributeError`` and the run was lost. A second signal raises ``KeyboardInterrupt`` at
    once, for a loop that no longer steps.
    """

    def __init__(self) -> None:
        super().__init__()
        #: The first signal received (None: none yet).
        self.received: int | None = None

    def _handle(self, signum: int, frame: Any) -> None:
        if self.received is not None:
            raise KeyboardInterrupt
        self.received = signum

    @contextlib.contextmanager
    def installed(self) -> Iterator[StopOnSignal]:
        """Route SIGINT and SIGTERM to this callback (main thread only; elsewhere signals
        keep their handlers, which Python only runs in the main thread anyway)."""
        if threading.current_thread() is not threading.main_thread():
            yield self
            return
        previous = {sig: signal.signal(sig, self._handle)
                    for sig in (signal.SIGINT, signal.SIGTERM)}
        try:
            yield self
        finally:
            for sig, handler in previous.items():
                signal.signal(sig, handler)

    def _on_step(self) -> bool:
        return self.received is None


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

class SameEpisodesVecEnv(VecEnvWrapper):
    """Reseeds the wrapped VecEnv at every ``reset()``, so that each evaluation
    (``evaluate_policy`` resets once, then the arms auto-reset) replays the same episodes:
    arm ``i`` starts from seed ``seed + i``, and its later episodes follow from it.

    It also keeps ``is_success`` of each arm's first episode since the last reset: with one
    arm an evaluation episode (as :mod:`agents.train` builds it), :attr:`successes` are
    those of the evaluation.
    """

    def __init__(self, venv: Any, seed: int):
        super().__init__(venv)
        self.base_seed = int(seed)
        self.first_success: list[bool | None] = [None] * self.num_envs
        self._first_done = [False] * self.num_envs

    @property
    def successes(self) -> int | None:
        """Successful first episodes since the last reset (None: no episode reported one)."""
        known = [s for s in self.first_success if s is not None]
        return sum(known) if known else None

    def reset(self) -> Any:
        self.first_success = [None] * self.num_envs
        self._first_done = [False] * self.num_envs
        self.venv.seed(self.base_seed)
        return self.venv.reset()

    def step_wait(self) -> Any:
        observations, rewards, dones, infos = self.venv.step_wait()
        for i in np.flatnonzero(dones):
            if not self._first_done[i]:
                self._first_done[i] = True
                if "is_success" in infos[i]:
                    self.first_success[i] = bool(infos[i]["is_success"])
        return observations, rewards, dones, infos


def tuning_score(mean_return: float, successes: int | None) -> float:
    """An Optuna trial's value: ``SUCCESS_VALUE * successes + mean return``, or the mean
    return where the env reports no success. Successes first, then return (mean returns
    above -1000), as ``agents.select_checkpoint`` ranks models; zoo's own objective, the mean
    return alone, prefers on ``reach`` policies that get close fast but settle less often."""
    return float(mean_return) + (0.0 if successes is None else SUCCESS_VALUE * successes)


def gradient_steps_for(replay_ratio: float, train_freq: int, n_envs: int) -> int:
    """Gradient steps a ``train_freq``-step rollout of ``n_envs`` envs gets at
    `replay_ratio` updates per transition (at least one)."""
    return max(1, round(replay_ratio * train_freq * n_envs))


class _ScoredTrial:
    """An Optuna trial whose reported values are :func:`tuning_score` of the last evaluation
    of `experiment`'s evaluation env (zoo's ``TrialEvalCallback`` reports the mean return);
    the success count and the mean return of each report are kept as the trial's user
    attributes."""

    def __init__(self, trial: Any, experiment: FlexArmExperiment):
        self._trial, self._experiment = trial, experiment

    def __getattr__(self, name: str) -> Any:
        return getattr(self._trial, name)

    def score(self, mean_return: float) -> float:
        successes = self._experiment.evaluation_env.successes
        self._trial.set_user_attr("mean_return", float(mean_return))
        self._trial.set_user_attr("successes", successes)
        return tuning_score(mean_return, successes)

    def report(self, value: float, step: int) -> None:
        self._trial.report(self.score(value), step)


class FlexArmExperiment(ExperimentManager):
    """zoo's ``ExperimentManager`` on the batched FlexArm env, writing an agents run folder.

    Parameters
    ----------
    args : argparse.Namespace
        Saved as zoo's ``args.yml``.
    out : str
        The run folder (zoo's ``save_path`` and ``log_folder``).
    vec_env : {"native", "dummy"}
        The batched env's SB3 adapter, or zoo's ``DummyVecEnv`` of single envs.
    residual : {None, "lqr"}
        Train a residual on the full-state LQR (:mod:`agents.residual`).
    residual_scale : float
        Multiplier of the residual action.
    residual_fade : float, optional
        Joint-angle error [rad] below which the residual fades out (:mod:`agents.residual`).
    saved_hyperparams : dict, optional
        A resumed run's hyperparameters, used instead of the zoo file.
    seed_shift : int
        Added to the training envs' seed (the steps a resumed run has done).
    start_vecnormalize : str, optional
        With `warm_start`, the ``VecNormalize`` statistics of the model training starts from
        (None: the config's normalisation starts afresh); a resumed run uses its own.
    warm_start : bool
        ``trained_agent`` starts a new run (``--init-from``): its step count starts at zero.
    clear : bool
        Remove a previous run's files from `out` once the hyperparameters are read.
    **kwargs
        Keywords of ``ExperimentManager`` (``algo``, ``env_id``, ``seed``, ...).
    """

    def __init__(self, args: argparse.Namespace, out: str, vec_env: str = "native",
                 residual: str | None = None, residual_scale: float = 1.0,
                 residual_fade: float | None = None,
                 saved_hyperparams: dict[str, Any] | None = None, seed_shift: int = 0,
                 clear: bool = False, start_vecnormalize: str | None = None,
                 warm_start: bool = False, **kwargs: Any):
        super().__init__(args, log_folder=out, **kwargs)
        self.paths = RunPaths(out, self.env_name.gym_id)
        self.save_path, self.params_path = out, self.paths.zoo_params
        self.native, self.residual, self.residual_scale, self.residual_fade = (
            vec_env == "native", residual, residual_scale, residual_fade)
        self.saved_hyperparams, self.seed_shift, self.clear = (
            saved_hyperparams, seed_shift, clear)
        self.start_vecnormalize = start_vecnormalize if warm_start else (
            self.paths.vecnormalize)
        self.warm_start = warm_start
        self.monitor_kwargs = {"info_keywords": ("is_success",)}
        self.interrupted = False
        #: The last evaluation env built (scores the Optuna trial it evaluates).
        self.evaluation_env: SameEpisodesVecEnv | None = None

    def read_hyperparameters(self) -> tuple[dict[str, Any], dict[str, Any]]:
        if self.saved_hyperparams is not None:
            return dict(self.saved_hyperparams), dict(sorted(self.saved_hyperparams.items()))
        try:
            hyper, saved = super().read_hyperparameters()
        except (OSError, ValueError, KeyError, yaml.YAMLError) as exc:
            raise TrainingError(f"{self.config}: {exc}".replace("\n", " ")) from None
        if "replay_ratio" in hyper:  # a tuned off-policy trial (load_trial)
            ratio = hyper.pop("replay_ratio")
            if "gradient_steps" not in (self.custom_hyperparams or {}):
                hyper["gradient_steps"] = gradient_steps_for(
                    ratio, hyper.get("train_freq", 1), hyper.get("n_envs", 1))
            saved = dict(sorted(hyper.items()))
        import inspect

        allowed = set(inspect.signature(ALGOS[self.algo].__init__).parameters)
        unknown = sorted(set(hyper) - allowed - set(ZOO_KEYS))
        if unknown:
            raise TrainingError(f"unknown {self.algo.upper()} hyperparameter(s) "
                                f"{', '.join(unknown)} in {self.config} or --hyperparams")
        return hyper, saved

    def _save_config(self, saved_hyperparams: dict[str, Any]) -> None:
        # zoo's record as rl_zoo3.enjoy reads it: env kwargs as a dict, and the residual
        # as the single-env wrapper that reproduces it.
        saved = dict(saved_hyperparams)
        if self.warm_start:  # the network and statistics are the starting model's
            saved.pop("policy_kwargs", None)
            if self.start_vecnormalize and os.path.isfile(self.start_vecnormalize):
                with open(self.start_vecnormalize, "rb") as stream:
                    stats = pickle.load(stream)
                saved["normalize"] = repr({"norm_obs": bool(stats.norm_obs),
                                           "norm_reward": bool(stats.norm_reward)})
        if self.residual and "env_wrapper" not in saved:
            law = {"scale": self.residual_scale}
            if self.residual_fade is not None:
                law["fade"] = self.residual_fade
            saved["env_wrapper"] = [{"agents.residual.ResidualLQR": law}]
        self.args = argparse.Namespace(**{**vars(self.args),
                                          "env_kwargs": dict(self.env_kwargs)})
        super()._save_config(saved)

    def create_log_folder(self) -> None:
        for path in self.paths.owned() if self.clear else ():
            if os.path.isdir(path) and not os.path.islink(path):
                shutil.rmtree(path)
            elif os.path.lexists(path):
                os.remove(path)
        super().create_log_folder()

    def evaluation_seed(self) -> int:
        """Seed of the evaluation env's first arm. A training run's own (``seed + 10000``);
        every Optuna trial of every worker: :data:`VALIDATION_SEED`, so that trials are
        compared on the same episodes (``--eval-episodes 50`` with the native env: exactly
        ``agents.select_checkpoint``'s validation episodes)."""
        return VALIDATION_SEED if self.optimize_hyperparameters else (
            self.seed + EVAL_SEED_OFFSET)

    def objective(self, trial: Any) -> float:
        """zoo's objective scored by :func:`tuning_score`, with :data:`LOG_STD_INIT_RANGE`
        (on-policy Gaussian policies), for a residual :data:`RESIDUAL_SCALE_RANGE`, and for
        :data:`OFF_POLICY` algorithms :data:`REPLAY_RATIO_RANGE` (which replaces zoo's
        ``gradient_steps``; the trial keeps the value as a user attribute) added to zoo's
        sampler. zoo has no hook for these, so its sampler is wrapped for the duration of the
        trial, and the trial it is given reports scores."""
        from rl_zoo3.hyperparams_opt import HYPERPARAMS_SAMPLER

        zoo_sampler = HYPERPARAMS_SAMPLER[self.algo]

        def sampler(trial: Any, n_actions: int, n_envs: int,
                    additional_args: dict[str, Any]) -> dict[str, Any]:
            params = zoo_sampler(trial, n_actions, n_envs, additional_args)
            if self.algo in GAUSSIAN_ON_POLICY:
                params["policy_kwargs"] = {**params.get("policy_kwargs", {}),
                                           "log_std_init": trial.suggest_float(
                                               "log_std_init", *LOG_STD_INIT_RANGE)}
            if self.residual:
                self.residual_scale = trial.suggest_float(
                    "residual_scale", *RESIDUAL_SCALE_RANGE, log=True)
            if self.algo in OFF_POLICY:
                ratio = trial.suggest_float("replay_ratio", *REPLAY_RATIO_RANGE, log=True)
                params["gradient_steps"] = gradient_steps_for(ratio, params["train_freq"], n_envs)
                trial.set_user_attr("gradient_steps", params["gradient_steps"])
            return params

        scored = _ScoredTrial(trial, self)
        HYPERPARAMS_SAMPLER[self.algo] = sampler
        try:
            return scored.score(super().objective(scored))
        finally:
            HYPERPARAMS_SAMPLER[self.algo] = zoo_sampler

    def load_trial(self, storage: str, study_name: str, trial_id: int | None = None,
                   convert: bool = True) -> dict[str, Any]:
        """zoo's ``load_trial`` (``--trial-id``) for a study of :meth:`objective`: its
        ``log_std_init`` goes into ``policy_kwargs``, its ``residual_scale`` becomes the
        run's (which then needs ``--residual``), and its ``replay_ratio`` is passed on for
        :meth:`read_hyperparameters` to turn into ``gradient_steps`` at the run's
        ``n_envs``."""
        from rl_zoo3.hyperparams_opt import HYPERPARAMS_CONVERTER

        params = dict(super().load_trial(storage, study_name, trial_id, convert=False))
        log_std_init, scale = params.pop("log_std_init", None), params.pop("residual_scale", None)
        ratio = params.pop("replay_ratio", None)
        if scale is not None:
            if not self.residual:
                raise TrainingError(f"trial {trial_id} of {study_name} tuned a residual "
                                    "policy: pass --residual")
            self.residual_scale = float(scale)
        if not convert:
            return params
        hyperparams = HYPERPARAMS_CONVERTER[self.algo](params)
        if ratio is not None:  # gradient steps from the run's n_envs: read_hyperparameters
            hyperparams.pop("gradient_steps", None)
            hyperparams["replay_ratio"] = float(ratio)
        if log_std_init is not None:
            hyperparams["policy_kwargs"] = {**hyperparams.get("policy_kwargs", {}),
                                            "log_std_init": float(log_std_init)}
        return hyperparams

    def create_envs(self, n_envs: int, eval_env: bool = False, no_log: bool = False):
        seed = self.evaluation_seed() if eval_env else self.seed + self.seed_shift
        env_kwargs = dict(self.eval_env_kwargs if eval_env else self.env_kwargs)
        log = not (eval_env or no_log)
        if self.native:
            from flexarm_env.envs.sb3 import FlexArmSB3VecEnv

            if self.env_wrapper is not None:
                raise TrainingError("env_wrapper (gym wrappers of single envs) needs "
                                    "--vec-env dummy")
            config = gym.spec(self.env_name.gym_id).kwargs.get("config")
            env = FlexArmSB3VecEnv(num_envs=n_envs, config=config, **env_kwargs)
            env.seed(seed)
            if self.residual:
                env = ResidualLQRVecEnv(env, scale=self.residual_scale,
                                        env_id=self.env_name.gym_id, fade=self.residual_fade)
            monitor = os.path.join(self.save_path, f"train_{self.seed_shift}")
            env = VecMonitor(env, filename=monitor if log else None,
                             **self.monitor_kwargs)
        else:
            inner, wrapper = self.env_wrapper, self.env_wrapper
            if self.residual:
                def wrapper(env):
                    return ResidualLQR(inner(env) if inner else env, self.residual_scale,
                                       fade=self.residual_fade)
            env = make_vec_env(
                gym.spec(self.env_name.gym_id).make, n_envs=n_envs, seed=seed,
                env_kwargs=env_kwargs, monitor_dir=self.save_path if log else None,
                wrapper_class=wrapper, vec_env_cls=DummyVecEnv,
                monitor_kwargs=self.monitor_kwargs)
        if self.vec_env_wrapper is not None:
            env = self.vec_env_wrapper(env)
        if eval_env:
            env = self.evaluation_env = SameEpisodesVecEnv(env, seed)
        env = self._maybe_normalize(env, eval_env)
        if self.frame_stack is not None:  # as zoo stacks: the normalised observations
            env = VecFrameStack(env, self.frame_stack)
        return env

    def _maybe_normalize(self, env: Any, eval_env: bool) -> Any:
        statistics = self.start_vecnormalize if self.continue_training else None
        if statistics is None or not os.path.isfile(statistics):
            return super()._maybe_normalize(env, eval_env)
        env = VecNormalize.load(statistics, env)
        # frozen statistics (agents.distill's) stay frozen; a run's go on updating
        env.training = env.training and not eval_env
        env.norm_reward = env.norm_reward and not eval_env
        return env

    def create_callbacks(self) -> None:
        super().create_callbacks()
        for callback in self.callbacks:
            if isinstance(callback, CheckpointCallback):
                callback.save_path = self.paths.checkpoints
                callback.save_vecnormalize = True
            elif isinstance(callback, EvalCallback):
                best = SaveBestVecNormalize(self.paths.best_vecnormalize)
                callback.callback_on_new_best, best.parent = best, callback
        self.callbacks.append(RewardTermsCallback())

    def learn(self, model: Any) -> None:
        resumed = self.continue_training and not self.warm_start
        done = int(model.num_timesteps) if resumed else 0
        if self.n_timesteps <= done:
            print(f"{self.save_path}: already at {done} timesteps (target "
                  f"{self.n_timesteps}); nothing to do", flush=True)
            return
        started = time.perf_counter()
        stop = StopOnSignal()
        try:
            with stop.installed():
                model.learn(self.n_timesteps - done, callback=[*self.callbacks, stop],
                            reset_num_timesteps=not resumed)
        except KeyboardInterrupt:  # a second signal, or one before the handlers were in
            self.interrupted = True
            for callback in self.callbacks:
                if isinstance(callback, ProgressBarCallback):
                    callback.on_training_end()
        self.interrupted = self.interrupted or stop.received is not None
        wall = time.perf_counter() - started
        print(f"trained {int(model.num_timesteps) - done} timesteps in {wall:.1f} s; total "
              f"{model.num_timesteps}", flush=True)

    def save_trained_model(self, model: Any) -> None:
        """Save the model, its normalisation and (if asked) its replay buffer. A first SIGINT
        or SIGTERM meanwhile does not cut the files short (:class:`StopOnSignal`; the run ends
        right after anyway); a second one does."""
        paths = self.paths
        with StopOnSignal().installed():
            model.save(paths.model)
            norm = model.get_vec_normalize_env()
            if norm is not None:
                norm.save(paths.vecnormalize)
            if hasattr(model, "save_replay_buffer") and self.save_replay_buffer:
                model.save_replay_buffer(paths.replay_buffer)
        links = [(paths.zoo_model, "model.zip")]
        if norm is not None:
            links.append((os.path.join(paths.zoo_params, "vecnormalize.pkl"),
                          os.path.join("..", "vecnormalize.pkl")))
        for link, target in links:
            if not os.path.lexists(link):
                os.symlink(target, link)
        print(f"saved {paths.model}", flush=True)
