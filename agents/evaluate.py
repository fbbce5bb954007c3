"""Side-by-side evaluation of LQR, PD, zero torque and trained SB3 agents on the same episodes.

Usage::

    python -m agents.evaluate --policy lqr lqr-output zero pd ppo:runs/ppo sac:runs/sac \\
        --task reach --episodes 50 --seed 0 --out results/reach [--force]

Every policy runs the same seeded episodes: one natively batched env with ``--episodes`` arms,
reset with ``seed`` (arm ``i`` gets seed ``seed + i``, the episode a single env reset with that
seed would give). Each arm's first episode is recorded, up to its end (termination or the time
limit).

``--plant-config YAML`` runs the episodes on another arm (with the env's settings): the
model-based controllers are designed on it, the SB3 agents act as trained on the env's own
arm. ``--hold-unmodelled`` feeds those agents 0 in the observation entries that the env's own
arm cannot produce (:func:`unmodelled_on_own_arm`: on FlexArm2BT-v0 link 2's out-of-plane
deflection and rate, which its basis has no coordinate for), the value they always had in
training; without it a plant whose link 2 sags out of plane shows them an input they never
saw.

Policies
    ``lqr``          full-state LQR (privileged: reads the model state), :mod:`agents.lqr`
    ``lqr-output``   the same gain on a steady-state Kalman filter of the observations
    ``mpc``          linear MPC within the torque limits (privileged), :mod:`agents.mpc`
    ``mpc-output``   the same MPC on the Kalman estimate of ``lqr-output``
    ``zero``         zero torque
    ``pd``           joint PD with gravity compensation (:mod:`agents.baselines`)
    ``optimal``      ``suppress`` only: the torque-limited optimum of each episode, planned
                     from its initial state on the linearised model and run open loop
                     (privileged, :mod:`agents.bound`): the least RMS tip deflection any
                     controller within the torque limits can reach, up to the
                     linearisation error
    ``ppo:PATH``, ``sac:PATH``, ``tqc:PATH``
                     an SB3 model: a ``.zip`` file, or a training run folder (its
                     ``best_model.zip`` if there is one, else ``model.zip``); the
                     ``VecNormalize`` statistics saved beside it are applied to the observations,
                     and the ``frame_stack`` of rl_zoo3's ``<folder>/<env id>/config.yml``.
                     A run trained with ``--residual lqr`` (its ``config.yaml``) is evaluated
                     as trained: its action added to full-state LQR's.
    NAME             a shipped reference agent (``python -m agents.shipped list``)

Metrics (per episode; the summary gives mean and std over episodes)
    ``return``               sum of rewards
    ``success``              ``info["is_success"]`` at the episode's last step (tip within the
                             success tolerance of the target, slower than the success speed, not
                             terminated)
    ``settling_time``        [s] the start of the final unbroken run of successful steps; None
                             if the episode does not end in success
    ``rms_tip_deflection``   [m] RMS over the steps of the norm of the four tip deflections
                             (in-plane and out-of-plane, both links) minus their quasi-static
                             values: the vibration, not the sag under gravity
    ``peak_tip_deflection``  [m] its maximum
    ``peak_twist``           [rad] largest tip twist of either link minus its quasi-static value
    ``peak_ob_error``        [m] largest ``| |OB| - |OB_rigid| |`` (paper eq. 16)
    ``rms_torque``           [N m] RMS over the steps of the norm of the joint torques
    ``length``, ``terminated``
    ``return_terms``         the return split by reward term (``tip``, ``deflection``,
                             ``rate``, ``control``, ``termination``: the sums of
                             ``info["reward_<term>"]``)

Time per action (``timing`` beside each policy's summary: median and 99th percentile, ms;
wall time, so unlike everything else not reproducible to the digit): for MPC the wall time of
each arm's solve as the controller measures it (:attr:`agents.mpc.MPCLaw.action_times`); for
every other policy the wall time of each batched ``predict`` call divided by the arms it served
(an amortised figure: batching makes it smaller than one arm's latency). MPC's summary also
counts its QP solves and the solves that fell back to LQR.

Outputs in ``--out``: ``results.json`` (configuration, per-policy summary and per-episode
rows; with two policies or more, each one's paired differences from the first:
:func:`agents.report.paired_differences`), ``results.md`` (the summary table, the return by
reward term and the paired differences), ``episode.png`` (one
shared episode: tip error, tip deflection, twist and torques of every policy) and
``metrics.png`` (bar charts). Existing outputs are not overwritten without ``--force``.
Errors (unknown policy, missing model, unknown env id, ...) print one line and exit with
status 2.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import re
import sys
import time
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from agents.cliutils import OneLineErrorParser
from agents.report import METRICS, markdown_table, plot_episode, plot_metrics, write_markdown

__all__ = ["METRICS", "PolicySpec", "evaluate", "main", "parse_policy", "run_episodes"]

#: Policy names accepted by ``--policy`` (``ppo``, ``sac`` and ``tqc`` take ``:PATH``).
BUILTIN_POLICIES = ("lqr", "lqr-output", "mpc", "mpc-output", "zero", "pd", "optimal")
MODEL_POLICIES = ("ppo", "sac", "tqc")


OUTPUT_FILES = ("results.json", "results.md", "episode.png", "metrics.png")


class UserError(Exception):
    """A problem with the command line or its inputs, reported as one line."""


# --------------------------------------------------------------------------------------------
# Policies
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class PolicySpec:
    """One ``--policy`` entry: its kind (``lqr``, ``ppo``, ...), model path and label."""

    kind: str
    path: str | None
    text: str


def parse_policy(text: str) -> PolicySpec:
    """Parse a builtin policy name, ``ppo:PATH``, ``sac:PATH``, ``tqc:PATH`` or the name of a
    shipped agent (:mod:`agents.shipped`).

    Raises
    ------
    UserError
        For an unknown name or a model kind without a path.
    """
    kind, sep, path = text.partition(":")
    kind = kind.strip().lower()
    if kind in BUILTIN_POLICIES and not sep:
        return PolicySpec(kind, None, text)
    if not sep:
        from agents.shipped import shipped_agents

        shipped = shipped_agents().get(text.strip())
        if shipped is not None:
            return PolicySpec(shipped.algo, str(shipped.model), text)
    if kind in MODEL_POLICIES:
        if not path:
            raise UserError(f"policy {text!r} needs a model path: {kind}:PATH")
        return PolicySpec(kind, path, text)
    from agents.shipped import shipped_agents

    names = ", ".join(shipped_agents()) or "none"
    raise UserError(f"unknown policy {text!r} (choose from {', '.join(BUILTIN_POLICIES)}, "
                    f"{', '.join(k + ':PATH' for k in MODEL_POLICIES)}, or a shipped agent: "
                    f"{names})")


#: An SB3 ``CheckpointCallback`` model file's stem: ``<prefix>_<steps>_steps``.
CHECKPOINT = re.compile(r"(.+)_(\d+)_steps")


def resolve_model(spec: PolicySpec) -> tuple[str, str | None]:
    """``(model .zip, VecNormalize .pkl or None)`` of a model policy.

    A folder gives its ``best_model.zip`` (with ``best_vecnormalize.pkl`` if present, else
    ``vecnormalize.pkl``) or else ``model.zip`` (with ``vecnormalize.pkl``); a file gives
    itself with the ``vecnormalize.pkl`` beside it, and a checkpoint of SB3's
    ``CheckpointCallback`` (``rl_model_<N>_steps.zip``) the statistics saved with it
    (``rl_model_vecnormalize_<N>_steps.pkl``).
    """
    path = os.path.expanduser(spec.path or "")
    if os.path.isdir(path):
        best = os.path.join(path, "best_model.zip")
        final = os.path.join(path, "model.zip")
        if os.path.isfile(best):
            model = best
            norms = ("best_vecnormalize.pkl", "vecnormalize.pkl")
        elif os.path.isfile(final):
            model, norms = final, ("vecnormalize.pkl",)
        else:
            raise UserError(f"no model for policy {spec.text!r}: {path} has neither "
                            "best_model.zip nor model.zip")
        folder = path
    else:
        model = path if path.endswith(".zip") or os.path.isfile(path) else path + ".zip"
        if not os.path.isfile(model):
            raise UserError(f"model file not found for policy {spec.text!r}: {spec.path}")
        folder = os.path.dirname(model) or "."
        stem = os.path.splitext(os.path.basename(model))[0]
        # beside the model, else in rl_zoo3's layout (<env id>.zip, <env id>/vecnormalize.pkl)
        norms = ("vecnormalize.pkl", os.path.join(stem, "vecnormalize.pkl"))
        if os.path.basename(model) == "best_model.zip":
            norms = ("best_vecnormalize.pkl", "vecnormalize.pkl")
        checkpoint = CHECKPOINT.fullmatch(stem)
        if checkpoint:
            # SB3's CheckpointCallback: <prefix>_<N>_steps.zip beside
            # <prefix>_vecnormalize_<N>_steps.pkl; nothing else is that checkpoint's statistics
            prefix, steps = checkpoint.groups()
            name = f"{prefix}_vecnormalize_{steps}_steps.pkl"
            if not os.path.isfile(os.path.join(folder, name)):
                raise UserError(f"checkpoint {model} has no {name} beside it: its observation "
                                "statistics are needed to run it")
            norms = (name,)
    for name in norms:
        candidate = os.path.join(folder, name)
        if os.path.isfile(candidate):
            return model, candidate
    return model, None


class SB3Agent:
    """A loaded SB3 model with its observation normalisation and frame stack, as a
    ``predict`` policy.

    The observation goes through the ``VecNormalize`` statistics (if any), then a stack of the
    last `frame_stack` normalised observations, oldest first, zero-filled at an episode's
    start: what rl_zoo3's test env (``VecNormalize`` then ``VecFrameStack``) gives the model.
    `episode_start` marks the arms whose episode begins with this observation (``None``: all).
    `held` (a bool mask by observation entry, or None) marks entries fed to the model as 0
    whatever the env gives: those its training arm could not produce
    (:func:`unmodelled_on_own_arm`), so that on another arm the model sees them as in training.
    """

    def __init__(self, model: Any, normalizer: Any, deterministic: bool = True,
                 frame_stack: int = 1, held: Any = None):
        self.model = model
        self.normalizer = normalizer
        self.deterministic = deterministic
        self.frame_stack = int(frame_stack)
        self.held = None if held is None or not np.any(held) else np.asarray(held, bool)
        self._stack: np.ndarray | None = None
        #: ``(mean, std, clip)`` of frozen ``VecNormalize`` statistics, computed once and
        #: applied with VecNormalize's own arithmetic; None without them.
        self.observation_scaling = None
        if normalizer is not None and normalizer.norm_obs and not normalizer.training:
            rms = normalizer.obs_rms
            self.observation_scaling = (rms.mean, np.sqrt(rms.var + normalizer.epsilon),
                                        normalizer.clip_obs)

    def inputs(self, observation: Any, episode_start: Any = None) -> np.ndarray:
        """The model's input for `observation` (normalised and stacked); advances the stack."""
        obs = np.asarray(observation, dtype=np.float32)
        if self.held is not None:
            obs = obs.copy()
            obs[..., self.held] = 0.0
        if self.observation_scaling is not None:
            mean, std, clip = self.observation_scaling
            obs = np.clip((obs - mean) / std, -clip, clip).astype(np.float32)
        elif self.normalizer is not None:
            obs = self.normalizer.normalize_obs(obs).astype(np.float32)
        if self.frame_stack == 1:
            return obs
        rows = obs.reshape(-1, obs.shape[-1])
        width = rows.shape[1]
        stack = self._stack
        if stack is None or stack.shape[0] != rows.shape[0]:
            stack = self._stack = np.zeros((rows.shape[0], self.frame_stack * width),
                                           np.float32)
        else:
            stack[:, :-width] = stack[:, width:]  # numpy copies overlapping slices safely
            if episode_start is not None:
                stack[np.asarray(episode_start, bool).reshape(-1), :-width] = 0.0
            else:
                stack[:, :-width] = 0.0
        stack[:, -width:] = rows
        return stack.reshape(obs.shape[:-1] + (stack.shape[1],)).copy()

    def predict(self, observation: Any, state: Any = None, episode_start: Any = None,
                deterministic: bool = True) -> tuple[np.ndarray, Any]:
        obs = self.inputs(observation, episode_start)
        actions, state = self.model.predict(obs, state=state, episode_start=episode_start,
                                            deterministic=self.deterministic)
        return np.clip(actions, -1.0, 1.0), state


