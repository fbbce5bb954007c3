"""Settings of the FlexArm environments: task, control, reward, termination, observation and
reward scales.

The arm itself is an :class:`~flexarm_env.config.ArmConfig`; everything the environment adds on
top of the physics lives in :class:`EnvSettings`, read from the ``env:`` section of the same YAML
file (``configs/flexarm2bt_v0.yaml``) and overridable by constructor keywords. Validation uses
:func:`~flexarm_env.validation.dataclass_from_mapping`, so a bad value raises a
:class:`~flexarm_env.validation.ConfigError` (a ``ValueError``) naming the key, e.g.
``configs/arm.yaml: env.tip_weight must be >= 0, got -1.0``.

Every field of :class:`EnvSettings` is an optional key of the ``env:`` section; the defaults
live in :class:`EnvSettings` alone (the shipped configs leave the section empty).
"""

from __future__ import annotations

import dataclasses
import errno
import math
import os
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, Literal

from flexarm_env.config import CONFIG_DIR, ArmConfig, config_from_dict
from flexarm_env.limits import MAX_SUBSTEPS
from flexarm_env.validation import ConfigError, dataclass_from_mapping
from flexarm_env.yamlio import read_yaml

__all__ = [
    "CONFIG_DIR",
    "DEFAULT_CONFIG",
    "TASKS",
    "EnvSettings",
    "ObservationScales",
    "RewardScales",
    "TASK_REWARD_SCALES",
    "builtin_configs",
    "load_env_config",
    "settings_from_mapping",
]


#: Name of the default configuration (``configs/flexarm2bt_v0.yaml``).
DEFAULT_CONFIG = "flexarm2bt_v0"

#: The tasks an environment can pose.
TASKS = ("reach", "suppress")


def _gt0(default: Any) -> Any:
    return field(default=default, metadata={"gt": 0})


def _ge0(default: Any) -> Any:
    return field(default=default, metadata={"ge": 0})


@dataclass(frozen=True)
class ObservationScales:
    """Fixed divisors that bring each observation entry to order one (all > 0).

    Attributes
    ----------
    joint_rate : float
        Joint rates [rad/s].
    inplane, outplane : float
        In-plane and out-of-plane tip deflections [m].
    twist : float
        Tip twists [rad].
    inplane_rate, outplane_rate : float
        Their rates [m/s].
    twist_rate : float
        Twist rates [rad/s].
    tip_offset : float
        OB error and tip position relative to the rigid arm [m].
    target : float
        Tip error to the target [m].
    """

    joint_rate: float = _gt0(10.0)
    inplane: float = _gt0(0.02)
    outplane: float = _gt0(5e-4)
    twist: float = _gt0(0.02)
    inplane_rate: float = _gt0(0.5)
    outplane_rate: float = _gt0(0.02)
    twist_rate: float = _gt0(1.0)
    tip_offset: float = _gt0(0.02)
    target: float = _gt0(1.0)


@dataclass(frozen=True)
class RewardScales:
    """Divisors of the reward's elastic terms (all > 0); None takes the task's default.

    The reward counts deflections in physical units: in-plane and out-of-plane tip deflections
    share one scale, so a metre of deflection costs the same in either direction, as in the
    RMS tip deflection that evaluations report. (The observation scales differ by direction:
    they bring each entry to order one, and the out-of-plane deflections are 40 times smaller.)
    The defaults differ by task (:data:`TASK_REWARD_SCALES`): a reach move bends the links by
    centimetres, while the vibration left to suppress after a release is a fraction of a
    millimetre.

    Attributes
    ----------
    deflection : float or None
        In-plane and out-of-plane tip deflections of both links, from the quasi-static shape
        [m].
    twist : float or None
        Tip twists of both links, from the quasi-static shape [rad].
    deflection_rate : float or None
        Rates of the tip deflections [m/s].
    twist_rate : float or None
        Rates of the tip twists [rad/s].
    """

    deflection: float | None = _gt0(None)
    twist: float | None = _gt0(None)
    deflection_rate: float | None = _gt0(None)
    twist_rate: float | None = _gt0(None)

    def for_task(self, task: str) -> RewardScales:
        """These scales with every None replaced by `task`'s default."""
        given = {k: v for k, v in dataclasses.asdict(self).items() if v is not None}
        return dataclasses.replace(TASK_REWARD_SCALES[task], **given)


