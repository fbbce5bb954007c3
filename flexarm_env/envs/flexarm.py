"""``FlexArm2BT-v0`` and ``FlexArm2B-v0``: a two-link flexible arm as a Gymnasium environment."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.utils import EzPickle

from flexarm_env.envs.core import build_core, keyword_overrides

__all__ = ["FlexArm2BTEnv"]


def unbatch_info(info: Mapping[str, np.ndarray], row: int = 0) -> dict[str, Any]:
    """One arm's ``info``: scalars as Python floats and bools, vectors as new arrays."""
    return {key: value.item(row) if value.ndim == 1 else value[row].copy()
            for key, value in info.items()}


class FlexArm2BTEnv(gym.Env, EzPickle):
    r"""A two-link flexible manipulator with bending and torsion: reach a target, kill vibration.

    ## Description

    Two aluminium links (0.5 m each, the geometry of Table 3 of the paper "Dynamic analysis of
    two-link flexible manipulator using FEM undergoing bending-torsional vibrations") driven by
    torques at two revolute joints about the vertical Z axis, moving in a horizontal plane.
    The links are finite-element Euler-Bernoulli beams (space-frame element: in-plane and
    out-of-plane bending and torsion) reduced to their lowest clamped modes, coupled to the
    joint motion by the full rigid-flexible Lagrangian dynamics
    (:class:`~flexarm_env.dynamics.model.FlexArmModel`). An elbow motor (0.25 kg) sits at joint
    2 and a 50 g payload at the tip. Gravity acts along -Z, out of the plane: link 2's weight
    twists link 1 whenever ``theta2 != 0``, which tilts link 2 and drops the tip B out of the
    plane. Moving fast bends the links (the first in-plane modes are near 2-9 Hz), so a good
    controller moves the tip to the target *and* leaves no vibration behind.

    Joint-rate feedback sampled at 100 Hz meets free-joint modes near 75-80 Hz, above the 50 Hz
    Nyquist rate: a joint PD with a large rate gain (about 0.3 or more on joint 2, per rad/s,
    in action units) destabilises them. Lower gains, filtering or a shorter
    ``control_period`` avoid it.

    ``FlexArm2B-v0`` is the same arm with the plane-frame element (in-plane bending only): the
    out-of-plane and twist observations are then always 0 and the tip never leaves the plane.

    The default arm and settings are ``configs/flexarm2bt_v0.yaml`` (``flexarm2b_v0.yaml`` for
    ``FlexArm2B-v0``), which also documents the physical numbers (masses, mode frequencies,
    damping, static sag, torque sizing).

    ## Action Space

    ``Box(-1.0, 1.0, (2,), float32)``: the joint torques as fractions of the torque limits,
    ``tau_i = a_i * torque_limits[i]`` with ``torque_limits = (1.25, 0.3)`` N m (a 90 degree
    move of joint 1 with the arm stretched out takes about 1 s at full torque). The torque is
    held over the control period (0.01 s). Entries outside [-1, 1] are clipped; an action with a
    NaN or infinite entry or of a shape other than ``(2,)`` raises ``ValueError`` and leaves the
    environment unchanged.

    ## Observation Space

    ``Box(-high, high, (27,), float32)``; each entry is a physical quantity divided by a fixed
    scale (``observation_scales`` in the settings) and clipped to the bounds, which only bind
    beyond the termination limits. Deflections are tip values of each link in its own hub frame
    (in-plane: local y, out-of-plane: local z), twists are rotations of the tip section about
    the link's axis; they are absolute (the quasi-static sag included).

    | Num | Observation                                        | Scale      | Min | Max | Unit  |
    |-----|----------------------------------------------------|------------|-----|-----|-------|
    | 0   | cos(theta1)                                        | 1          | -1  | 1   |       |
    | 1   | sin(theta1)                                        | 1          | -1  | 1   |       |
    | 2   | cos(theta2)                                        | 1          | -1  | 1   |       |
    | 3   | sin(theta2)                                        | 1          | -1  | 1   |       |
    | 4   | joint 1 rate theta1_dot                            | 10         | -10 | 10  | rad/s |
    | 5   | joint 2 rate theta2_dot                            | 10         | -10 | 10  | rad/s |
    | 6   | in-plane tip deflection, link 1                    | 0.02       | -10 | 10  | m     |
    | 7   | in-plane tip deflection, link 2                    | 0.02       | -10 | 10  | m     |
    | 8   | out-of-plane tip deflection, link 1                | 5e-4       | -10 | 10  | m     |
    | 9   | out-of-plane tip deflection, link 2                | 5e-4       | -10 | 10  | m     |
    | 10  | tip twist, link 1                                  | 0.02       | -10 | 10  | rad   |
    | 11  | tip twist, link 2                                  | 0.02       | -10 | 10  | rad   |
    | 12  | rate of 6                                          | 0.5        | -10 | 10  | m/s   |
    | 13  | rate of 7                                          | 0.5        | -10 | 10  | m/s   |
    | 14  | rate of 8                                          | 0.02       | -10 | 10  | m/s   |
    | 15  | rate of 9                                          | 0.02       | -10 | 10  | m/s   |
    | 16  | rate of 10                                         | 1          | -10 | 10  | rad/s |
    | 17  | rate of 11                                         | 1          | -10 | 10  | rad/s |
    | 18  | OB error, abs(OB) - abs(OB_rigid) (paper eq. 16)   | 0.02       | -10 | 10  | m     |
    | 19  | tip B - rigid-arm tip, x                           | 0.02       | -10 | 10  | m     |
    | 20  | tip B - rigid-arm tip, y                           | 0.02       | -10 | 10  | m     |
    | 21  | tip B - rigid-arm tip, z                           | 0.02       | -10 | 10  | m     |
    | 22  | target - tip B, x                                  | 1          | -10 | 10  | m     |
    | 23  | target - tip B, y                                  | 1          | -10 | 10  | m     |
    | 24  | target - tip B, z                                  | 1          | -10 | 10  | m     |
    | 25  | target theta1 - theta1, wrapped to [-pi, pi)       | pi         | -1  | 1   | rad   |
    | 26  | target theta2 - theta2, wrapped to [-pi, pi)       | pi         | -1  | 1   | rad   |

    The rigid-arm tip is where a rigid arm with the same joint angles would put its tip; OB is
    the distance from joint 1 to the tip. The names are in
    :data:`flexarm_env.envs.core.OBSERVATION_LABELS`.

    ## Rewards

    With ``e`` the distance from tip B to the target [m], ``d`` the six tip deflections and
    twists (entries 6-11) *minus their quasi-static values at the current joint angles* (the
    shape the arm rests in under gravity with the joints held, which no torque can remove),
    ``d_dot`` their rates, each divided by its reward scale, and ``a`` the clipped action:

    ``reward = - c - control_weight * |a|^2 - terminated * (termination_penalty + n_left * c)``

    where ``c = tip_weight * e + deflection_weight * |d|^2 + rate_weight * |d_dot|^2`` is the
    state cost, with defaults ``tip_weight = 1``, ``deflection_weight = 0.1``, ``rate_weight =
    0.01``, ``control_weight = 0.01`` and ``termination_penalty = 100``. The reward scales
    (``reward_scales``, :class:`~flexarm_env.envs.settings.RewardScales`) count deflections in
    metres alike in and out of the plane, and follow the task: 2 cm, 0.5 m/s for ``reach`` (the
    bending of a move) and 1 mm, 0.025 m/s for ``suppress`` (the sub-millimetre vibration left
    after the release); twists 0.02 rad, twist rates 1 rad/s for both. The last term is paid
    once, by the step that ends the episode on a physical limit: the penalty plus the state cost
    ``c`` of that step for each of the ``n_left`` steps of ``max_episode_steps`` the episode
    will not take, as if the arm stayed as it ended. Every other term is a cost, so without it
    ending early would pay; with it a termination costs more than staying in the state it ended
    in for the rest of the episode (``docs/results.md`` tells how learned policies exploited
    the earlier, weaker terminations). ``n_left`` counts to the env's own
    ``max_episode_steps`` setting (300, the registered TimeLimit's); ``gym.make(...,
    max_episode_steps=N)`` changes only the TimeLimit wrapper, so give the env the same horizon
    through its config's ``env.max_episode_steps`` (the batched env's ``max_episode_steps`` sets
    both). The five terms are ``info["reward_tip"]``, ``info["reward_deflection"]``,
    ``info["reward_rate"]``, ``info["reward_control"]`` and ``info["reward_termination"]``; they
    sum to the reward.

    ## Starting State

    ``task="reach"`` (default): start and target joint angles are drawn uniformly from
    ``theta1 in [-pi, pi]``, ``theta2 in [-2.5, 2.5]`` rad; the arm starts at rest in its
    quasi-static shape. The target point is tip B of the arm at rest at the target angles.

    ``task="suppress"``: the joint angles are drawn as above and the arm is released at rest
    from a deflected shape: the quasi-static shape plus the static shape under a load at tip B
    (a force and a twisting torque) that moves B in the plane (normal to link 2) and out of the
    plane and twists link 2's tip by amounts drawn uniformly from ``+-(0.01 m, 0.002 m, 0.01
    rad)``. The target is the start configuration: hold the joints and kill the vibration.

    ``reset(options=...)`` takes ``theta_low``, ``theta_high`` (2 values each: the sampling
    ranges), ``start_theta``, ``target_theta`` (``reach`` only; fixed angles instead of drawn
    ones) and ``deflection_amplitude`` (3 values, ``suppress``). Options apply to that reset
    only; other keys raise ``ValueError``.

    ## Episode End

    The episode terminates when the arm leaves the model's range of validity:

    1. an in-plane or out-of-plane tip deflection beyond ``max_deflection = 0.1`` of its link's
       length (5 cm), or a tip twist beyond ``max_twist = 0.3`` rad (small-deformation
       kinematics);
    2. a link angular rate (``theta1_dot`` or ``theta1_dot + theta2_dot``) beyond
       ``max_link_rate = 40`` rad/s, a backstop (the default config's geometric stiffening
       keeps a fast link stiff; the motors do not reach 40 rad/s with the deflections in
       range, ``benchmarks/stiffening.py``);
    3. a non-finite state (the state is then left at the last finite one, ``info["diverged"]``
       is True and the observation stays finite).

    ``info["out_of_range"]`` flags 1 and 2. The episode is truncated by the ``TimeLimit`` of the
    registration after ``max_episode_steps = 300`` steps (3 s).

    ## Arguments

    ```python
    import flexarm_env, gymnasium as gym
    env = gym.make("FlexArm2BT-v0", task="suppress", control_period=0.01, render_mode=None)
    ```

    | Parameter           | Default           | Description                                 |
    |---------------------|-------------------|---------------------------------------------|
    | `config`            | `"flexarm2bt_v0"` | arm and `env:` settings: a shipped name, a  |
    |                     |                   | YAML file, a dict of that layout or an      |
    |                     |                   | `ArmConfig`                                 |
    | `task`              | `"reach"`         | `"reach"` or `"suppress"`                   |
    | `control_period`    | `0.01`            | seconds between actions (float)             |
    | `torque_limits`     | `(1.25, 0.3)`     | N m at actions of +-1 (2 floats)            |
    | `tip_weight`        | `1.0`             | reward weight of the tip error              |
    | `deflection_weight` | `0.1`             | reward weight of the deflection from the    |
    |                     |                   | quasi-static shape                          |
    | `rate_weight`       | `0.01`            | reward weight of the deflection rates       |
    | `control_weight`    | `0.01`            | reward weight of the squared action         |
    | `render_mode`       | `None`            | `"rgb_array"`, `"human"` or None            |
    | `**settings`        |                   | any other :class:`~flexarm_env.envs.settings|
    |                     |                   | .EnvSettings` field (`substeps`,            |
    |                     |                   | `max_twist`, `theta_low`, ...)              |

    Keywords left at None take the config's value; an invalid one raises
    :class:`~flexarm_env.config.ConfigError` (a ``ValueError``) naming it.

    ## Information

    ``info`` holds, besides the reward terms: ``tip_error`` [m], ``tip_position``,
    ``tip_velocity``, ``rigid_tip_position``, ``target_position`` (3,) [m, m/s], ``target_theta``
    (2,) [rad], ``ob_length``, ``ob_length_rigid``, ``ob_error`` [m], ``deflection_inplane``,
    ``deflection_outplane`` (2,) [m] and ``twist`` (2,) [rad] per link, ``static_deflection``
    (6,) (their quasi-static values, in observation order 6-11), ``energy_kinetic``,
    ``energy_elastic``, ``energy_gravity``, ``energy_total`` [J] (left out with
    ``energy_info=False``, which saves a few percent of a single env's step), ``torque`` (2,) [N m]
    (after clipping), ``time`` [s] since the reset,
    ``is_success`` (tip within ``success_tolerance = 0.01`` m of the target and slower than
    ``success_speed = 0.02`` m/s), ``diverged``, ``out_of_range`` and ``state`` (a copy of the
    full model state). ``reset`` returns the same keys without the reward terms.

    For privileged baselines (LQR): ``env.unwrapped.get_state()`` / ``set_state(state)`` (the
    model state ``[q, qd]``, ``q = [theta1, theta2, link-1 modal coordinates, link-2 modal
    coordinates]``, layout in ``env.unwrapped.model.layout``), ``env.unwrapped.target`` (target
    joint angles, settable), ``env.unwrapped.target_position``, ``env.unwrapped.model`` (the
    :class:`~flexarm_env.dynamics.model.FlexArmModel`, e.g. for ``linearize``),
    ``env.unwrapped.torque_limits`` and ``env.unwrapped.dt``.

    ## Version History

    * v0: Initial version.

    ## References

    * Paper: "Dynamic analysis of two-link flexible manipulator using FEM undergoing
      bending-torsional vibrations" (``docs/paper_reproduction.md`` compares the model with
      it).
    * T. R. Kane, R. R. Ryan, A. K. Banerjee, "Dynamics of a cantilever beam attached to a
      moving base", J. Guidance, Control and Dynamics 10(2), 1987 (why a linear floating-frame
      model needs the link-rate limit).
    """

    metadata = {"render_modes": ["human", "rgb_array"], "render_fps": 100}

    def __init__(
        self,
        config: Any = None,
        *,
        task: str | None = None,
        control_period: float | None = None,
        torque_limits: Any = None,
        tip_weight: float | None = None,
        deflection_weight: float | None = None,
        rate_weight: float | None = None,
        control_weight: float | None = None,
        render_mode: str | None = None,
        **settings: Any,
    ):
        EzPickle.__init__(self, config, task=task, control_period=control_period,
                          torque_limits=torque_limits, tip_weight=tip_weight,
                          deflection_weight=deflection_weight, rate_weight=rate_weight,
                          control_weight=control_weight, render_mode=render_mode, **settings)
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be one of {self.metadata['render_modes']} or "
                             f"None, got {render_mode!r}")
        overrides = keyword_overrides(task=task, control_period=control_period,
                                    torque_limits=torque_limits, tip_weight=tip_weight,
                                    deflection_weight=deflection_weight, rate_weight=rate_weight,
                                    control_weight=control_weight, **settings)
        self.core = build_core(config, overrides)
        self.model = self.core.model
        self.settings = self.core.settings
        self.dt = self.core.dt
        self.torque_limits = self.core.torque_limits.copy()
        self.observation_space = self.core.observation_space
        self.action_space = self.core.action_space
        self.render_mode = render_mode
        self.metadata = {**type(self).metadata, "render_fps": round(1.0 / self.dt)}
        self._state: np.ndarray | None = None
        self._target_theta = np.zeros((1, 2))
        self._target_tip = self.core.target_tips(self._target_theta)
        self._steps = 0
        self._renderer = None

    # ------------------------------------------------------------------ gymnasium API
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        parsed = self.core.parse_options(options)
        state, target = self.core.sample(self.np_random, parsed)
        self._state = state[None]
        self._target_theta = target[None]
        self._target_tip = self.core.target_tips(self._target_theta)
        self._steps = 0
        with np.errstate(all="ignore"):
            m = self.core.measure(self._state, self._target_theta, self._target_tip)
            observation = self.core.observation(m)[0]
            info = self._info(m, None, np.zeros((1, 2)), np.zeros(1, bool), np.zeros(1, bool),
                              np.zeros(1, bool))
        if self.render_mode == "human":
            self.render()
        return observation, info

    def step(self, action):
        if self._state is None:
            raise gym.error.ResetNeeded("call reset() before step()")
        core = self.core
        a = core.check_actions(action, (2,))[None]
        with np.errstate(all="ignore"):  # an absurd but finite state (set_state) may overflow
            state, diverged = core.advance(self._state, a)
            self._state = state
            self._steps += 1
            m = core.measure(state, self._target_theta, self._target_tip)
            observation = core.observation(m)[0]
            out_of_range = core.out_of_range(m)
            terminated = out_of_range | diverged
            reward, terms = core.reward(m, a, terminated, np.array([self._steps]))
            info = self._info(m, terms, a * self.torque_limits, terminated, diverged,
                              out_of_range)
        if self.render_mode == "human":
            self.render()
        return observation, float(reward[0]), bool(terminated[0]), False, info

    def _info(self, m, terms, torques, terminated, diverged, out_of_range) -> dict[str, Any]:
        """This arm's ``info`` (call inside ``np.errstate(all="ignore")``)."""
        info = self.core.info(m, terms or {}, torques, terminated, diverged, out_of_range,
                               np.array([self._steps * self.dt]))
        return unbatch_info(info)

    def render(self):
        if self.render_mode is None:
            gym.logger.warn(
                "You are calling render method without specifying any render mode. "
                "You can specify the render_mode at initialization, "
                f'e.g. gym.make("{self.spec.id if self.spec else "FlexArm2BT-v0"}", '
                'render_mode="rgb_array")')
            return None
        if self._state is None:
            raise gym.error.ResetNeeded("call reset() before render()")
        if self._renderer is None:
            from flexarm_env.envs.render import ArmRenderer

            self._renderer = ArmRenderer(self.model, human=self.render_mode == "human",
                                         fps=self.metadata["render_fps"])
        frame = self._renderer.draw(self._state[0], self._target_tip[0],
                                     self._steps * self.dt)
        return frame if self.render_mode == "rgb_array" else None

    def close(self):
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None

    # ------------------------------------------------------------------ privileged access
    def get_state(self) -> np.ndarray:
        """A copy of the full model state ``[q, qd]`` (``model.nx`` entries)."""
        if self._state is None:
            raise gym.error.ResetNeeded("call reset() before get_state()")
        return self._state[0].copy()

    def set_state(self, state: Any) -> None:
        """Set the full model state ``[q, qd]`` (copied); the target and time are kept.

        Raises
        ------
        ValueError
            For a wrong shape or a non-finite entry.
        """
        x = np.array(state, dtype=float)
        if x.shape != (self.model.nx,):
            raise ValueError(f"state must have shape ({self.model.nx},), got shape {x.shape}")
        if not np.all(np.isfinite(x)):
            raise ValueError("state must be finite")
        self._state = x[None]

    @property
    def target(self) -> np.ndarray:
        """Target joint angles [rad] (a copy); assigning sets the target and its point."""
        return self._target_theta[0].copy()

    @target.setter
    def target(self, theta: Any) -> None:
        t = np.array(theta, dtype=float)
        if t.shape != (2,) or not np.all(np.isfinite(t)):
            raise ValueError(f"target must be 2 finite joint angles, got {theta!r}")
        self._target_theta = t[None]
        self._target_tip = self.core.target_tips(self._target_theta)

    @property
    def target_position(self) -> np.ndarray:
        """The target point [m]: tip B of the arm at rest at the target angles (a copy)."""
        return self._target_tip[0].copy()

    # ------------------------------------------------------------------ pickling
    def __getstate__(self) -> dict[str, Any]:
        state = EzPickle.__getstate__(self)
        state["_dynamic"] = {
            "state": None if self._state is None else self._state.copy(),
            "target_theta": self._target_theta.copy(),
            "target_tip": self._target_tip.copy(),
            "steps": self._steps,
            "np_random": self._np_random,
            "np_random_seed": self._np_random_seed,
        }
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        dynamic = state.pop("_dynamic", None)
        EzPickle.__setstate__(self, state)
        if dynamic is not None:
            self._state = dynamic["state"]
            self._target_theta = dynamic["target_theta"]
            self._target_tip = dynamic["target_tip"]
            self._steps = dynamic["steps"]
            self._np_random = dynamic["np_random"]
            self._np_random_seed = dynamic["np_random_seed"]
