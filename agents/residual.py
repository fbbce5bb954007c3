"""Residual reinforcement learning on the full-state LQR baseline.

The agent's action ``r`` in ``[-1, 1]^2`` is added to the saturated LQR action of the current
state, and the sum is saturated again:

    a = clip(a_LQR(x) + scale * g(x) * r, -1, 1),
    a_LQR(x) = clip((tau* - K (x - x*)) / tau_max, -1, 1)

with ``a_LQR`` from :class:`agents.lqr.FullStateLQR` (privileged: it reads the model state,
as that baseline does). With ``r = 0`` the wrapped env is the LQR closed loop, so any SB3
algorithm starts from LQR and learns a correction. The gain ``g`` is 1 by default; with a
``fade`` radius it is ``min(1, (|theta - theta*| / fade)^2)`` (the joint-angle error wrapped
to ``[-pi, pi)`` as LQR wraps it, 2-norm, rad), so the residual fades out near the target and
LQR alone settles the arm there: the residual can change the large motion without disturbing
the final approach that success is judged on. The fade is quadratic so that the residual adds
nothing to LQR's linear feedback at the target; faded linearly, a residual ``r(x*) != 0``
would act as an extra stiffness ``scale * |r| / fade`` in a fixed direction and move the
equilibrium off the target.

:class:`ResidualLaw` is the law; two wrappers apply it:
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
from flexarm_env.envs.physics import wrap_angle

__all__ = ["RESIDUALS", "ResidualLQR", "ResidualLQRVecEnv", "ResidualLaw", "baseline_lqr",  # noqa: F822 (lazy)
           "combine", "residual_gain"]

#: Base controllers ``--residual`` accepts.
RESIDUALS = ("lqr",)


def combine(base: np.ndarray, residual: np.ndarray, scale: Any = 1.0) -> np.ndarray:
    """``clip(base + scale * residual, -1, 1)`` as float32 (the applied action); `scale` is a
    number or one per row of a batch ``(B,)``."""
    residual = np.asarray(residual, dtype=np.float64)
    if not np.all(np.isfinite(residual)):
        raise ValueError(f"residual action must be finite, got {residual.tolist()}")
    scale = np.asarray(scale, dtype=np.float64)
    if scale.ndim:
        scale = scale[:, None]  # one per row
    out = np.asarray(base, dtype=np.float64) + scale * residual
    return np.clip(out, -1.0, 1.0).astype(np.float32)


def residual_gain(states: np.ndarray, target_theta: np.ndarray,
                  fade: float | None) -> np.ndarray:
    """``g (B,)``: ``min(1, (|theta - theta*|_2 / fade)^2)`` for states ``(B, nx)`` (joint
    angles first) and targets ``(B, 2)``, the errors wrapped to ``[-pi, pi)`` as the LQR
    wraps them; ones without a `fade` radius."""
    states = np.atleast_2d(states)
    if fade is None:
        return np.ones(states.shape[0])
    error = wrap_angle(states[:, :2] - np.atleast_2d(target_theta))
    return np.minimum(np.einsum("Bi,Bi->B", error, error) / fade**2, 1.0)


def baseline_lqr(env: Any, env_id: str) -> FullStateLQR:
    """The ``lqr`` baseline of ``agents.evaluate`` for `env`: full-state LQR with the
    ``configs/lqr.yaml`` entry of `env_id`, reading the env's (privileged) state."""
    from agents.controller_config import load_controller_config

    return FullStateLQR.from_env(env, load_controller_config(env_id))


def _check_positive(name: str, value: float) -> float:
    value = float(value)
    if not np.isfinite(value) or value <= 0.0:
        raise ValueError(f"residual {name} must be a positive number, got {value}")
    return value