#: Default reward scales of each task. ``reach``: a move bends the links by 1-3 cm (peak tip
#: deflection under the LQR, 30 mm on average), so 2 cm and 0.5 m/s. ``suppress``: what is
#: left to suppress after the release is 0.1-0.5 mm of RMS in-plane vibration, so the scales
#: are reach's divided by 20 (1 mm and 0.025 m/s, the same deflection-to-rate ratio); with
#: reach's scales a 0.5 mm vibration costs 1e-4 a step, against a tip term of about 0.01. The
#: twist scales are the same for both tasks: the dynamic twist (about 2 mrad RMS in
#: ``suppress``) is the link-1 torsion mode that link 2's inertia sets at theta2 != 0 and the
#: link-2 torsion released at 82 Hz, which the joint torques barely reach.
TASK_REWARD_SCALES: dict[str, RewardScales] = {
    "reach": RewardScales(deflection=0.02, twist=0.02, deflection_rate=0.5, twist_rate=1.0),
    "suppress": RewardScales(deflection=1e-3, twist=0.02, deflection_rate=0.025,
                             twist_rate=1.0),
}


@dataclass(frozen=True)
class EnvSettings:
    """Everything an environment adds to the arm's physics (see the module docstring for YAML).

    Attributes
    ----------
    task : {"reach", "suppress"}
        ``"reach"``: random start and target configurations, move the tip to the target and
        leave it still. ``"suppress"``: released at rest from a random deflected shape at a
        random configuration; hold the joints and kill the vibration.
    control_period : float
        Time between actions [s], > 0.
    substeps : int or None
        Fixed steps of ``integrator`` a control period (1 to
        :data:`flexarm_env.limits.MAX_SUBSTEPS`). None: automatic for the explicit schemes
        (:func:`flexarm_env.envs.physics.auto_substeps`: for RK8 ``omega h <= 2.5`` for the
        fastest mode of the stretched-out arm and ``omega h <= 3.8`` for the fastest over
        elbow angles); ``ros34pw2`` needs it given.
    integrator : {"rk8", "rk4", "ros34pw2"}
        The fixed-step method (:func:`flexarm_env.dynamics.integrate.fixed_step_method`). The
        default ``rk8`` is explicit: its step must resolve the basis's fastest mode.
        ``ros34pw2`` (Rosenbrock-W, linearly implicit in the elastic forces, L-stable) need
        not, which pays on a basis with stiff modes: ``configs/flexarm2bt_v0_fine.yaml`` uses
        it at 32 steps a period where RK8 needs 103.
    torque_limits : (float, float) or None
        Joint torques [N m] that actions of +-1 map to (> 0). The default ``(1.25, 0.3)`` is
        that sizing for the default arm (``configs/flexarm2bt_v0.yaml``), rounded: a 90 degree
        bang-bang move of joint 1 in 1 s with the arm stretched out needs ``M11 alpha = 0.199
        * 2 pi = 1.25`` N m; joint 2 holding link 2 straight meanwhile needs ``|M12| alpha =
        0.31`` N m (with 0.3 N m it moves link 2 alone through 90 degrees in 0.7 s). None:
        sized by that rule for the arm at hand
        (:func:`flexarm_env.envs.physics.default_torque_limits`).
    max_episode_steps : int
        Episode length before truncation (>= 1); the registered ``TimeLimit`` and the batched
        env's internal truncation use it.
    theta_low, theta_high : (float, float)
        Ranges [rad] of the joint angles drawn for start and target configurations (the
        default ``|theta2| <= 2.5`` keeps link 2 off link 1).
    deflection_amplitude : (float, float, float)
        ``suppress`` only (>= 0): the arm is released from the quasi-static shape plus the
        static shape under a load at tip B that displaces B in the plane (normal to link 2) and
        out of the plane, and twists link 2's tip, by amounts drawn uniformly in ``+-`` these
        ([m], [m], [rad]); see :meth:`flexarm_env.envs.core.FlexArmCore.release_shape`.
    tip_weight, deflection_weight, rate_weight, control_weight : float
        Reward weights (>= 0), see :class:`~flexarm_env.envs.flexarm.FlexArm2BTEnv`.
    termination_penalty : float
        Subtracted from the reward of the step that terminates the episode (>= 0), on top of
        the state cost of the episode's remaining steps (that step's tip, deflection and rate
        costs, for each of the ``max_episode_steps`` not taken). Every other term is a cost,
        so without these leaving the model's validity range early would shorten the sum of
        costs and pay.
    max_deflection : float
        Termination when an in-plane or out-of-plane tip deflection exceeds this fraction of
        its link's length (> 0; the default 0.1 is 5 cm on the default arm).
    max_twist : float
        Termination when a tip twist exceeds this [rad] (> 0).
    max_link_rate : float
        Termination when a link's angular rate (``theta1_dot`` or ``theta1_dot +
        theta2_dot``) exceeds this [rad/s] (> 0). A backstop: with the config's
        ``geometric_stiffening`` (the default) a fast link stiffens as a spinning beam does,
        and the default 40 rad/s is beyond what the default arm's motors reach in an episode
        with its deflections within ``max_deflection`` (``benchmarks/stiffening.py``). A
        config with ``geometric_stiffening: false`` (the paper's linear floating-frame model)
        softens unphysically near a link's first bending frequency (18 rad/s for the default
        arm's link 2): give it 10 rad/s or less.
    success_tolerance : float
        ``is_success`` needs the tip within this distance of the target [m] (> 0).
    success_speed : float
        ... and the tip slower than this [m/s] (> 0).
    energy_info : bool
        Whether ``info`` has the energies (``energy_kinetic``, ``energy_elastic``,
        ``energy_gravity``, ``energy_total``). They come from the compiled kernel
        (:func:`flexarm_env.dynamics.kernel.energies`) and cost 29-42 us a step on a 2-core
        AMD EPYC, most of it the call's overhead (``benchmarks/step_throughput.py``'s
        breakdown), 4-6 % of a single environment's step.
    observation_scales : ObservationScales
    reward_scales : RewardScales
        Divisors of the reward's deflection and rate terms; entries left None follow the task
        (:data:`TASK_REWARD_SCALES`).
    """

    task: Literal["reach", "suppress"] = "reach"
    control_period: float = _gt0(0.01)
    substeps: int | None = field(default=None, metadata={"ge": 1, "le": MAX_SUBSTEPS})
    integrator: Literal["rk8", "rk4", "ros34pw2"] = "rk8"
    torque_limits: tuple[float, float] | None = _gt0((1.25, 0.3))
    max_episode_steps: int = field(default=300, metadata={"ge": 1})
    theta_low: tuple[float, float] = (-math.pi, -2.5)
    theta_high: tuple[float, float] = (math.pi, 2.5)
    deflection_amplitude: tuple[float, float, float] = _ge0((0.01, 0.002, 0.01))
    tip_weight: float = _ge0(1.0)
    deflection_weight: float = _ge0(0.1)
    rate_weight: float = _ge0(0.01)
    control_weight: float = _ge0(0.01)
    termination_penalty: float = _ge0(100.0)
    max_deflection: float = _gt0(0.1)
    max_twist: float = _gt0(0.3)
    max_link_rate: float = _gt0(40.0)
    success_tolerance: float = _gt0(0.01)
    success_speed: float = _gt0(0.02)
    energy_info: bool = True
    observation_scales: ObservationScales = ObservationScales()
    reward_scales: RewardScales = RewardScales()

    def __post_init__(self) -> None:
        low, high = self.theta_low, self.theta_high
        if all(isinstance(v, (int, float)) for v in (*low, *high)):
            for i in range(2):
                if not low[i] < high[i]:
                    raise ConfigError(
                        f"must be < theta_high[{i}] = {high[i]!r}", f"theta_low[{i}]", low[i]
                    )

    def as_dict(self) -> dict[str, Any]:
        """Plain nested dict of the settings (tuples kept), e.g. for a run's saved config."""
        return dataclasses.asdict(self)


