"""Stable-Baselines3 ``VecEnv`` adapter of the batched FlexArm environment.

SB3's ``VecEnv`` is not Gymnasium's ``VectorEnv``: it is driven by ``step_async`` /
``step_wait``, resets finished environments in the same step and reports per-environment
``info`` dicts with ``terminal_observation`` and ``TimeLimit.truncated``. This module needs
``stable-baselines3`` (the ``train`` extra); nothing else in :mod:`flexarm_env` imports it.

Examples
--------
>>> from stable_baselines3 import PPO                                   # doctest: +SKIP
>>> from flexarm_env.envs.sb3 import FlexArmSB3VecEnv
>>> venv = FlexArmSB3VecEnv(num_envs=16, task="reach")
>>> venv.seed(0)
>>> PPO("MlpPolicy", venv).learn(100_000)
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.vector import AutoresetMode
from stable_baselines3.common.vec_env.base_vec_env import VecEnv, VecEnvIndices

from flexarm_env.envs.vector import FlexArm2BTVectorEnv

__all__ = ["FlexArmSB3VecEnv"]


class FlexArmSB3VecEnv(VecEnv):
    """SB3 ``VecEnv`` over a :class:`~flexarm_env.envs.vector.FlexArm2BTVectorEnv`.

    The arms are stepped as one batch (``SAME_STEP`` autoreset). Each step returns, per arm, an
    ``info`` dict with the single environment's keys (of the final step, for an arm whose
    episode ended), plus ``terminal_observation`` and ``TimeLimit.truncated`` (truncated and not
    terminated) when it ended; ``is_success`` is there for SB3's evaluation callbacks.

    Parameters
    ----------
    num_envs : int
        Number of arms (ignored when `venv` is given).
    venv : FlexArm2BTVectorEnv, optional
        A batched environment to adapt; it must use ``AutoresetMode.SAME_STEP``.
    **kwargs
        Keyword arguments of :class:`~flexarm_env.envs.vector.FlexArm2BTVectorEnv`
        (``config``, ``task``, reward weights, ``max_episode_steps``, ``render_mode``, ...).

    Notes
    -----
    ``seed(s)`` then ``reset()`` seeds arm ``i`` with ``s + i``, as SB3's own vector envs do, so
    the arms reproduce single environments seeded ``s + i``. Per-arm ``set_options`` must give
    every arm the same options (they go to one batched ``reset``). ``get_attr``, ``set_attr``
    and ``env_method`` act on the batched environment, the same value for every index.
    """

    def __init__(self, num_envs: int = 1, venv: FlexArm2BTVectorEnv | None = None,
                 **kwargs: Any):
        if venv is None:
            venv = FlexArm2BTVectorEnv(num_envs, autoreset_mode=AutoresetMode.SAME_STEP,
                                       **kwargs)
        elif kwargs:
            raise TypeError("pass either venv or the environment keyword arguments, not both")
        if venv.autoreset_mode != AutoresetMode.SAME_STEP:
            raise ValueError("the adapted FlexArm2BTVectorEnv must use AutoresetMode.SAME_STEP,"
                             f" got {venv.autoreset_mode}")
        self.venv = venv
        self._actions: np.ndarray | None = None
        super().__init__(venv.num_envs, venv.single_observation_space,
                         venv.single_action_space)

    # ------------------------------------------------------------------ VecEnv API
    def reset(self) -> np.ndarray:
        options = self._options[0] if self._options else {}
        if any(o != options for o in self._options):
            raise ValueError("FlexArmSB3VecEnv resets all arms together: set_options must give "
                             "every arm the same options")
        seeds = self._seeds
        seed = None if all(s is None for s in seeds) else list(seeds)
        observations, info = self.venv.reset(seed=seed, options=options or None)
        self.reset_infos = self._split(info)
        self._reset_seeds()
        self._reset_options()
        return observations

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = np.asarray(actions)

    def step_wait(self):
        if self._actions is None:
            raise RuntimeError("step_wait() without step_async()")
        actions, self._actions = self._actions, None
        if actions.shape == (self.num_envs,) + self.action_space.shape:
            batch = actions
        else:
            batch = np.reshape(actions, (self.num_envs,) + self.action_space.shape)
        observations, rewards, terminated, truncated, info = self.venv.step(batch)
        dones = terminated | truncated
        infos = self._split(info, ended=dones)
        for i in np.flatnonzero(dones):
            infos[i]["terminal_observation"] = info["final_obs"][i]
            infos[i]["TimeLimit.truncated"] = bool(truncated[i] and not terminated[i])
        return observations, rewards.astype(np.float32), dones, infos

    def _split(self, info: dict[str, Any], ended: np.ndarray | None = None
               ) -> list[dict[str, Any]]:
        """Per-arm dicts of the batched ``info`` (of ``final_info`` for the arms that ended)."""
        n = self.num_envs
        out: list[dict[str, Any]] = [{} for _ in range(n)]
        ended = np.zeros(n, dtype=bool) if ended is None else ended
        sources = [(info, np.flatnonzero(~ended))]
        if ended.any():
            sources.append((info["final_info"], np.flatnonzero(ended)))
        for source, rows in sources:
            rows = rows.tolist()
            for key, values in source.items():
                if key[0] == "_" or key in ("final_obs", "final_info"):
                    continue
                # Python scalars for 1-d entries; otherwise each arm its own row of one copy
                # (rows do not overlap, so no arm's array aliases another's).
                per_arm = values.tolist() if values.ndim == 1 else list(values.copy())
                mask = source.get("_" + key)
                if mask is None:
                    for i in rows:
                        out[i][key] = per_arm[i]
                else:
                    for i in rows:
                        if mask[i]:
                            out[i][key] = per_arm[i]
        return out

    def close(self) -> None:
        self.venv.close()

    def render(self, mode: str | None = None) -> np.ndarray | None:
        return super().render(mode=mode)

    def get_images(self) -> Sequence[np.ndarray | None]:
        if self.venv.render_mode != "rgb_array":
            return [None] * self.num_envs
        return list(self.venv.render())

    def get_attr(self, attr_name: str, indices: VecEnvIndices = None) -> list[Any]:
        value = getattr(self.venv, attr_name)
        return [value for _ in self._get_indices(indices)]

    def set_attr(self, attr_name: str, value: Any, indices: VecEnvIndices = None) -> None:
        setattr(self.venv, attr_name, value)

    def env_method(self, method_name: str, *method_args, indices: VecEnvIndices = None,
                   **method_kwargs) -> list[Any]:
        result = getattr(self.venv, method_name)(*method_args, **method_kwargs)
        return [result for _ in self._get_indices(indices)]

    def env_is_wrapped(self, wrapper_class: type[gym.Wrapper], indices: VecEnvIndices = None
                       ) -> list[bool]:
        return [False for _ in self._get_indices(indices)]