def saved_frame_stack(model_path: str, env_id: str) -> int:
    """The ``frame_stack`` of rl_zoo3's saved hyperparameters of the run holding `model_path`
    (``<folder>/<env_id>/config.yml``, as zoo writes them for ``enjoy``; a model in
    ``checkpoints/`` belongs to the folder above), else 1."""
    import yaml

    from agents.run_folder import RunPaths, run_folder_of

    config = RunPaths(run_folder_of(model_path), env_id).zoo_config
    if not os.path.isfile(config):
        return 1
    try:
        with open(config, encoding="utf-8") as stream:
            # zoo writes an OrderedDict (a python/object tag) and reads it with UnsafeLoader
            saved = yaml.load(stream, Loader=yaml.UnsafeLoader)
    except (OSError, yaml.YAMLError) as exc:
        raise UserError(f"cannot read {config}: {exc}") from None
    stack = dict(saved or {}).get("frame_stack", 1) or 1
    if not isinstance(stack, int) or isinstance(stack, bool) or stack < 1:
        raise UserError(f"{config}: frame_stack must be a positive integer, got {stack!r}")
    return stack


class ResidualAgent:
    """A residual policy on full-state LQR, as :mod:`agents.train` ``--residual lqr`` trained
    it: the applied action is :class:`agents.residual.ResidualLaw` of the learned agent's
    action ``r``, ``clip(a_LQR + scale * g * r, -1, 1)``."""

    def __init__(self, agent: SB3Agent, residual_law: Any):
        self.agent, self.residual_law = agent, residual_law

    def predict(self, observation: Any, state: Any = None, episode_start: Any = None,
                deterministic: bool = True) -> tuple[np.ndarray, Any]:
        residual, state = self.agent.predict(observation, state, episode_start, deterministic)
        applied = self.residual_law(residual)
        return (applied[0] if np.ndim(observation) == 1 else applied), state