def settings_from_mapping(base: EnvSettings, overrides: Mapping[str, Any] | None,
                          path: str = "", source: str | None = None) -> EnvSettings:
    """Validated copy of `base` with `overrides` (raw values, e.g. a YAML ``env:`` section).

    A nested ``observation_scales`` or ``reward_scales`` mapping may give only some scales.
    None is a value like any other: ``substeps`` and ``torque_limits`` accept it (automatic
    sizing), ``reward_scales`` entries take it as the task's default, other keys reject it.

    Raises
    ------
    ConfigError
        For an unknown key or an invalid value; the message names `path` + the key (and
        `source`).
    """
    if overrides is None:
        return base
    if not isinstance(overrides, Mapping):
        raise ConfigError("must be a mapping", path, overrides, source, subject="env settings")
    data = base.as_dict()
    for key, value in overrides.items():
        if key in ("observation_scales", "reward_scales") and isinstance(value, Mapping):
            data[key] = {**data[key], **value}
        else:
            data[key] = value
    try:
        return dataclass_from_mapping(EnvSettings, data, path)
    except ConfigError as exc:
        raise exc.from_source(source) from None


def builtin_configs() -> list[str]:
    """Names of the shipped configurations (``configs/<name>.yaml``)."""
    if not CONFIG_DIR.is_dir():
        return []
    return sorted(p.stem for p in CONFIG_DIR.glob("*.yaml"))


