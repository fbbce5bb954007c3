"""Reference policies without learning: zero torque and joint PD with gravity compensation.

Both have SB3's ``predict(obs, state=None, episode_start=None, deterministic=True)`` and read
only the env's observations (the PD's holding torque comes from the model at the observed
target, as a feed-forward).
"""

from __future__ import annotations

from collections import OrderedDict
from typing import Any

import numpy as np

from agents.controller_config import ControllerConfig, PDGains
from agents.plant import operating_point

__all__ = ["PDPolicy", "ZeroPolicy"]


class ZeroPolicy:
    """Zero joint torque: the arm is released and left alone (the joints are free)."""

    def predict(self, observation: Any, state: Any = None, episode_start: Any = None,
                deterministic: bool = True) -> tuple[np.ndarray, Any]:
        obs = np.asarray(observation)
        shape = (2,) if obs.ndim == 1 else (obs.shape[0], 2)
        return np.zeros(shape, dtype=np.float32), state


class PDPolicy:
    """Decoupled joint PD on the observed angle errors and rates, plus the holding torque.

    ``tau_i = tau*_i + kp_i e_i - kd_i thetadot_i``, saturated at the torque limits, with
    ``e`` the observed joint-angle error to the target, ``tau*`` the torque that holds the
    arm at rest at the target (:func:`agents.plant.operating_point`), and gains from each
    joint's rigid inertia at the target (:class:`agents.controller_config.PDGains`):
    ``kp_i = M_ii omega^2``, ``kd_i = 2 zeta omega M_ii``. It knows nothing of the flexible
    modes: the classic industrial baseline.

    Parameters
    ----------
    model : FlexArmModel
    torque_limits : array_like (2,)
    gains : PDGains
    read : callable
        ``observations (B, p) -> (theta_error (B, 2), theta_dot (B, 2), target (B, 2))`` in
        physical units; :meth:`from_env` builds it from the env's observation layout.
    """

    cache_size = 4096

    def __init__(self, model: Any, torque_limits: Any, gains: PDGains, read: Any):
        self.model = model
        self.torque_limits = np.asarray(torque_limits, dtype=float).reshape(2)
        self.gains = gains
        self.read = read
        self._cache: OrderedDict[tuple[float, float], tuple[np.ndarray, np.ndarray, np.ndarray]]
        self._cache = OrderedDict()

    @classmethod
    def from_env(cls, env: Any, config: ControllerConfig | None = None) -> PDPolicy:
        from agents import envutils

        spec = envutils.env_spec(env)
        labels = envutils.observation_labels()
        err = [labels.index("theta1_error"), labels.index("theta2_error")]
        rate = [labels.index("theta1_dot"), labels.index("theta2_dot")]
        scale = spec.observation_scale

        def read(obs: np.ndarray):
            y = np.atleast_2d(np.asarray(obs, dtype=float))
            return (y[:, err] * scale[err], y[:, rate] * scale[rate],
                    spec.target_from_observation(y))

        return cls(spec.model, spec.torque_limits, (config or ControllerConfig()).pd, read)

    def _design(self, target: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        # float32 observations give the target to ~1e-7 rad; 1e-5 rad buckets share a design.
        key = (round(float(target[0]), 5), round(float(target[1]), 5))
        hit = self._cache.get(key)
        if hit is None:
            point = operating_point(self.model, np.array(key))
            inertia = np.diag(self.model.mass_matrix(point.state[: self.model.layout.nq]))[:2]
            omega = 2.0 * np.pi * self.gains.frequency
            hit = (point.torque, inertia * omega**2,
                   2.0 * self.gains.damping_ratio * omega * inertia)
            self._cache[key] = hit
            if len(self._cache) > self.cache_size:
                self._cache.popitem(last=False)
        return hit

    def predict(self, observation: Any, state: Any = None, episode_start: Any = None,
                deterministic: bool = True) -> tuple[np.ndarray, Any]:
        obs = np.asarray(observation, dtype=float)
        error, rate, target = self.read(obs)
        actions = np.empty((error.shape[0], 2), dtype=np.float32)
        for i in range(error.shape[0]):
            hold, kp, kd = self._design(target[i])
            tau = hold + kp * error[i] - kd * rate[i]
            actions[i] = np.clip(tau / self.torque_limits, -1.0, 1.0)
        return (actions[0] if obs.ndim == 1 else actions), state