def saved_residual(model_path: str) -> tuple[str | None, float, float | None]:
    """``(residual, residual_scale, residual_fade)`` of the :mod:`agents.train` run holding
    `model_path` (its ``config.yaml``; a model in ``checkpoints/`` belongs to the folder
    above), else ``(None, 1.0, None)``."""
    import yaml

    from agents.run_folder import RunPaths, run_folder_of

    config = RunPaths(run_folder_of(model_path), "").config
    if not os.path.isfile(config):
        return None, 1.0, None
    try:
        with open(config, encoding="utf-8") as stream:
            run = dict(yaml.safe_load(stream) or {})
    except (OSError, yaml.YAMLError, TypeError, ValueError) as exc:
        raise UserError(f"cannot read {config}: {exc}") from None
    residual = run.get("residual")
    if residual not in (None, "lqr"):
        raise UserError(f"{config}: residual must be 'lqr' or null, got {residual!r}")
    fade = run.get("residual_fade")
    return residual, float(run.get("residual_scale") or 1.0), (
        None if fade is None else float(fade))


def load_sb3_agent(spec: PolicySpec, env_id: str, env_kwargs: dict[str, Any],
                   observation_space: Any, deterministic: bool = True,
                   held: Any = None) -> SB3Agent:
    """Load a ``ppo:``/``sac:``/``tqc:`` policy (raises :class:`UserError` for a missing or
    incompatible model); `held` as in :class:`SB3Agent`."""
    from stable_baselines3 import PPO, SAC

    model_path, norm_path = resolve_model(spec)
    if spec.kind == "tqc":
        from sb3_contrib import TQC

        algo = TQC
    else:
        algo = {"ppo": PPO, "sac": SAC}[spec.kind]
    try:
        model = algo.load(model_path, device="cpu")
    except Exception as exc:  # any load failure is the user's file
        raise UserError(f"cannot load {spec.kind.upper()} model {model_path}: "
                        f"{type(exc).__name__}: {exc}") from None
    frame_stack = saved_frame_stack(model_path, env_id)
    expected = (observation_space.shape[0] * frame_stack,)
    if model.observation_space.shape != expected:
        stacked = f" stacked {frame_stack} times" if frame_stack > 1 else ""
        raise UserError(f"model {model_path} expects observations of shape "
                        f"{model.observation_space.shape}, {env_id} gives "
                        f"{observation_space.shape}{stacked}")
    normalizer = None
    if norm_path is not None:
        from stable_baselines3.common.vec_env import VecNormalize

        from flexarm_env.envs.sb3 import FlexArmSB3VecEnv

        dummy = FlexArmSB3VecEnv(num_envs=1, **{"config": _config_of(env_id), **env_kwargs})
        normalizer = VecNormalize.load(norm_path, dummy)
        normalizer.training = False
        normalizer.norm_reward = False
    return SB3Agent(model, normalizer, deterministic, frame_stack, held)