def _resolve_path(config: str | os.PathLike[str]) -> str:
    text = os.fspath(config)
    looks_like_name = os.sep not in text and "/" not in text and not text.endswith(
        (".yaml", ".yml"))
    if looks_like_name:
        path = CONFIG_DIR / f"{text}.yaml"
        if not path.is_file():
            names = ", ".join(builtin_configs()) or f"none found in {CONFIG_DIR}"
            raise FileNotFoundError(
                errno.ENOENT, f"no shipped configuration named {text!r} (shipped: {names})",
                str(path))
        return str(path)
    return text


def load_env_config(config: Any = None) -> tuple[ArmConfig, EnvSettings]:
    """The arm and the environment settings of `config`.

    Parameters
    ----------
    config : None, str, path-like, Mapping or ArmConfig
        None: the default, ``configs/flexarm2bt_v0.yaml``. A string without a path separator
        or ``.yaml`` suffix names a shipped configuration (``"flexarm2b_v0"``); any other
        string or path is a YAML file. A mapping has the YAML layout. Each may carry an
        ``env:`` section (:class:`EnvSettings`); the rest is the arm
        (:func:`flexarm_env.config.config_from_dict`). An :class:`ArmConfig` gets the default
        settings.

    Raises
    ------
    FileNotFoundError
        For a missing file or an unknown shipped name.
    ConfigError
        For an invalid arm or ``env:`` entry (the message names the file, key path and value).
    """
    if config is None:
        config = DEFAULT_CONFIG
    if isinstance(config, ArmConfig):
        return config, EnvSettings()
    source = None
    if isinstance(config, (str, os.PathLike)):
        source = _resolve_path(config)
        data = read_yaml(source)
    elif isinstance(config, Mapping):
        data = config
    else:
        raise TypeError(f"config must be a file name, a shipped config name, a mapping or an "
                        f"ArmConfig, got {type(config).__name__}")
    if not isinstance(data, Mapping):
        raise ConfigError("must be a mapping of top-level keys", "", data, source,
                          subject="the configuration")
    data = dict(data)
    env_section = data.pop("env", None)
    arm = config_from_dict(data, source=source)
    settings = settings_from_mapping(EnvSettings(), env_section, "env", source)
    return arm, settings
