"""The natively batched FlexArm environment: N arms stepped together as arrays."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from flexarm_env.envs.core import build_core, keyword_overrides
from flexarm_env.limits import batch_bytes, over_limit

__all__ = ["FlexArm2BTVectorEnv"]

#: ``info`` keys that only a step (not a reset) produces.
_REWARD_KEYS = ("reward_tip", "reward_deflection", "reward_rate", "reward_control",
                "reward_termination")


class FlexArm2BTVectorEnv(VectorEnv):
    """``num_envs`` FlexArm arms in one batch: one physics call a step for all of them.

    The dynamics, task sampling, observation, reward, termination and ``info`` are those of
    :class:`~flexarm_env.envs.flexarm.FlexArm2BTEnv` (the same code in
    :mod:`flexarm_env.envs.core`, run on arrays over the arms); see its docstring for the
    spaces, the reward and the episode end. ``gymnasium.make_vec("FlexArm2BT-v0", num_envs=N,
    vectorization_mode="vector_entry_point")`` builds it.

    Seeding
        ``reset(seed=s)`` seeds arm ``i`` with ``s + i`` (a list seeds each arm), so arm ``i``
        reproduces a single ``FlexArm2BTEnv`` reset with seed ``s + i`` and given the same
        actions, to round-off, autoresets included. Each arm draws from its own generator,
        ``np_randoms[i]``.

    Autoreset (``metadata["autoreset_mode"]``)
        ``NEXT_STEP`` (default, like Gymnasium's ``CartPoleVectorEnv`` and ``SyncVectorEnv``):
        the step after an arm's episode ended resets it, ignores its action and returns its
        first observation with reward 0 and ``terminated = truncated = False``. ``SAME_STEP``:
        an arm is reset in the step its episode ends; the returned observation is the new
        episode's first and ``info["final_obs"]``, ``info["final_info"]`` hold the last ones
        (masks ``info["_final_obs"]``, ``info["_final_info"]``). ``DISABLED``: no autoreset; use
        ``reset(options={"reset_mask": mask})``. Autoresets use the default start and target
        ranges (reset options apply to that ``reset`` call only, as with ``SyncVectorEnv``).

    Truncation
        Inside: ``truncated`` is set when an arm's episode reaches ``max_episode_steps``
        (default: the config's, 300), whether or not it terminated in the same step, as
        Gymnasium's ``TimeLimit`` does.

    ``info``
        The single environment's keys as arrays over the arms, each with its Gymnasium
        ``_key`` mask; the reward terms are masked out for arms that were (auto)reset.

    Threads
        A batch of ``core.stepper.parallel_min_batch`` (64) arms or more has its physics split
        over ``core.stepper.threads`` threads (the host's cores, up to 4; the compiled kernel
        releases the GIL), with the same result as one thread. Set ``core.stepper.threads = 1``
        when several processes share the cores (the stepper is shared by every env of the same
        arm, control period and integrator in the process).

    Parameters
    ----------
    num_envs : int
        Number of arms, >= 1.
    config, task, control_period, torque_limits, tip_weight, deflection_weight, rate_weight,
    control_weight, **settings
        As for :class:`~flexarm_env.envs.flexarm.FlexArm2BTEnv`.
    max_episode_steps : int, optional
        Truncation length; default the settings' ``max_episode_steps``.
    autoreset_mode : AutoresetMode or str
        ``"NextStep"`` (default), ``"SameStep"`` or ``"Disabled"``.
    render_mode : {"rgb_array", None}
        ``render()`` then returns one frame per arm.

    Attributes
    ----------
    model, core, settings, dt, torque_limits
        As for the single environment.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 100,
                "autoreset_mode": AutoresetMode.NEXT_STEP}

    def __init__(
        self,
        num_envs: int = 1,
        config: Any = None,
        *,
        task: str | None = None,
        control_period: float | None = None,
        torque_limits: Any = None,
        tip_weight: float | None = None,
        deflection_weight: float | None = None,
        rate_weight: float | None = None,
        control_weight: float | None = None,
        max_episode_steps: int | None = None,
        autoreset_mode: AutoresetMode | str = AutoresetMode.NEXT_STEP,
        render_mode: str | None = None,
        **settings: Any,
    ):
        if isinstance(num_envs, bool) or not isinstance(num_envs, (int, np.integer)) or (
                num_envs < 1):
            raise ValueError(f"num_envs must be a positive integer, got {num_envs!r}")
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be 'rgb_array' or None, got {render_mode!r}")
        mode = AutoresetMode(autoreset_mode) if isinstance(autoreset_mode, str) else (
            autoreset_mode)
        if not isinstance(mode, AutoresetMode):
            raise ValueError(f"autoreset_mode must be an AutoresetMode, got {autoreset_mode!r}")
        overrides = keyword_overrides(task=task, control_period=control_period,
                                    torque_limits=torque_limits, tip_weight=tip_weight,
                                    deflection_weight=deflection_weight, rate_weight=rate_weight,
                                    control_weight=control_weight,
                                    max_episode_steps=max_episode_steps, **settings)
        self.core = build_core(config, overrides)
        too_many = over_limit(batch_bytes(num_envs, self.core.model.layout.nq),
                              f"{num_envs} arms")
        if too_many is not None:
            raise ValueError(f"num_envs {too_many}")
        self.model = self.core.model
        self.settings = self.core.settings
        self.dt = self.core.dt
        self.torque_limits = self.core.torque_limits.copy()
        self.num_envs = int(num_envs)
        self.max_episode_steps = int(self.settings.max_episode_steps)
        self.autoreset_mode = mode
        self.render_mode = render_mode
        self.metadata = {**type(self).metadata, "autoreset_mode": mode,
                         "render_fps": round(1.0 / self.dt)}
        self.single_observation_space = self.core.observation_space
        self.single_action_space = self.core.action_space
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)

        n = self.num_envs
        self.np_randoms: list[np.random.Generator] = [seeding.np_random()[0] for _ in range(n)]
        self._states = np.zeros((n, self.model.nx))
        self._target_theta = np.zeros((n, 2))
        self._target_tip = self.core.target_tips(self._target_theta)
        self._steps = np.zeros(n, dtype=np.int64)
        self._needs_reset = np.zeros(n, dtype=bool)
        self._was_reset = False
        self._renderer = None
        self._default_options = self.core.parse_options(None)

    # ------------------------------------------------------------------ reset
    def reset(self, *, seed: int | Sequence[int | None] | None = None,
              options: dict[str, Any] | None = None):
        """Reset all arms (or those in ``options["reset_mask"]``); see the class docstring.

        Returns the observations ``(num_envs, 27)`` and ``info`` (arrays, reward terms absent).
        """
        n = self.num_envs
        options = dict(options or {})
        mask = options.pop("reset_mask", None)
        if mask is None:
            mask = np.ones(n, dtype=bool)
        else:
            mask = np.asarray(mask)
            if mask.shape != (n,) or mask.dtype != np.bool_:
                raise ValueError(f"reset_mask must be a bool array of shape ({n},), got "
                                 f"{mask!r}")
        if seed is None:
            seeds: list[int | None] = [None] * n
        elif isinstance(seed, (int, np.integer)) and not isinstance(seed, bool):
            seeds = [int(seed) + i for i in range(n)]
            self._np_random, self._np_random_seed = seeding.np_random(int(seed))
        else:
            seeds = list(seed)
            if len(seeds) != n:
                raise ValueError(f"seed must be an int, None or a list of {n} seeds, got "
                                 f"{len(seeds)} seeds")
        parsed = self.core.parse_options(options)
        rows = np.flatnonzero(mask)
        for i in rows:
            if seeds[i] is not None:
                self.np_randoms[i] = seeding.np_random(seeds[i])[0]
        self._reset_rows(rows, parsed)
        with np.errstate(all="ignore"):  # an absurd but finite state may overflow
            m = self.core.measure(self._states, self._target_theta, self._target_tip)
            observations = self.core.observation(m)
            info = self._info(m, None, np.zeros((n, 2)), np.zeros(n, bool), np.zeros(n, bool),
                              np.zeros(n, bool), rows_reset=None)
        self._needs_reset[rows] = False
        self._was_reset = True
        return observations, info

    def _reset_rows(self, rows: np.ndarray, options: dict[str, np.ndarray]) -> None:
        """New episodes for the arms `rows`, each drawn from its own generator."""
        if len(rows) == 0:
            return
        for i in rows:
            self._states[i], self._target_theta[i] = self.core.sample(self.np_randoms[i],
                                                                       options)
        self._target_tip[rows] = self.core.target_tips(self._target_theta[rows])
        self._steps[rows] = 0

    # ------------------------------------------------------------------ step
    def step(self, actions):
        if not self._was_reset:
            raise gym.error.ResetNeeded("call reset() before step()")
        n = self.num_envs
        a = self.core.check_actions(actions, (n, 2))
        mode = self.autoreset_mode
        if mode == AutoresetMode.DISABLED and self._needs_reset.any():
            raise RuntimeError(
                f"arms {np.flatnonzero(self._needs_reset).tolist()} ended their episodes; "
                "with autoreset_mode DISABLED call reset(options={'reset_mask': ...}) first")
        autoreset = self._needs_reset.copy() if mode == AutoresetMode.NEXT_STEP else (
            np.zeros(n, dtype=bool))
        with np.errstate(all="ignore"):  # an absurd but finite state may overflow
            states, diverged = self.core.advance(self._states, a)
            self._states = states
            self._steps += 1
            reset_rows = np.flatnonzero(autoreset)
            if len(reset_rows):
                self._reset_rows(reset_rows, self._default_options)
                diverged[reset_rows] = False
                a = a.copy()
                a[reset_rows] = 0.0

            m = self.core.measure(self._states, self._target_theta, self._target_tip)
            observations = self.core.observation(m)
            out_of_range = self.core.out_of_range(m)
            terminated = out_of_range | diverged
            truncated = self._steps >= self.max_episode_steps
            if len(reset_rows):
                terminated[reset_rows] = False
                truncated[reset_rows] = False
                out_of_range[reset_rows] = False
            rewards, terms = self.core.reward(m, a, terminated, self._steps)
            if len(reset_rows):
                rewards[reset_rows] = 0.0
            info = self._info(m, terms, a * self.torque_limits, terminated, diverged,
                              out_of_range, rows_reset=reset_rows)
            done = terminated | truncated
            if mode == AutoresetMode.SAME_STEP and done.any():
                observations, info = self._reset_same_step(done, observations, info)
                done = np.zeros(n, dtype=bool)
        self._needs_reset = done
        return observations, rewards, terminated, truncated, info

    def _reset_same_step(self, done: np.ndarray, observations: np.ndarray,
                         info: dict[str, Any]) -> tuple[np.ndarray, dict[str, Any]]:
        """``SAME_STEP`` autoreset of the arms `done`: their new first observations and
        ``info`` entries, the last ones in ``final_obs`` and ``final_info``."""
        n = self.num_envs
        rows = np.flatnonzero(done)
        final_obs = np.full(n, None, dtype=object)
        for i in rows:
            final_obs[i] = observations[i].copy()
        final_info = dict(info)
        final_info.update({f"_{key}": done.copy() for key in info if not key.startswith("_")})
        self._reset_rows(rows, self._default_options)
        m_new = self.core.measure(self._states[rows], self._target_theta[rows],
                                  self._target_tip[rows])
        observations[rows] = self.core.observation(m_new)
        fresh = self.core.info(m_new, {}, np.zeros((len(rows), 2)),
                               np.zeros(len(rows), bool), np.zeros(len(rows), bool),
                               np.zeros(len(rows), bool), self._steps[rows] * self.dt)
        info = {key: value.copy() for key, value in info.items()}
        for key, value in fresh.items():
            info[key][rows] = value
        for key in _REWARD_KEYS:
            info[f"_{key}"][rows] = False
        info["final_obs"], info["_final_obs"] = final_obs, done.copy()
        info["final_info"], info["_final_info"] = final_info, done.copy()
        return observations, info

    def _info(self, m, terms, torques, terminated, diverged, out_of_range, rows_reset):
        info = self.core.info(m, terms or {}, torques, terminated, diverged, out_of_range,
                              self._steps * self.dt)
        out: dict[str, Any] = {}
        for key, value in info.items():
            out[key] = value
            mask = np.ones(self.num_envs, dtype=bool)
            if rows_reset is not None and key in _REWARD_KEYS:
                mask[rows_reset] = False
            out[f"_{key}"] = mask
        return out

    # ------------------------------------------------------------------ rendering
    def render(self) -> tuple[np.ndarray, ...] | None:
        """One RGB frame per arm (``render_mode="rgb_array"``)."""
        if self.render_mode is None:
            gym.logger.warn("You are calling render method without specifying any render mode.")
            return None
        if self._renderer is None:
            from flexarm_env.envs.render import ArmRenderer

            self._renderer = ArmRenderer(self.model)
        return tuple(self._renderer.draw(self._states[i], self._target_tip[i],
                                         self._steps[i] * self.dt)
                     for i in range(self.num_envs))

    def close_extras(self, **kwargs: Any) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None

    # ------------------------------------------------------------------ privileged access
    def get_state(self) -> np.ndarray:
        """A copy of all arms' model states ``(num_envs, nx)``."""
        return self._states.copy()

    def set_state(self, states: Any) -> None:
        """Set all arms' model states ``(num_envs, nx)`` (copied)."""
        x = np.array(states, dtype=float)
        if x.shape != self._states.shape:
            raise ValueError(f"states must have shape {self._states.shape}, got shape {x.shape}")
        if not np.all(np.isfinite(x)):
            raise ValueError("states must be finite")
        self._states = x

    @property
    def target(self) -> np.ndarray:
        """Target joint angles ``(num_envs, 2)`` [rad] (a copy); assignable."""
        return self._target_theta.copy()

    @target.setter
    def target(self, theta: Any) -> None:
        t = np.array(theta, dtype=float)
        if t.shape != (self.num_envs, 2) or not np.all(np.isfinite(t)):
            raise ValueError(f"target must be finite angles of shape ({self.num_envs}, 2), "
                             f"got {theta!r}")
        self._target_theta = t
        self._target_tip = self.core.target_tips(t)

    @property
    def target_position(self) -> np.ndarray:
        """Target points ``(num_envs, 3)`` [m] (a copy)."""
        return self._target_tip.copy()