def _config_of(env_id: str) -> Any:
    import gymnasium as gym

    return gym.spec(env_id).kwargs.get("config")


def unmodelled_on_own_arm(env_id: str) -> np.ndarray:
    """The observation entries identically 0 on `env_id`'s own arm (a bool mask,
    :func:`flexarm_env.envs.core.unmodelled_observations`): inputs a network trained on that
    arm never saw vary."""
    from flexarm_env.dynamics.model import FlexArmModel
    from flexarm_env.envs.core import unmodelled_observations
    from flexarm_env.envs.physics import deflection_matrix
    from flexarm_env.envs.settings import load_env_config

    arm, _ = load_env_config(_config_of(env_id))
    return unmodelled_observations(deflection_matrix(FlexArmModel(arm)))


def build_policy(spec: PolicySpec, venv: Any, env_id: str, env_kwargs: dict[str, Any],
                 controller_config: Any, deterministic: bool = True,
                 mpc_config: Any = None, held: Any = None) -> Any:
    """The ``predict`` policy of `spec` for the batched env `venv` (`held`: the observation
    entries an SB3 agent gets as 0, :class:`SB3Agent`)."""
    from agents.baselines import PDPolicy, ZeroPolicy
    from agents.lqr import FullStateLQR, OutputFeedbackLQR

    if spec.kind == "lqr":
        return FullStateLQR.from_env(venv, controller_config)
    if spec.kind == "lqr-output":
        return OutputFeedbackLQR.from_env(venv, controller_config)
    if spec.kind in ("mpc", "mpc-output"):
        from agents.mpc import MPCPolicy, OutputFeedbackMPC

        if spec.kind == "mpc":
            return MPCPolicy.from_env(venv, controller_config, mpc_config)
        return OutputFeedbackMPC.from_env(venv, controller_config, mpc=mpc_config)
    if spec.kind == "zero":
        return ZeroPolicy()
    if spec.kind == "pd":
        return PDPolicy.from_env(venv, controller_config)
    if spec.kind == "optimal":
        from agents.bound import OptimalSuppressionPolicy

        try:
            return OptimalSuppressionPolicy.from_env(venv)
        except ValueError as exc:
            raise UserError(f"policy 'optimal': {exc}") from None
    agent = load_sb3_agent(spec, env_id, env_kwargs, venv.single_observation_space,
                           deterministic, held)
    residual, scale, fade = saved_residual(resolve_model(spec)[0])
    if residual == "lqr":
        from agents.residual import ResidualLaw, baseline_lqr

        # the LQR the residual was trained on (the shipped configs/lqr.yaml entry), whatever
        # --controller-config says for the lqr rows
        try:
            law = ResidualLaw(baseline_lqr(venv, env_id), scale, fade)
        except ValueError as exc:
            raise UserError(f"{spec.text}: {exc}") from None
        return ResidualAgent(agent, law)
    return agent


