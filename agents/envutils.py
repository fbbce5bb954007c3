"""What the model-based baselines read from a FlexArm environment.

The controllers (LQR, PD, MPC, the suppression bound) take the model, control period,
torque limits, observation function and privileged state of an environment from here, through
the environments' public API (``env.unwrapped``: ``model``, ``dt``, ``torque_limits``,
``core``, ``settings``, ``get_state()``, ``target``). The single env (``gymnasium.make``) and
the natively batched vector env (``gymnasium.make_vec(...,
vectorization_mode="vector_entry_point")``) have the same accessors: the batched env's return
one row an arm.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

__all__ = ["EnvSpec", "env_spec", "privileged_state", "observation_labels"]


def _base(env: Any) -> Any:
    """The innermost env (``unwrapped``; vector envs too, by their ``unwrapped`` or ``env``)."""
    seen = 0
    while seen < 32:
        seen += 1
        inner = getattr(env, "unwrapped", env)
        if inner is env:
            break
        env = inner
    return env


def observation_labels() -> tuple[str, ...]:
    """The env's documented observation entries, in order."""
    from flexarm_env.envs.core import OBSERVATION_LABELS

    return tuple(OBSERVATION_LABELS)


@dataclass(frozen=True, eq=False)
class EnvSpec:
    """What a model-based baseline needs from an environment.

    Attributes
    ----------
    model : FlexArmModel
    dt : float
        Control period [s].
    torque_limits : ndarray (2,)
        [N m] at actions of +-1.
    observation_scale : ndarray (p,)
        Divisor of each observation entry.
    observe : callable
        ``(states (B, nx), target_theta (B, 2)) -> observations (B, p)``, the env's own
        observation function (float32, clipped as the env does).
    target_from_observation : callable
        ``observations (B, p) -> target joint angles (B, 2)``, from the joint angles and the
        observed angle errors to the target.
    task : str
    max_episode_steps : int
        Steps of a full episode (the batched env's own, else the settings').
    max_link_rate : float
        [rad/s] link angular rate beyond which the env terminates.
    max_deflection : ndarray (2,)
        [m] tip deflection of each link beyond which the env terminates.
    """

    model: Any
    dt: float
    torque_limits: np.ndarray
    observation_scale: np.ndarray
    observe: Callable[[np.ndarray, np.ndarray], np.ndarray]
    target_from_observation: Callable[[np.ndarray], np.ndarray]
    task: str
    max_episode_steps: int
    max_link_rate: float
    max_deflection: np.ndarray


def env_spec(env: Any) -> EnvSpec:
    """The :class:`EnvSpec` of a FlexArm env (single, wrapped or natively batched)."""
    base = _base(env)
    core = getattr(base, "core", None)
    if core is None or not hasattr(base, "model"):
        raise TypeError(f"{type(base).__name__} is not a FlexArm environment (it has no "
                        "'model' and 'core')")
    labels = observation_labels()
    i_cos1, i_sin1 = labels.index("cos_theta1"), labels.index("sin_theta1")
    i_cos2, i_sin2 = labels.index("cos_theta2"), labels.index("sin_theta2")
    i_e1, i_e2 = labels.index("theta1_error"), labels.index("theta2_error")
    scale = np.asarray(core.observation_scale, dtype=float)

    def observe(states: np.ndarray, target_theta: np.ndarray) -> np.ndarray:
        states = np.atleast_2d(np.asarray(states, dtype=float))
        theta = np.broadcast_to(np.asarray(target_theta, dtype=float), (states.shape[0], 2))
        theta = np.ascontiguousarray(theta)
        with np.errstate(all="ignore"):  # as the envs call the core (see envs.core)
            tips = core.target_tips(theta)
            return core.observation(core.measure(states, theta, tips))

    def target_from_observation(obs: np.ndarray) -> np.ndarray:
        y = np.atleast_2d(np.asarray(obs, dtype=float))
        theta = np.stack([np.arctan2(y[:, i_sin1], y[:, i_cos1]),
                          np.arctan2(y[:, i_sin2], y[:, i_cos2])], axis=1)
        errors = y[:, [i_e1, i_e2]] * scale[[i_e1, i_e2]]
        return theta + errors

    return EnvSpec(model=base.model, dt=float(base.dt),
                   torque_limits=np.asarray(base.torque_limits, dtype=float).reshape(2),
                   observation_scale=scale, observe=observe,
                   target_from_observation=target_from_observation,
                   task=str(base.settings.task),
                   max_episode_steps=int(getattr(base, "max_episode_steps",
                                                 base.settings.max_episode_steps)),
                   max_link_rate=float(base.settings.max_link_rate),
                   max_deflection=float(base.settings.max_deflection)
                   * np.asarray(core.link_lengths, dtype=float))


def privileged_state(env: Any) -> tuple[np.ndarray, np.ndarray]:
    """``(states (B, nx), target_theta (B, 2))`` of an env's arms (B = 1 for a single env).

    Reads the model state, which no observation contains: only for privileged baselines.
    """
    base = _base(env)
    states = np.atleast_2d(base.get_state())
    return states, np.atleast_2d(np.asarray(base.target, dtype=float))
