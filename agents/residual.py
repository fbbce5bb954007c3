"""Residual reinforcement learning on the full-state LQR baseline.

The agent's action ``r`` in ``[-1, 1]^2`` is added to the saturated LQR action of the current
state, and the sum is saturated again:

    a = clip(a_LQR(x) + scale * r, -1, 1),    a_LQR(x) = clip((tau* - K (x - x*)) / tau_max, -1, 1)

with ``a_LQR`` from :class:`agents.lqr.FullStateLQR` (privileged: it reads the model state,
as that baseline does). With ``r = 0`` the wrapped env is the LQR closed loop, so any SB3
algorithm starts from LQR and learns a correction. Two wrappers give the same law:
:class:`ResidualLQR` for a single env (a ``gymnasium.ActionWrapper``; rl_zoo3's
``env_wrapper``) and :class:`ResidualLQRVecEnv` for the natively batched env's SB3 adapter
(:class:`flexarm_env.envs.sb3.FlexArmSB3VecEnv`). ``python -m agents.train --residual lqr``
trains through either (``ResidualLQRVecEnv`` needs Stable-Baselines3; it is built on first
access).
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np

from agents.lqr import FullStateLQR

__all__ = ["RESIDUALS", "ResidualLQR", "ResidualLQRVecEnv", "baseline_lqr", "combine"]  # noqa: F822 (lazy)

#: Base controllers ``--residual`` accepts.
RESIDUALS = ("lqr",)


def combine(base: np.ndarray, residual: np.ndarray, scale: float = 1.0) -> np.ndarray:
    """``clip(base + scale * residual, -1, 1)`` as float32 (the applied action)."""
    residual = np.asarray(residual, dtype=np.float64)
    if not np.all(np.isfinite(residual)):
        raise ValueError(f"residual action must be finite, got {residual.tolist()}")
    out = np.asarray(base, dtype=np.float64) + float(scale) * residual
    return np.clip(out, -1.0, 1.0).astype(np.float32)


def baseline_lqr(env: Any, env_id: str) -> FullStateLQR:
    """The ``lqr`` baseline of ``agents.evaluate`` for `env`: full-state LQR with the
    ``configs/lqr.yaml`` entry of `env_id`, reading the env's (privileged) state."""
    from agents.controller_config import load_controller_config

    return FullStateLQR.from_env(env, load_controller_config(env_id))


def _check_scale(scale: float) -> float:
    scale = float(scale)
    if not np.isfinite(scale) or scale <= 0.0:
        raise ValueError(f"residual scale must be a positive number, got {scale}")
    return scale


class ResidualLQR(gym.ActionWrapper):
    """A single FlexArm env whose action is a residual on the full-state LQR action.

    Parameters
    ----------
    env : gymnasium.Env
        A FlexArm env (``gymnasium.make("FlexArm2BT-v0", ...)``, wrappers allowed).
    scale : float
        Multiplier of the residual before it is added (1: the residual can span the whole
        action range).
    lqr : FullStateLQR, optional
        The base controller; by default :func:`baseline_lqr`, the ``lqr`` baseline of
        ``agents.evaluate`` (``configs/lqr.yaml``'s weights for `env_id` and the env's task).
    env_id : str, optional
        Which ``configs/lqr.yaml`` entry; by default the env's own id (``env.spec.id``).
    """

    def __init__(self, env: gym.Env, scale: float = 1.0, lqr: FullStateLQR | None = None,
                 env_id: str | None = None):
        super().__init__(env)
        self.scale = _check_scale(scale)
        if lqr is None:
            spec = env.unwrapped.spec or env.spec
            env_id = env_id or (spec.id if spec is not None else None)
            if env_id is None:
                raise TypeError("ResidualLQR needs env_id (the env has no spec) or lqr")
            lqr = baseline_lqr(env, env_id)
        self.lqr = lqr

    def action(self, action: Any) -> np.ndarray:
        residual = np.asarray(action, dtype=np.float64).reshape(self.action_space.shape)
        base, _ = self.lqr.predict(np.zeros(self.observation_space.shape))
        return combine(base, residual, self.scale)


def _vec_env_wrapper_class() -> type:
    from stable_baselines3.common.vec_env import VecEnvWrapper

    class ResidualLQRVecEnv(VecEnvWrapper):
        """The batched env's SB3 adapter with actions residual on the full-state LQR.

        Parameters
        ----------
        venv : FlexArmSB3VecEnv
            The adapter itself (not wrapped: the LQR reads its arms' states).
        scale : float
            Multiplier of the residual before it is added.
        lqr : FullStateLQR, optional
            The base controller; by default :func:`baseline_lqr` of the batched env.
        env_id : str
            Which ``configs/lqr.yaml`` entry the default LQR takes (needed without `lqr`).
        """

        def __init__(self, venv: Any, scale: float = 1.0, lqr: FullStateLQR | None = None,
                     env_id: str | None = None):
            super().__init__(venv)
            self.scale = _check_scale(scale)
            if lqr is None:
                batched = getattr(venv, "venv", None)
                if batched is None or not hasattr(batched, "core"):
                    raise TypeError(f"ResidualLQRVecEnv needs a FlexArmSB3VecEnv, got "
                                    f"{type(venv).__name__}")
                if env_id is None:
                    raise TypeError("ResidualLQRVecEnv needs env_id (its configs/lqr.yaml "
                                    "entry) or lqr")
                lqr = baseline_lqr(batched, env_id)
            self.lqr = lqr

        def reset(self) -> np.ndarray:
            return self.venv.reset()

        def step_async(self, actions: np.ndarray) -> None:
            shape = (self.num_envs,) + self.action_space.shape
            residual = np.asarray(actions, dtype=np.float64).reshape(shape)
            base, _ = self.lqr.predict(np.zeros((self.num_envs,) + self.observation_space.shape))
            self.venv.step_async(combine(base, residual, self.scale))

        def step_wait(self):
            return self.venv.step_wait()

    return ResidualLQRVecEnv


def __getattr__(name: str) -> Any:
    # ResidualLQRVecEnv subclasses SB3's VecEnvWrapper: built on first use, so that importing
    # this module (for the single-env wrapper) does not import Stable-Baselines3.
    if name == "ResidualLQRVecEnv":
        cls = _vec_env_wrapper_class()
        globals()[name] = cls
        return cls
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
