"""Array logic shared by the single and the batched FlexArm environments.

Everything here works on batches (a leading axis over arms): the single environment
(:mod:`flexarm_env.envs.flexarm`) calls it with one arm, the batched one
(:mod:`flexarm_env.envs.vector`) with all of them, so both run exactly the same code for the
task sampling, the physics step, the observation, the reward, termination and ``info``.

The physics is the model's: the objects :mod:`flexarm_env.envs.physics` builds once per arm
configuration and shares (the :class:`~flexarm_env.dynamics.model.FlexArmModel`, the
:class:`~flexarm_env.dynamics.integrate.FixedStepper` that advances it, the quasi-static shape)
and :mod:`flexarm_env.dynamics.kinematics` for tip positions and deflections. Nothing here
derives dynamics; it only reads the model's outputs.

The observation is defined once, by :data:`OBSERVATION_TABLE` (name, scale, bound of each
entry); the labels, scales, bounds and the slices :meth:`FlexArmCore.observation` fills all
derive from it. An absurd but finite state (``set_state``) may overflow: the environments run
each ``reset`` and ``step`` inside one ``np.errstate(all="ignore")``, and so should any other
caller of :meth:`FlexArmCore.advance`, :meth:`~FlexArmCore.measure`,
:meth:`~FlexArmCore.observation` and :meth:`~FlexArmCore.info` that may meet such a state.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
from gymnasium import spaces

from flexarm_env.config import ArmConfig
from flexarm_env.dynamics import kernel
from flexarm_env.dynamics.kinematics import tip_motion, tip_position
from flexarm_env.envs.physics import (
    default_torque_limits,
    deflection_matrix,
    shared_physics,
    wrap_angle,
)
from flexarm_env.envs.settings import EnvSettings, load_env_config, settings_from_mapping

__all__ = [
    "DEFLECTION_LABELS",
    "OBSERVATION_LABELS",
    "OBSERVATION_TABLE",
    "RESET_OPTIONS",
    "FlexArmCore",
    "Measurements",
    "build_core",
    "keyword_overrides",
    "unmodelled_observations",
]

#: Order of the six tip quantities used throughout (deflections [m] and twists [rad]).
DEFLECTION_LABELS = (
    "inplane_1", "inplane_2", "outplane_1", "outplane_2", "twist_1", "twist_2",
)

#: Bound of every scaled observation entry (the entries are clipped to it).
OBS_CLIP = 10.0

#: The observation, entry by entry: ``(name, scale, bound)``. The entry is the physical
#: quantity divided by `scale` (a number, or the name of an
#: :class:`~flexarm_env.envs.settings.ObservationScales` field) and clipped to ``+-bound``.
#: The environment's docstring documents the same table (a test compares them).
OBSERVATION_TABLE: tuple[tuple[str, float | str, float], ...] = (
    ("cos_theta1", 1.0, 1.0), ("sin_theta1", 1.0, 1.0),
    ("cos_theta2", 1.0, 1.0), ("sin_theta2", 1.0, 1.0),
    ("theta1_dot", "joint_rate", OBS_CLIP), ("theta2_dot", "joint_rate", OBS_CLIP),
    *((name, name[:-2], OBS_CLIP) for name in DEFLECTION_LABELS),
    *((f"{name}_rate", f"{name[:-2]}_rate", OBS_CLIP) for name in DEFLECTION_LABELS),
    ("ob_error", "tip_offset", OBS_CLIP),
    *((f"tip_offset_{axis}", "tip_offset", OBS_CLIP) for axis in "xyz"),
    *((f"target_error_{axis}", "target", OBS_CLIP) for axis in "xyz"),
    ("theta1_error", math.pi, 1.0), ("theta2_error", math.pi, 1.0),
)

#: One name per observation entry, in order (the class docstring's table follows it).
OBSERVATION_LABELS = tuple(name for name, _, _ in OBSERVATION_TABLE)


def _entries(*names: str) -> slice:
    """The slice of the observation holding the entries `names`, evenly spaced, in order."""
    index = [OBSERVATION_LABELS.index(name) for name in names]
    step = index[1] - index[0] if len(index) > 1 else 1
    if step < 1 or index != list(range(index[0], index[-1] + 1, step)):
        raise ValueError(f"observation entries {names} are not evenly spaced")
    return slice(index[0], index[-1] + 1, step)


#: Where :meth:`FlexArmCore.observation` writes each quantity.
_COS = _entries("cos_theta1", "cos_theta2")
_SIN = _entries("sin_theta1", "sin_theta2")
_JOINT_RATE = _entries("theta1_dot", "theta2_dot")
_DEFLECTION = _entries(*DEFLECTION_LABELS)
_DEFLECTION_RATE = _entries(*(f"{name}_rate" for name in DEFLECTION_LABELS))
_OB_ERROR = OBSERVATION_LABELS.index("ob_error")
_TIP_OFFSET = _entries("tip_offset_x", "tip_offset_y", "tip_offset_z")
_TARGET_ERROR = _entries("target_error_x", "target_error_y", "target_error_z")
_ANGLE_ERROR = _entries("theta1_error", "theta2_error")

#: Keys accepted in ``reset(options=...)``.
RESET_OPTIONS = ("theta_low", "theta_high", "start_theta", "target_theta",
                 "deflection_amplitude")

#: Time step of the central difference giving the tip velocity [s].
_TIP_VELOCITY_STEP = 1e-5


def unmodelled_observations(C: np.ndarray) -> np.ndarray:
    """Which observation entries are identically 0 on an arm whose tip quantities are ``C q``
    (:func:`~flexarm_env.envs.physics.deflection_matrix`): a bool mask by entry, True for a
    tip deflection or twist (and its rate) that no coordinate of the arm's basis moves. On
    FlexArm2BT-v0's default arm these are link 2's out-of-plane deflection and its rate (link
    2 keeps no out-of-plane mode); a finer basis of the same arm moves them."""
    unmodelled = np.zeros(len(OBSERVATION_LABELS), dtype=bool)
    zero_rows = ~np.any(np.asarray(C) != 0.0, axis=1)
    unmodelled[_DEFLECTION] = zero_rows
    unmodelled[_DEFLECTION_RATE] = zero_rows
    return unmodelled


def keyword_overrides(**kwargs: Any) -> dict[str, Any]:
    """The environment keywords that were given (not None), as settings overrides."""
    return {key: value for key, value in kwargs.items() if value is not None}


def build_core(config: Any, overrides: Mapping[str, Any]) -> FlexArmCore:
    """The core for `config` (see :func:`~flexarm_env.envs.settings.load_env_config`) with the
    settings `overrides` (:func:`keyword_overrides` of an environment's keywords)."""
    arm, settings = load_env_config(config)
    if "torque_limits" in overrides and np.ndim(overrides["torque_limits"]) == 1:
        overrides = {**overrides, "torque_limits": tuple(np.asarray(overrides["torque_limits"]
                                                                    ).tolist())}
    settings = settings_from_mapping(settings, overrides)
    return FlexArmCore(arm, settings)


@dataclass(eq=False, slots=True)
class Measurements:
    """What the observation, reward, termination and ``info`` are computed from (arrays over B).

    Attributes
    ----------
    state : (B, nx)
    theta, theta_dot : (B, 2) joint angles [rad] (unwrapped) and rates [rad/s]
    deflection, deflection_rate : (B, 6) tip quantities of :data:`DEFLECTION_LABELS` and rates
    static_deflection : (B, 6) the same for the quasi-static shape at the current angles
    tip, tip_velocity : (B, 3) flexible tip B [m] and its velocity [m/s]
    tip_speed : (B,) ``|tip_velocity|`` [m/s]
    rigid_tip : (B, 3) tip of the rigid arm at the same joint angles [m]
    target_theta : (B, 2); target_tip : (B, 3)
    target_offset : (B, 3) ``target_tip - tip`` [m]
    ob, ob_rigid : (B,) ``|OB|`` of the flexible and the rigid arm [m]; ob_error : ``ob - ob_rigid``
    tip_error : (B,) distance from tip B to the target [m]
    """

    state: np.ndarray
    theta: np.ndarray
    theta_dot: np.ndarray
    deflection: np.ndarray
    deflection_rate: np.ndarray
    static_deflection: np.ndarray
    tip: np.ndarray
    tip_velocity: np.ndarray
    tip_speed: np.ndarray
    rigid_tip: np.ndarray
    target_theta: np.ndarray
    target_tip: np.ndarray
    target_offset: np.ndarray
    ob: np.ndarray
    ob_rigid: np.ndarray
    ob_error: np.ndarray
    tip_error: np.ndarray


class FlexArmCore:
    """Batched task, observation, reward and termination logic for one arm and its settings.

    Parameters
    ----------
    arm : ArmConfig
        The arm (its ``torques`` and ``initial`` entries, used by open-loop scenarios, are
        ignored here).
    settings : EnvSettings

    Attributes
    ----------
    model : FlexArmModel
        Shared between environments of the same arm; never modified.
    stepper : FixedStepper
        Advances a batch by one control period.
    static : QuasiStaticShape
    torque_limits : ndarray (2,)
        [N m].
    observation_space, action_space : gymnasium.spaces.Box
        Of one arm.
    """

    def __init__(self, arm: ArmConfig, settings: EnvSettings):
        self.arm = arm
        self.settings = settings
        physics = shared_physics(arm, float(settings.control_period), settings.substeps,
                                 settings.integrator)
        self.model = physics.model
        self.stepper = physics.stepper
        self.static = physics.static
        self.omega_max = physics.omega_max
        self.layout = self.model.layout
        self.dt = float(settings.control_period)
        if settings.torque_limits is None:
            self.torque_limits = default_torque_limits(self.model)
        else:
            self.torque_limits = np.array(settings.torque_limits, dtype=float)
        self.link_lengths = np.array([link.length for link in arm.links])

        nq, nx = self.layout.nq, self.layout.nx
        C = deflection_matrix(self.model)
        self._C_state = np.zeros((12, nx))
        self._C_state[:6, :nq] = C
        self._C_state[6:, nq:] = C
        self._C_elastic = C[:, 2:]
        self.unmodelled_observations = unmodelled_observations(C)
        self._K_elastic = self.model.K[2:, 2:]

        sc = settings.observation_scales
        scale = np.array([getattr(sc, s) if isinstance(s, str) else s
                          for _, s, _ in OBSERVATION_TABLE], dtype=float)
        self.observation_scale = scale
        self._inv_scale = 1.0 / scale
        rs = settings.reward_scales.for_task(settings.task)
        self.reward_scales = rs
        self._deflection_inv_scale = 1.0 / np.array([rs.deflection] * 4 + [rs.twist] * 2)
        self._rate_inv_scale = 1.0 / np.array([rs.deflection_rate] * 4 + [rs.twist_rate] * 2)
        high = np.array([bound for _, _, bound in OBSERVATION_TABLE], dtype=float)
        self._obs_low, self._obs_high = -high, high
        self.observation_space = spaces.Box(-high.astype(np.float32), high.astype(np.float32),
                                            dtype=np.float32)
        self.action_space = spaces.Box(-1.0, 1.0, shape=(2,), dtype=np.float32)
        self._limits = np.concatenate([settings.max_deflection * self.link_lengths,
                                       settings.max_deflection * self.link_lengths,
                                       [settings.max_twist, settings.max_twist]])

    def release_shape(self, q: np.ndarray, d: np.ndarray) -> np.ndarray:
        """Elastic coordinates ``(nq - 2,)`` of the least-strain-energy shape (at the joint
        angles and quasi-static shape `q` ``(nq,)``) that moves tip B by ``d[0]`` in the plane,
        normal to link 2, and ``d[1]`` out of the plane, and twists link 2's tip by ``d[2]``.

        That is the static shape under a force and a twisting torque at the tip,
        ``K^-1 G^T (G K^-1 G^T)^+ d`` with ``G`` the three constraints' gradients (tip B's by
        central differences of the kinematics). Constraints a model cannot meet (the plane
        element has no out-of-plane or twist coordinates) are dropped by the pseudo-inverse.
        """
        nq = self.layout.nq
        ne = nq - 2
        if ne == 0:
            return np.zeros(0)
        eps = 1e-6
        Q = np.repeat(q[None], 2 * ne, axis=0)
        idx = np.arange(ne)
        Q[idx, 2 + idx] += eps
        Q[ne + idx, 2 + idx] -= eps
        tips = tip_position(self.model, Q)
        J = (tips[:ne] - tips[ne:]).T / (2.0 * eps)  # (3, ne): d tip B / d elastic coordinates
        angle = q[0] + q[1]
        normal = np.array([-np.sin(angle), np.cos(angle), 0.0])
        G = np.vstack([normal @ J, J[2], self._C_elastic[5]])
        K_inv_Gt = np.linalg.solve(self._K_elastic, G.T)
        return K_inv_Gt @ (np.linalg.pinv(G @ K_inv_Gt, rcond=1e-10) @ d)

    # ------------------------------------------------------------------ reset
    def parse_options(self, options: Mapping[str, Any] | None) -> dict[str, np.ndarray]:
        """Validated ``reset`` options with the settings' defaults filled in.

        Raises
        ------
        ValueError
            For an unknown key, a wrong shape, a non-finite value, ``theta_low >= theta_high``,
            a negative amplitude or ``target_theta`` with the ``suppress`` task.
        """
        s = self.settings
        out = {
            "theta_low": np.array(s.theta_low, dtype=float),
            "theta_high": np.array(s.theta_high, dtype=float),
            "deflection_amplitude": np.array(s.deflection_amplitude, dtype=float),
        }
        if not options:
            return out
        if not isinstance(options, Mapping):
            raise ValueError(f"reset options must be a dict, got {type(options).__name__}")
        unknown = [key for key in options if key not in RESET_OPTIONS]
        if unknown:
            raise ValueError(f"unknown reset option(s) {', '.join(map(repr, unknown))}; "
                             f"allowed: {', '.join(RESET_OPTIONS)}")
        for key, value in options.items():
            size = 3 if key == "deflection_amplitude" else 2
            try:
                array = np.array(value, dtype=float)
            except (TypeError, ValueError):
                raise ValueError(f"reset option {key!r} must be {size} numbers, "
                                 f"got {value!r}") from None
            if array.shape != (size,):
                raise ValueError(f"reset option {key!r} must have shape ({size},), got shape "
                                 f"{array.shape}")
            if not np.all(np.isfinite(array)):
                raise ValueError(f"reset option {key!r} must be finite, got {array.tolist()}")
            out[key] = array
        if not np.all(out["theta_low"] < out["theta_high"]):
            raise ValueError(f"reset options need theta_low < theta_high, got "
                             f"{out['theta_low'].tolist()} and {out['theta_high'].tolist()}")
        if np.any(out["deflection_amplitude"] < 0):
            raise ValueError("reset option 'deflection_amplitude' must be >= 0, got "
                             f"{out['deflection_amplitude'].tolist()}")
        if "target_theta" in out and s.task == "suppress":
            raise ValueError("reset option 'target_theta' does not apply to the 'suppress' "
                             "task (its target is the start configuration)")
        return out

    def sample(self, rng: np.random.Generator, options: dict[str, np.ndarray]
               ) -> tuple[np.ndarray, np.ndarray]:
        """Draw one episode's start state ``(nx,)`` and target angles ``(2,)`` from `rng`.

        `options` comes from :meth:`parse_options`. Draws, in order: the start angles (unless
        given), then the target angles (``reach``, unless given) or the three initial tip
        displacements of :meth:`release_shape` (``suppress``).
        """
        low, high = options["theta_low"], options["theta_high"]
        start = options.get("start_theta")
        if start is None:
            start = rng.uniform(low, high)
        if self.settings.task == "reach":
            target = options.get("target_theta")
            if target is None:
                target = rng.uniform(low, high)
        else:
            target = start.copy()
        q = self.static.coordinates(start[None])[0]
        if self.settings.task == "suppress":
            d = rng.uniform(-1.0, 1.0, size=3) * options["deflection_amplitude"]
            q[2:] += self.release_shape(q, d)
        state = np.zeros(self.layout.nx)
        state[: self.layout.nq] = q
        return state, np.array(target, dtype=float)

    def target_tips(self, target_theta: np.ndarray) -> np.ndarray:
        """Target points ``(B, 3)``: tip B of the arm at rest at the target angles (so the
        static sag no torque can remove is part of the target)."""
        return tip_position(self.model, self.static.coordinates(target_theta))

    # ------------------------------------------------------------------ step
    def check_actions(self, actions: Any, shape: tuple[int, ...]) -> np.ndarray:
        """Actions as float64 of `shape`, clipped to [-1, 1].

        Raises
        ------
        ValueError
            For a wrong shape or a NaN or infinite entry (the message says which).
        """
        try:
            a = np.asarray(actions, dtype=float)
        except (TypeError, ValueError):
            raise ValueError(f"action must be an array of numbers with shape {shape}, got "
                             f"{actions!r}") from None
        if a.shape != shape:
            raise ValueError(f"action must have shape {shape}, got shape {a.shape}")
        if not np.isfinite(a).all():
            where = [tuple(int(j) for j in i) for i in np.argwhere(~np.isfinite(a))[:4]]
            shown = a.tolist() if a.size <= 8 else "..."
            raise ValueError(f"action contains NaN or infinite entries at index "
                             f"{', '.join(map(str, where))}: {shown}")
        return np.minimum(np.maximum(a, -1.0), 1.0)

    def advance(self, states: np.ndarray, actions: np.ndarray
                ) -> tuple[np.ndarray, np.ndarray]:
        """One control period for a batch: ``(new_states, diverged)``.

        A row whose new state is not finite keeps its old state and is flagged ``diverged``.
        """
        new = self.stepper.step(states, actions * self.torque_limits)
        diverged = ~np.isfinite(new).all(axis=1)
        if diverged.any():
            new[diverged] = states[diverged]
        return new, diverged

    def measure(self, states: np.ndarray, target_theta: np.ndarray, target_tip: np.ndarray
                ) -> Measurements:
        """Everything derived from a batch of states (see :class:`Measurements`)."""
        nq = self.layout.nq
        # Tip B, its velocity, the rigid tip and target - tip, and their norms in one einsum
        # (faster than np.linalg.norm for small batches).
        points = np.empty((states.shape[0], 4, 3))
        points[:, :3] = tip_motion(self.model, states, _TIP_VELOCITY_STEP)
        tip, rigid, offset = points[:, 0], points[:, 2], points[:, 3]
        np.subtract(target_tip, tip, out=offset)
        lengths = np.sqrt(np.einsum("Bki,Bki->Bk", points, points))
        ob, ob_rigid = lengths[:, 0], lengths[:, 2]
        linear = states @ self._C_state.T
        theta = states[:, :2]
        return Measurements(
            state=states, theta=theta, theta_dot=states[:, nq:nq + 2], deflection=linear[:, :6],
            deflection_rate=linear[:, 6:], static_deflection=self.static.deflections(theta),
            tip=tip, tip_velocity=points[:, 1], tip_speed=lengths[:, 1], rigid_tip=rigid,
            target_theta=target_theta, target_tip=target_tip, target_offset=offset, ob=ob,
            ob_rigid=ob_rigid, ob_error=ob - ob_rigid, tip_error=lengths[:, 3])

    def observation(self, m: Measurements) -> np.ndarray:
        """Scaled, clipped float32 observations ``(B, 27)`` (:data:`OBSERVATION_TABLE`)."""
        raw = np.empty((m.theta.shape[0], len(OBSERVATION_LABELS)))
        np.cos(m.theta, out=raw[:, _COS])
        np.sin(m.theta, out=raw[:, _SIN])
        raw[:, _JOINT_RATE] = m.theta_dot
        raw[:, _DEFLECTION] = m.deflection
        raw[:, _DEFLECTION_RATE] = m.deflection_rate
        raw[:, _OB_ERROR] = m.ob_error
        np.subtract(m.tip, m.rigid_tip, out=raw[:, _TIP_OFFSET])
        raw[:, _TARGET_ERROR] = m.target_offset
        raw[:, _ANGLE_ERROR] = wrap_angle(m.target_theta - m.theta)
        raw *= self._inv_scale
        raw[np.isnan(raw)] = 0.0  # never NaN, even for an absurd state
        np.minimum(np.maximum(raw, self._obs_low, out=raw), self._obs_high, out=raw)
        return raw.astype(np.float32)

    def reward(self, m: Measurements, actions: np.ndarray, terminated: np.ndarray,
               elapsed_steps: np.ndarray) -> tuple[np.ndarray, dict[str, np.ndarray]]:
        """Rewards ``(B,)`` and their terms (each ``(B,)``, summing to the reward).

        ``elapsed_steps (B,)``: steps of the episode so far, this one included. A termination
        pays ``termination_penalty`` plus this step's state cost (the tip, deflection and rate
        terms) for each remaining step of ``max_episode_steps``, as if the arm stayed as it is:
        ending an episode early never costs less than staying in the state it ended in.
        """
        s = self.settings
        scaled = np.empty((m.deflection.shape[0], 2, 6))  # relative deflections, rates
        relative = np.subtract(m.deflection, m.static_deflection, out=scaled[:, 0])
        relative *= self._deflection_inv_scale
        np.multiply(m.deflection_rate, self._rate_inv_scale, out=scaled[:, 1])
        squares = np.einsum("Bki,Bki->Bk", scaled, scaled)
        tip = s.tip_weight * m.tip_error
        deflection = s.deflection_weight * squares[:, 0]
        rate = s.rate_weight * squares[:, 1]
        terminated = np.asarray(terminated, dtype=bool)
        termination = np.zeros(terminated.shape)
        if terminated.any():
            remaining = np.maximum(s.max_episode_steps - np.asarray(elapsed_steps), 0)
            # remaining * cost, 0 where nothing remains (also for an infinite cost)
            left = np.multiply(remaining, tip + deflection + rate, out=np.zeros(terminated.shape),
                               where=remaining > 0)
            termination[terminated] = -(s.termination_penalty + left[terminated])
        terms = {
            "reward_tip": -tip,
            "reward_deflection": -deflection,
            "reward_rate": -rate,
            "reward_control": -s.control_weight * np.einsum("Bi,Bi->B", actions, actions),
            "reward_termination": termination,
        }
        reward = (terms["reward_tip"] + terms["reward_deflection"] + terms["reward_rate"]
                  + terms["reward_control"] + terms["reward_termination"])
        return reward, terms

    def out_of_range(self, m: Measurements) -> np.ndarray:
        """Whether each arm left the model's validity range (deflection, twist, link rate)."""
        beyond = (np.abs(m.deflection) > self._limits).any(axis=1)
        w1 = m.theta_dot[:, 0]
        w2 = w1 + m.theta_dot[:, 1]
        limit = self.settings.max_link_rate
        return beyond | (np.abs(w1) > limit) | (np.abs(w2) > limit)

    def info(self, m: Measurements, terms: Mapping[str, np.ndarray], torques: np.ndarray,
             terminated: np.ndarray, diverged: np.ndarray, out_of_range: np.ndarray,
             time: np.ndarray) -> dict[str, np.ndarray]:
        """The ``info`` entries as arrays over the batch (see the environment's docstring)."""
        s = self.settings
        tip_error = m.tip_error
        success = ((tip_error <= s.success_tolerance) & (m.tip_speed <= s.success_speed)
                   & ~terminated)
        d = m.deflection
        if s.energy_info:
            e = kernel.energies(self.model, m.state)
            energies = {"energy_kinetic": e.kinetic, "energy_elastic": e.elastic,
                        "energy_gravity": e.gravity, "energy_total": e.total}
        else:
            energies = {}
        return {
            **terms,
            "tip_error": tip_error,
            "tip_position": m.tip,
            "tip_velocity": m.tip_velocity,
            "rigid_tip_position": m.rigid_tip,
            "target_position": m.target_tip,
            "target_theta": m.target_theta,
            "ob_length": m.ob,
            "ob_length_rigid": m.ob_rigid,
            "ob_error": m.ob_error,
            "deflection_inplane": d[:, 0:2],
            "deflection_outplane": d[:, 2:4],
            "twist": d[:, 4:6],
            "static_deflection": m.static_deflection,
            **energies,
            "torque": torques,
            "time": time,
            "is_success": success,
            "diverged": diverged,
            "out_of_range": out_of_range,
            "state": m.state.copy(),
        }