# --------------------------------------------------------------------------------------------
# Episodes and metrics
# --------------------------------------------------------------------------------------------


def run_episodes(policy: Any, venv: Any, seed: int, trace_episode: int = 0
                 ) -> tuple[list[dict[str, Any]], dict[str, np.ndarray]]:
    """Run each arm of the batched env `venv` through one episode under `policy`.

    Returns the per-episode metric rows (see the module docstring) and the time series of
    episode `trace_episode` (``time``, ``tip_error``, ``tip_deflection``, ``twist`` (T, 2),
    ``torque`` (T, 2)).
    """
    n = venv.num_envs
    obs, info = venv.reset(seed=seed)
    dt = float(venv.unwrapped.dt)
    max_steps = int(venv.unwrapped.max_episode_steps)
    active = np.ones(n, dtype=bool)
    episode_start = np.ones(n, dtype=bool)
    ret = np.zeros(n)
    sum_d2 = np.zeros(n)
    peak_d = np.zeros(n)
    peak_tw = np.zeros(n)
    peak_ob = np.zeros(n)
    sum_tau2 = np.zeros(n)
    length = np.zeros(n, dtype=int)
    terminated_flag = np.zeros(n, dtype=bool)
    success_last = np.zeros(n, dtype=bool)
    streak_start = np.full(n, np.nan)
    term_sums: dict[str, np.ndarray] = {}
    trace: dict[str, list] = {"time": [], "tip_error": [], "tip_deflection": [], "twist": [],
                              "torque": []}
    state = None
    for _ in range(max_steps):
        actions, state = policy.predict(obs, state=state, episode_start=episode_start,
                                        deterministic=True)
        obs, rewards, terminated, truncated, info = venv.step(np.asarray(actions))
        episode_start = np.zeros(n, dtype=bool)
        a = active
        static = info["static_deflection"]
        d = np.concatenate([info["deflection_inplane"], info["deflection_outplane"]], axis=1)
        d = d - static[:, :4]
        d_norm = np.sqrt(np.sum(d * d, axis=1))
        twist = info["twist"] - static[:, 4:6]
        tau = info["torque"]
        success = info["is_success"].astype(bool)
        t = info["time"]
        ret[a] += rewards[a]
        for key, value in info.items():
            if key.startswith("reward_"):
                term_sums.setdefault(key.removeprefix("reward_"), np.zeros(n))[a] += value[a]
        sum_d2[a] += d_norm[a] ** 2
        peak_d[a] = np.maximum(peak_d[a], d_norm[a])
        peak_tw[a] = np.maximum(peak_tw[a], np.max(np.abs(twist[a]), axis=1))
        peak_ob[a] = np.maximum(peak_ob[a], np.abs(info["ob_error"][a]))
        sum_tau2[a] += np.sum(tau[a] ** 2, axis=1)
        length[a] += 1
        new_streak = a & success & np.isnan(streak_start)
        streak_start[new_streak] = t[new_streak] - dt
        streak_start[a & ~success] = np.nan
        success_last[a] = success[a]
        if active[trace_episode]:
            i = trace_episode
            trace["time"].append(t[i])
            trace["tip_error"].append(info["tip_error"][i])
            trace["tip_deflection"].append(d_norm[i])
            trace["twist"].append(twist[i].copy())
            trace["torque"].append(tau[i].copy())
        done = terminated | truncated
        terminated_flag[a & terminated] = True
        active = active & ~done
        if not active.any():
            break
    rows = []
    for i in range(n):
        steps = max(int(length[i]), 1)
        settled = bool(success_last[i] and not terminated_flag[i])
        rows.append({
            "episode": i,
            "seed": int(seed) + i,
            "return": float(ret[i]),
            "success": float(settled),
            "settling_time": float(streak_start[i]) if settled else None,
            "rms_tip_deflection": float(math.sqrt(sum_d2[i] / steps)),
            "peak_tip_deflection": float(peak_d[i]),
            "peak_twist": float(peak_tw[i]),
            "peak_ob_error": float(peak_ob[i]),
            "rms_torque": float(math.sqrt(sum_tau2[i] / steps)),
            "length": int(length[i]),
            "terminated": bool(terminated_flag[i]),
            "return_terms": {key: float(value[i]) for key, value in term_sums.items()},
        })
    return rows, {key: np.array(value) for key, value in trace.items()}