class ResidualLaw:
    """The applied action ``clip(a_LQR(x) + scale * g(x) * r, -1, 1)`` for the current state
    of the env that `lqr` reads (its ``state_source``), for residuals ``r`` ``(B, 2)``.

    Parameters
    ----------
    lqr : FullStateLQR
        The base controller, bound to an env (``FullStateLQR.from_env``).
    scale : float
        Multiplier of the residual (1: the residual can span the whole action range).
    fade : float, optional
        Joint-angle error [rad] below which the residual fades out quadratically
        (:func:`residual_gain`); None: the residual acts everywhere.
    """

    def __init__(self, lqr: FullStateLQR, scale: float = 1.0, fade: float | None = None):
        if lqr.state_source is None:
            raise TypeError("ResidualLaw needs an LQR that reads an env (FullStateLQR.from_env)")
        self.lqr, self.scale = lqr, _check_positive("scale", scale)
        self.fade = None if fade is None else _check_positive("fade", fade)

    def __call__(self, residual: np.ndarray) -> np.ndarray:
        """Applied actions ``(B, 2)`` float32."""
        states, targets = self.lqr.state_source()
        base = self.lqr.act(states, targets)
        gain = residual_gain(states, targets, self.fade)
        return combine(base, np.asarray(residual, dtype=np.float64).reshape(base.shape),
                       self.scale * gain)


class ResidualLQR(gym.ActionWrapper):
    """A single FlexArm env whose action is a residual on the full-state LQR action.

    Parameters
    ----------
    env : gymnasium.Env
        A FlexArm env (``gymnasium.make("FlexArm2BT-v0", ...)``, wrappers allowed).
    scale, fade : float
        Of :class:`ResidualLaw`.
    lqr : FullStateLQR, optional
        The base controller; by default :func:`baseline_lqr`, the ``lqr`` baseline of
        ``agents.evaluate`` (``configs/lqr.yaml``'s weights for `env_id` and the env's task).
    env_id : str, optional
        Which ``configs/lqr.yaml`` entry; by default the env's own id (``env.spec.id``).
    """

    def __init__(self, env: gym.Env, scale: float = 1.0, lqr: FullStateLQR | None = None,
                 env_id: str | None = None, fade: float | None = None):
        super().__init__(env)
        if lqr is None:
            spec = env.unwrapped.spec or env.spec
            env_id = env_id or (spec.id if spec is not None else None)
            if env_id is None:
                raise TypeError("ResidualLQR needs env_id (the env has no spec) or lqr")
            lqr = baseline_lqr(env, env_id)
        self.law = ResidualLaw(lqr, scale, fade)

    def action(self, action: Any) -> np.ndarray:
        return self.law(action).reshape(self.action_space.shape)


def _vec_env_wrapper_class() -> type:
    from stable_baselines3.common.vec_env import VecEnvWrapper

    class ResidualLQRVecEnv(VecEnvWrapper):
        """The batched env's SB3 adapter with actions residual on the full-state LQR.

        Parameters
        ----------
        venv : FlexArmSB3VecEnv
            The adapter itself (not wrapped: the LQR reads its arms' states).
        scale, fade : float
            Of :class:`ResidualLaw`.
        lqr : FullStateLQR, optional
            The base controller; by default :func:`baseline_lqr` of the batched env.
        env_id : str
            Which ``configs/lqr.yaml`` entry the default LQR takes (needed without `lqr`).
        """

        def __init__(self, venv: Any, scale: float = 1.0, lqr: FullStateLQR | None = None,
                     env_id: str | None = None, fade: float | None = None):
            super().__init__(venv)
            if lqr is None:
                batched = getattr(venv, "venv", None)
                if batched is None or not hasattr(batched, "core"):
                    raise TypeError(f"ResidualLQRVecEnv needs a FlexArmSB3VecEnv, got "
                                    f"{type(venv).__name__}")
                if env_id is None:
                    raise TypeError("ResidualLQRVecEnv needs env_id (its configs/lqr.yaml "
                                    "entry) or lqr")
                lqr = baseline_lqr(batched, env_id)
            self.law = ResidualLaw(lqr, scale, fade)

        def reset(self) -> np.ndarray:
            return self.venv.reset()

        def step_async(self, actions: np.ndarray) -> None:
            self.venv.step_async(self.law(actions))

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
