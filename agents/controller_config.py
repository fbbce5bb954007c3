"""The controllers' settings: ``configs/lqr.yaml``, keyed by env id.

:class:`ControllerConfig` is one env id's entry: the LQR weights (:class:`LQRWeights`, Bryson's
rule), the Kalman filter's noise model (:class:`KalmanNoise`), each with a ``suppress``
variant, and the joint PD gains (:class:`PDGains`). :func:`load_controller_config` reads it
(like rl-baselines3-zoo's hyperparameter files) with the project's validation, so an invalid
entry raises :class:`~flexarm_env.config.ConfigError` naming the file and the key.
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from flexarm_env.config import CONFIG_DIR, ConfigError, dataclass_from_mapping

__all__ = [
    "DEFAULT_CONFIG",
    "ControllerConfig",
    "KalmanNoise",
    "LQRWeights",
    "PDGains",
    "load_controller_config",
    "load_env_entry",
]

#: The controller config shipped with the project (``configs/lqr.yaml``, found installed or
#: in a checkout through :data:`flexarm_env.config.CONFIG_DIR`).
DEFAULT_CONFIG = os.path.join(str(CONFIG_DIR), "lqr.yaml")


def _bound(default: Any) -> Any:
    return field(default=default, metadata={"gt": 0})


@dataclass(frozen=True)
class LQRWeights:
    """Bryson's-rule LQR weights: each entry is the largest acceptable value of a quantity.

    A quantity ``z_i = C_i (x - x*)`` with acceptable maximum ``z_i,max`` adds
    ``C_i^T C_i / z_i,max^2`` to ``Q``; a None entry leaves it out. All deviations are from the
    operating point (the target at rest under gravity), so the deflection weights act on the
    vibration about the static sag, not on the sag itself.

    Attributes
    ----------
    tip : float or None
        Tip B position error per world axis [m].
    joint_angle : float or None
        Joint angle errors [rad] (needed where the tip alone does not fix the joints, e.g. the
        stretched-out arm).
    joint_rate : float or None
        Joint rates [rad/s].
    inplane, outplane : float or None
        In-plane and out-of-plane tip deflection of each link in its own frame [m].
    twist : float or None
        Tip twist of each link [rad].
    inplane_rate, outplane_rate : float or None
        Their rates [m/s].
    twist_rate : float or None
        [rad/s].
    torque : float
        Acceptable torque as a fraction of each joint's limit; ``R = diag(1 / (torque *
        tau_max,i)^2)``.
    """

    tip: float | None = _bound(0.01)
    joint_angle: float | None = _bound(0.05)
    joint_rate: float | None = _bound(2.0)
    inplane: float | None = _bound(0.002)
    outplane: float | None = _bound(2e-4)
    twist: float | None = _bound(0.005)
    inplane_rate: float | None = _bound(0.05)
    outplane_rate: float | None = _bound(0.01)
    twist_rate: float | None = _bound(0.1)
    torque: float = _bound(1.0)


@dataclass(frozen=True)
class KalmanNoise:
    """Noise model of the steady-state Kalman filter of :class:`agents.lqr.OutputFeedbackLQR`.

    The env's observations are noise-free, so these are design choices, not sensor data: they
    set how fast the filter trusts the observation over its model (and absorb the float32
    rounding of the observation and the linearisation error of the model).

    Attributes
    ----------
    torque : float
        Standard deviation of an unmodelled joint torque disturbance, constant over a control
        period, as a fraction of each joint's torque limit; enters through ``Bd``.
    state : float
        Standard deviation of a white disturbance on every state per period, in state units
        (rad, rad/s, modal units); keeps the filter Riccati equation well posed.
    observation : float
        Standard deviation of each (scaled, order-one) observation entry.
    """

    torque: float = _bound(0.05)
    state: float = _bound(1e-5)
    observation: float = _bound(1e-3)


@dataclass(frozen=True)
class PDGains:
    """Joint PD baseline (:class:`agents.baselines.PDPolicy`) with gravity compensation.

    Each joint is tuned as a rigid inertia ``M_ii`` (the mass matrix at the target):
    ``kp = M_ii omega^2``, ``kd = 2 zeta omega M_ii`` with ``omega = 2 pi frequency``.

    Attributes
    ----------
    frequency : float
        Closed-loop natural frequency of each joint [Hz].
    damping_ratio : float
    """

    frequency: float = _bound(1.0)
    damping_ratio: float = _bound(1.0)


@dataclass(frozen=True)
class ControllerConfig:
    """One env id's entry of ``configs/lqr.yaml``.

    Attributes
    ----------
    weights : LQRWeights
        LQR weights (the ``reach`` task, and any task without its own).
    suppress_weights : LQRWeights or None
        LQR weights for the ``suppress`` task (None: `weights`). Holding the joints stiffly
        against a released deflection stiffens the arm into its clamped modes; vibration
        suppression wants looser joint and tip weights and heavier deflection weights.
    kalman : KalmanNoise
        Filter noise model of ``lqr-output`` (``reach``, and any task without its own).
    suppress_kalman : KalmanNoise or None
        The same for ``suppress`` (None: `kalman`).
    pd : PDGains
    """

    weights: LQRWeights = LQRWeights()
    suppress_weights: LQRWeights | None = None
    kalman: KalmanNoise = KalmanNoise()
    suppress_kalman: KalmanNoise | None = None
    pd: PDGains = PDGains()

    def weights_for(self, task: str | None) -> LQRWeights:
        """The LQR weights of `task` (``"reach"``, ``"suppress"`` or None)."""
        if task == "suppress" and self.suppress_weights is not None:
            return self.suppress_weights
        return self.weights

    def kalman_for(self, task: str | None) -> KalmanNoise:
        """The filter noise model of `task` (``"reach"``, ``"suppress"`` or None)."""
        if task == "suppress" and self.suppress_kalman is not None:
            return self.suppress_kalman
        return self.kalman


def load_env_entry(cls: type, env_id: str, path: str | os.PathLike[str]) -> Any:
    """The dataclass `cls` from the entry ``env_id`` of a YAML file keyed by env id (the
    layout of ``configs/lqr.yaml`` and ``configs/mpc.yaml``).

    Raises
    ------
    FileNotFoundError
        If the file does not exist.
    ConfigError
        For invalid YAML, a missing env id or an invalid entry (the message names the key).
    """
    import yaml

    name = os.fspath(path)
    with open(name, encoding="utf-8") as stream:
        try:
            data = yaml.safe_load(stream)
        except yaml.YAMLError as exc:
            raise ConfigError(f"is not valid YAML: {exc}", subject=name) from None
    if not isinstance(data, Mapping) or env_id not in data:
        known = ", ".join(map(str, data)) if isinstance(data, Mapping) else "none"
        raise ConfigError(f"has no entry for env id {env_id!r} (entries: {known})",
                          subject=name)
    try:
        return dataclass_from_mapping(cls, data[env_id] or {}, env_id)
    except ConfigError as exc:
        raise exc.from_source(name) from None


def load_controller_config(env_id: str, path: str | os.PathLike[str] | None = None
                           ) -> ControllerConfig:
    """The controller settings of ``env_id`` from a YAML file keyed by env id.

    Parameters
    ----------
    env_id : str
        For example ``"FlexArm2BT-v0"``.
    path : str or path-like, optional
        Default :data:`DEFAULT_CONFIG` (``configs/lqr.yaml``).

    Raises
    ------
    FileNotFoundError, ConfigError
        As :func:`load_env_entry`.
    """
    return load_env_entry(ControllerConfig, env_id, DEFAULT_CONFIG if path is None else path)