class TimedPolicy:
    """A ``predict`` policy that records each call's wall time divided by the arms served."""

    def __init__(self, policy: Any, arms: int):
        self.policy = policy
        self.arms = int(arms)
        self.times: list[float] = []

    def predict(self, observation: Any, state: Any = None, episode_start: Any = None,
                deterministic: bool = True) -> tuple[Any, Any]:
        start = time.perf_counter()
        out = self.policy.predict(observation, state=state, episode_start=episode_start,
                                  deterministic=deterministic)
        self.times.append((time.perf_counter() - start) / self.arms)
        return out

    def timing(self) -> dict[str, Any]:
        """Median and 99th percentile time per action [ms] (the policy's own per-arm times
        where it keeps them), and MPC's solve and fallback counts."""
        law = getattr(self.policy, "law", None)
        times = np.asarray(law.action_times if law is not None else self.times, dtype=float)
        out: dict[str, Any] = {
            "action_time_median_ms": float(1e3 * np.median(times)),
            "action_time_p99_ms": float(1e3 * np.percentile(times, 99)),
            "action_time_source": "per arm" if law is not None else "per call / arms",
        }
        if law is not None:
            out.update(solves=int(law.solves), fallbacks=int(law.fallbacks))
        return out


def summarise(rows: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """Mean and std over episodes of every metric (settling time over settled episodes)."""
    out: dict[str, Any] = {"episodes": len(rows)}
    for key, *_ in METRICS:
        values = np.array([r[key] for r in rows if r[key] is not None], dtype=float)
        if values.size == 0:
            out[f"{key}_mean"] = out[f"{key}_std"] = None
        else:
            out[f"{key}_mean"] = float(values.mean())
            out[f"{key}_std"] = float(values.std())
    out["success_rate"] = out["success_mean"]
    out["settled_episodes"] = int(sum(r["settling_time"] is not None for r in rows))
    out["terminated_rate"] = float(np.mean([r["terminated"] for r in rows]))
    out["length_mean"] = float(np.mean([r["length"] for r in rows]))
    out["return_terms_mean"] = {key: float(np.mean([r["return_terms"][key] for r in rows]))
                                for key in rows[0]["return_terms"]} if rows else {}
    return out


def evaluate(policies: Sequence[PolicySpec], env_id: str = "FlexArm2BT-v0",
             task: str | None = None, episodes: int = 20, seed: int = 0,
             controller_config: Any = None, deterministic: bool = True,
             verbose: bool = True, mpc_config: Any = None, plant_config: Any = None,
             hold_unmodelled: bool = False
             ) -> tuple[dict[str, Any], dict[str, dict[str, np.ndarray]]]:
    """Run every policy on the same seeded episodes; returns ``(results, traces)``.

    `controller_config` and `mpc_config` default to the shipped ``configs/lqr.yaml`` and
    ``configs/mpc.yaml`` entries of `env_id`. `plant_config` (an arm config or its YAML path)
    replaces the env's arm, with the env's settings: the SB3 agents act on it as trained (on
    the env's own arm), the model-based controllers are designed on it. With
    `hold_unmodelled`, the SB3 agents get 0 in the observation entries that the env's own arm
    cannot produce (:func:`unmodelled_on_own_arm`; link 2's out-of-plane deflection and rate
    on FlexArm2BT-v0), as in training, whatever the plant gives there.
    """
    import gymnasium as gym

    import flexarm_env  # noqa: F401 - registers the ids
    from agents.controller_config import load_controller_config
    from flexarm_env.envs.core import OBSERVATION_LABELS

    env_kwargs: dict[str, Any] = {} if task is None else {"task": task}
    if plant_config is not None:
        env_kwargs["config"] = plant_config
    if controller_config is None:
        controller_config = load_controller_config(env_id)
    if mpc_config is None and any(p.kind.startswith("mpc") for p in policies):
        from agents.mpc import load_mpc_config

        mpc_config = load_mpc_config(env_id)
    venv = gym.make_vec(env_id, num_envs=episodes, vectorization_mode="vector_entry_point",
                        **env_kwargs)
    labels = _labels(policies)
    held = unmodelled_on_own_arm(env_id) if hold_unmodelled else None
    results: dict[str, Any] = {
        "env_id": env_id,
        "plant_config": None if plant_config is None else str(plant_config),
        "held_observations": ([] if held is None else
                              [OBSERVATION_LABELS[i] for i in np.flatnonzero(held)]),
        "task": str(venv.unwrapped.settings.task),
        "episodes": episodes,
        "seed": seed,
        "seeds": [seed + i for i in range(episodes)],
        "deterministic": deterministic,
        "max_episode_steps": int(venv.unwrapped.max_episode_steps),
        "control_period": float(venv.unwrapped.dt),
        "policies": {},
    }
    traces = {}
    built = [(label, build_policy(spec, venv, env_id, env_kwargs, controller_config,
                                  deterministic, mpc_config, held), spec)
             for label, spec in zip(labels, policies, strict=True)]
    for label, policy, spec in built:
        start = time.perf_counter()
        timed = TimedPolicy(policy, venv.num_envs)
        rows, trace = run_episodes(timed, venv, seed)
        elapsed = time.perf_counter() - start
        summary = summarise(rows)
        timing = timed.timing()
        results["policies"][label] = {"policy": spec.text, "summary": summary,
                                      "timing": timing, "episodes": rows}
        traces[label] = trace
        if verbose:
            print(f"{label:>12}: return {summary['return_mean']:9.2f} +- "
                  f"{summary['return_std']:7.2f}  success {summary['success_rate']:.2f}  "
                  f"RMS deflection {1e3 * summary['rms_tip_deflection_mean']:.3f} mm  "
                  f"{timing['action_time_median_ms']:.3f} ms/action  ({elapsed:.1f} s)",
                  flush=True)
    venv.close()
    if len(results["policies"]) > 1:
        from agents.report import paired_differences

        results["paired"] = paired_differences(results)
        results["paired_confidence"] = 0.95
    return results, traces


def _labels(policies: Sequence[PolicySpec]) -> list[str]:
    kinds = [p.kind for p in policies]
    labels = []
    for p in policies:
        shipped = p.path is not None and ":" not in p.text  # a shipped agent's name
        label = p.kind if kinds.count(p.kind) == 1 and not shipped else p.text
        while label in labels:
            label += "'"
        labels.append(label)
    return labels


# --------------------------------------------------------------------------------------------
# Command line
# --------------------------------------------------------------------------------------------



def build_parser() -> argparse.ArgumentParser:
    parser = OneLineErrorParser(
        prog="python -m agents.evaluate",
        description="Evaluate LQR, PD, zero torque, the suppress optimum and SB3 agents on "
                    "the same seeded FlexArm episodes; write results.json, results.md and "
                    "plots.",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog="policies: lqr (full-state LQR, privileged), lqr-output (LQR + Kalman filter "
               "on the observations), mpc (linear MPC within the torque limits, privileged), "
               "mpc-output (MPC on the Kalman estimate), zero, pd, optimal (suppress only: "
               "the torque-limited optimum planned from the initial state, privileged), "
               "ppo:PATH, sac:PATH, tqc:PATH (a .zip or a training run folder; a run trained "
               "with --residual lqr acts as trained, on LQR), or the name of a shipped agent "
               "(python -m agents.shipped list)\nexample: python -m "
               "agents.evaluate --policy lqr zero ppo:runs/ppo --task reach --episodes 50 "
               "--out results/reach")
    parser.add_argument("--policy", action="extend", nargs="+", required=True,
                        metavar="POLICY", help="policies to evaluate (repeatable)")
    parser.add_argument("--env", default="FlexArm2BT-v0", help="env id (default %(default)s)")
    parser.add_argument("--task", choices=("reach", "suppress"), default=None,
                        help="task (default: the env's, reach)")
    parser.add_argument("--episodes", type=int, default=20,
                        help="episodes per policy (default %(default)s)")
    parser.add_argument("--seed", type=int, default=0,
                        help="seed of episode 0; episode i uses seed + i (default %(default)s)")
    parser.add_argument("--out", required=True, metavar="DIR", help="output folder")
    parser.add_argument("--force", action="store_true", help="overwrite existing outputs")
    parser.add_argument("--lqr-config", default=None, metavar="YAML",
                        help="LQR/PD settings keyed by env id (default configs/lqr.yaml)")
    parser.add_argument("--mpc-config", default=None, metavar="YAML",
                        help="MPC settings keyed by env id (default configs/mpc.yaml)")
    parser.add_argument("--plant-config", default=None, metavar="YAML",
                        help="an arm config to evaluate on instead of the env's own (its "
                             "env settings kept): SB3 agents act as trained, the model-based "
                             "controllers are designed on it")
    parser.add_argument("--hold-unmodelled", action="store_true",
                        help="feed the SB3 agents 0 in the observation entries the env's own "
                             "arm cannot produce (FlexArm2BT-v0: link 2's out-of-plane "
                             "deflection and rate), as in their training, whatever the plant "
                             "gives there")
    parser.add_argument("--stochastic", action="store_true",
                        help="sample SB3 actions instead of the deterministic ones")
    parser.add_argument("--no-plots", action="store_true", help="skip episode.png and "
                        "metrics.png")
    parser.add_argument("--torch-threads", type=int, default=1,
                        help="torch.set_num_threads for SB3 models (default %(default)s; 0: "
                             "leave torch's default)")
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    args = build_parser().parse_args(argv)
    args.argv = argv
    try:
        return _run(args)
    except UserError as exc:
        print(f"python -m agents.evaluate: error: {exc}", file=sys.stderr)
        return 2


def _run(args: argparse.Namespace) -> int:
    import gymnasium as gym

    import flexarm_env
    from flexarm_env.config import ConfigError

    policies = [parse_policy(text) for text in args.policy]
    if args.episodes < 1:
        raise UserError(f"--episodes must be >= 1, got {args.episodes}")
    if args.env not in gym.registry:
        raise UserError(f"unknown env id {args.env!r} (FlexArm ids: "
                        f"{', '.join(flexarm_env.ENV_IDS)})")
    if gym.spec(args.env).vector_entry_point is None:
        raise UserError(f"env id {args.env!r} has no natively batched vector env")
    for spec in policies:
        if spec.path is not None:
            resolve_model(spec)
    out = args.out
    if os.path.exists(out) and not os.path.isdir(out):
        raise UserError(f"--out {out} exists and is not a folder")
    existing = [name for name in OUTPUT_FILES if os.path.exists(os.path.join(out, name))]
    if existing and not args.force:
        raise UserError(f"{os.path.join(out, existing[0])} exists; pass --force to overwrite")
    if args.torch_threads > 0 and any(s.path is not None for s in policies):
        import torch

        torch.set_num_threads(args.torch_threads)

    from agents.controller_config import load_controller_config

    try:
        controller = load_controller_config(args.env, args.lqr_config)
    except (OSError, ConfigError) as exc:
        if any(s.kind in ("lqr", "lqr-output", "mpc", "mpc-output", "pd") for s in policies):
            raise UserError(str(exc)) from None
        controller = None
    mpc = None
    if any(s.kind.startswith("mpc") for s in policies):
        from agents.mpc import load_mpc_config

        try:
            mpc = load_mpc_config(args.env, args.mpc_config)
        except (OSError, ConfigError) as exc:
            raise UserError(str(exc)) from None
    try:
        results, traces = evaluate(policies, args.env, args.task, args.episodes, args.seed,
                                   controller, deterministic=not args.stochastic,
                                   mpc_config=mpc, plant_config=args.plant_config,
                                   hold_unmodelled=args.hold_unmodelled)
    except (ValueError, ConfigError, OSError) as exc:
        raise UserError(str(exc)) from None
    results["command"] = "python -m agents.evaluate " + " ".join(_quote(a) for a in args.argv)
    os.makedirs(out, exist_ok=True)
    with open(os.path.join(out, "results.json"), "w", encoding="utf-8") as stream:
        json.dump(results, stream, indent=2, allow_nan=False)
        stream.write("\n")
    write_markdown(results, os.path.join(out, "results.md"))
    if not args.no_plots:
        title = (f"{results['env_id']} {results['task']}, episode 0 (seed {results['seed']})")
        plot_episode(traces, os.path.join(out, "episode.png"), title)
        plot_metrics(results, os.path.join(out, "metrics.png"))
    print(markdown_table(results))
    if results.get("paired"):
        from agents.report import paired_table

        print("\nminus the first policy, episode by episode (95 % bootstrap interval; "
              "better/worse episodes and the sign test's p):")
        print(paired_table(results, results["paired"]))
    print(f"wrote {os.path.join(out, 'results.json')}")
    return 0


def _quote(arg: str) -> str:
    import shlex

    return shlex.quote(arg)


if __name__ == "__main__":
    sys.exit(main())
