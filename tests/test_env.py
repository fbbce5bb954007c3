"""The single FlexArm environment: registration, Gymnasium and SB3 conventions, determinism,
pickling, bad input, reset options, reward terms, the documented defaults, the default arm."""

from __future__ import annotations

import ast
import dataclasses
import pickle
import re
import types
import warnings

import gymnasium as gym
import numpy as np
import pytest
import yaml

import flexarm_env
from flexarm_env.config import ConfigError
from flexarm_env.dynamics.kinematics import tip_deflections, tip_position
from flexarm_env.envs.core import OBSERVATION_LABELS
from flexarm_env.envs.flexarm import FlexArm2BTEnv
from flexarm_env.envs.physics import default_torque_limits
from flexarm_env.envs.settings import (
    TASK_REWARD_SCALES,
    EnvSettings,
    RewardScales,
    load_env_config,
)

IDS = ("FlexArm2BT-v0", "FlexArm2B-v0")


def rollout(env, seed, actions, options=None):
    """Observations, rewards, flags and states of a seeded episode under fixed actions."""
    obs, info = env.reset(seed=seed, options=options)
    out = {"obs": [obs], "reward": [], "terminated": [], "state": [info["state"]]}
    for action in actions:
        obs, reward, terminated, truncated, info = env.step(action)
        out["obs"].append(obs)
        out["reward"].append(reward)
        out["terminated"].append(terminated)
        out["state"].append(info["state"])
    return {key: np.array(value) for key, value in out.items()}


@pytest.fixture(scope="module")
def actions():
    return np.random.default_rng(3).uniform(-1, 1, size=(12, 2)).astype(np.float32)


# ---------------------------------------------------------------------------- registration
def test_ids_are_registered_with_time_limit_and_vector_entry_point():
    for env_id in IDS:
        spec = gym.spec(env_id)
        assert spec.max_episode_steps == flexarm_env.MAX_EPISODE_STEPS == 300
        assert spec.vector_entry_point == "flexarm_env.envs.vector:FlexArm2BTVectorEnv"
        _, settings = load_env_config(spec.kwargs["config"])
        assert settings.max_episode_steps == spec.max_episode_steps


def test_make_forms():
    env = gym.make("flexarm_env:FlexArm2BT-v0")
    assert isinstance(env.unwrapped, FlexArm2BTEnv)
    assert env.spec.max_episode_steps == 300
    env.close()
    envs = gym.make_vec("FlexArm2B-v0", num_envs=2, vectorization_mode="vector_entry_point")
    assert type(envs).__name__ == "FlexArm2BTVectorEnv"
    assert envs.unwrapped.model.element == "plane"
    envs.close()


def test_truncation_by_time_limit_only():
    env = gym.make("FlexArm2BT-v0", max_episode_steps=3)
    env.reset(seed=0)
    flags = [env.step(np.zeros(2, np.float32))[2:4] for _ in range(3)]
    assert flags == [(False, False), (False, False), (False, True)]


# ---------------------------------------------------------------------------- checkers
@pytest.mark.parametrize("env_id", IDS)
def test_gymnasium_and_sb3_check_env(env_id):
    from gymnasium.utils.env_checker import check_env
    from stable_baselines3.common.env_checker import check_env as sb3_check_env

    env = gym.make(env_id, render_mode="rgb_array")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(env.unwrapped, skip_render_check=False)
        sb3_check_env(env.unwrapped, warn=True)
    env.close()


# ---------------------------------------------------------------------------- determinism
def test_seeded_determinism(actions):
    a = rollout(gym.make("FlexArm2BT-v0"), 7, actions)
    b = rollout(gym.make("FlexArm2BT-v0"), 7, actions)
    for key in a:
        np.testing.assert_array_equal(a[key], b[key])
    c = rollout(gym.make("FlexArm2BT-v0"), 8, actions)
    assert not np.array_equal(a["obs"][0], c["obs"][0])


def test_pickle_round_trip_mid_episode(actions):
    env = gym.make("FlexArm2BT-v0")
    env.reset(seed=11)
    for action in actions[:5]:
        env.step(action)
    clone = pickle.loads(pickle.dumps(env))
    for action in actions[5:]:
        first, second = env.step(action), clone.step(action)
        np.testing.assert_array_equal(first[0], second[0])
        assert first[1] == second[1]
        np.testing.assert_array_equal(first[4]["state"], second[4]["state"])
    # the generator travels too: the next unseeded reset draws the same episode
    np.testing.assert_array_equal(env.reset()[0], clone.reset()[0])


# ---------------------------------------------------------------------------- bad input
@pytest.mark.parametrize("bad, words", [
    (np.zeros(3), "shape (2,)"),
    (np.zeros((1, 2)), "shape (2,)"),
    (np.array([np.nan, 0.0]), "NaN"),
    (np.array([0.0, np.inf]), "infinite"),
    ("left", "array of numbers"),
])
def test_bad_actions_raise_and_change_nothing(bad, words, actions):
    env = gym.make("FlexArm2BT-v0")
    reference = gym.make("FlexArm2BT-v0")
    env.reset(seed=2)
    reference.reset(seed=2)
    env.step(actions[0])
    reference.step(actions[0])
    before = env.unwrapped.get_state()
    with pytest.raises(ValueError, match=re.escape(words)):
        env.step(bad)
    np.testing.assert_array_equal(env.unwrapped.get_state(), before)
    first, second = env.step(actions[1]), reference.step(actions[1])
    np.testing.assert_array_equal(first[0], second[0])
    assert first[1] == second[1]


def test_out_of_range_actions_are_clipped():
    env, other = FlexArm2BTEnv(), FlexArm2BTEnv()
    env.reset(seed=0)
    other.reset(seed=0)
    high = env.step(np.array([5.0, -3.0]))
    unit = other.step(np.array([1.0, -1.0]))
    np.testing.assert_array_equal(high[0], unit[0])
    assert high[1] == unit[1]
    np.testing.assert_array_equal(high[4]["torque"], env.torque_limits * [1.0, -1.0])


def test_invalid_settings_name_the_key():
    with pytest.raises(ConfigError, match=r"tip_weight must be >= 0, got -1"):
        FlexArm2BTEnv(tip_weight=-1.0)
    with pytest.raises(ConfigError, match=r"task must be one of 'reach', 'suppress'"):
        FlexArm2BTEnv(task="juggle")
    with pytest.raises(ConfigError, match=r"speed_of_light is not a valid key"):
        FlexArm2BTEnv(speed_of_light=3e8)
    with pytest.raises(ConfigError, match=r"theta_low\[1\] must be < theta_high\[1\]"):
        FlexArm2BTEnv(theta_low=(-1.0, 1.0), theta_high=(1.0, 0.5))
    with pytest.raises(ValueError, match="render_mode"):
        FlexArm2BTEnv(render_mode="ascii")


def test_invalid_yaml_env_section_names_file_and_key(env_yaml, tmp_path):
    data = env_yaml()
    data["env"]["max_twist"] = 0.0
    path = tmp_path / "arm.yaml"
    path.write_text(yaml.safe_dump(data))
    with pytest.raises(ConfigError, match=r"arm\.yaml: env\.max_twist must be > 0, got 0\.0"):
        FlexArm2BTEnv(config=str(path))
    data["links"][0]["length"] = -0.5
    del data["env"]
    path.write_text(yaml.safe_dump(data))
    with pytest.raises(ConfigError, match=r"links\[0\]\.length must be > 0"):
        FlexArm2BTEnv(config=str(path))
    with pytest.raises(FileNotFoundError, match="no shipped configuration named 'nope'"):
        FlexArm2BTEnv(config="nope")


def test_keyword_and_dict_config_overrides(env_yaml):
    data = env_yaml()
    data["env"]["task"] = "suppress"
    env = FlexArm2BTEnv(config=data, control_period=0.02, torque_limits=[2.0, 0.5],
                        rate_weight=0.5)
    assert env.settings.task == "suppress"
    assert env.dt == 0.02 and env.metadata["render_fps"] == 50
    np.testing.assert_array_equal(env.torque_limits, [2.0, 0.5])
    assert env.settings.rate_weight == 0.5
    assert env.core.stepper.dt == 0.02


# ---------------------------------------------------------------------------- reset options
def test_reset_options():
    env = FlexArm2BTEnv()
    _, info = env.reset(seed=0, options={"start_theta": [0.3, -0.4], "target_theta": [1, 2]})
    np.testing.assert_allclose(env.get_state()[:2], [0.3, -0.4])
    np.testing.assert_allclose(env.target, [1.0, 2.0])
    np.testing.assert_allclose(info["target_theta"], [1.0, 2.0])
    for _ in range(5):
        env.reset(options={"theta_low": [0.1, 0.2], "theta_high": [0.2, 0.3]})
        assert 0.1 <= env.get_state()[0] <= 0.2 and 0.2 <= env.get_state()[1] <= 0.3
        assert 0.1 <= env.target[0] <= 0.2 and 0.2 <= env.target[1] <= 0.3
    env.reset()  # options apply to one reset only
    assert not (0.1 <= env.target[0] <= 0.2 and 0.2 <= env.target[1] <= 0.3)
    with pytest.raises(ValueError, match="unknown reset option.*'speed'"):
        env.reset(options={"speed": 1})
    with pytest.raises(ValueError, match="'start_theta' must have shape"):
        env.reset(options={"start_theta": [1, 2, 3]})
    with pytest.raises(ValueError, match="theta_low < theta_high"):
        env.reset(options={"theta_low": [1, 1], "theta_high": [0, 2]})
    suppress = FlexArm2BTEnv(task="suppress")
    with pytest.raises(ValueError, match="'target_theta' does not apply"):
        suppress.reset(options={"target_theta": [0, 0]})
    suppress.reset(seed=1, options={"start_theta": [0.5, 1.0],
                                    "deflection_amplitude": [0.0, 0.0, 0.0]})
    np.testing.assert_allclose(suppress.target, [0.5, 1.0])
    q = suppress.get_state()[: suppress.model.nq]
    np.testing.assert_allclose(q, suppress.core.static.coordinates(np.array([[0.5, 1.0]]))[0])


def test_suppress_start_is_released_from_a_tip_load_shape():
    env = FlexArm2BTEnv(task="suppress")
    amplitude = np.array(env.settings.deflection_amplitude)
    for seed in range(4):
        _, info = env.reset(seed=seed)
        theta = env.get_state()[:2]
        rest = env.core.static.coordinates(theta[None])
        moved = info["tip_position"] - tip_position(env.model, rest)[0]
        normal = np.array([-np.sin(theta.sum()), np.cos(theta.sum()), 0.0])
        drawn = np.array([moved @ normal, moved[2],
                          info["twist"][1] - info["static_deflection"][5]])
        # the drawn amounts (exact to second order in the deformation)
        assert np.all(np.abs(drawn) <= amplitude * 1.02 + 1e-9)
        assert np.abs(drawn / amplitude).max() > 0.05
        np.testing.assert_array_equal(env.get_state()[env.model.nq:], 0.0)
    q = rest[0]
    d = np.array([0.004, -0.001, 0.003])
    shape = env.core.release_shape(q, d)
    np.testing.assert_allclose(env.core.release_shape(q, 2 * d), 2 * shape)
    np.testing.assert_array_equal(env.core.release_shape(q, np.zeros(3)), 0.0)


# ---------------------------------------------------------------------------- obs, reward, info
def test_observation_is_finite_float32_in_bounds(actions):
    env = gym.make("FlexArm2BT-v0")
    data = rollout(env, 5, actions)
    space = env.observation_space
    assert data["obs"].dtype == np.float32 and data["obs"].shape[1] == len(OBSERVATION_LABELS)
    assert np.all(np.isfinite(space.low)) and np.all(np.isfinite(space.high))
    assert all(space.contains(o) for o in data["obs"])


@pytest.mark.parametrize("config, expected", [
    (None, {"outplane_2", "outplane_2_rate"}),
    ("flexarm2bt_v0_fine", set()),
    ("flexarm2b_v0", {f"{q}_{i}{r}" for q in ("outplane", "twist") for i in (1, 2)
                      for r in ("", "_rate")}),
])
def test_unmodelled_observations_are_the_entries_the_basis_holds_at_zero(config, expected,
                                                                         actions):
    """The env's arm (link 2 keeps no out-of-plane mode), the fine plant (it keeps them all),
    the bending-only 2B arm (no out-of-plane or torsion coordinate): the flagged entries are
    exactly 0 along a driven episode from a released start, and every other deflection entry
    moves."""
    env = gym.make("FlexArm2BT-v0", task="suppress",
                   **({} if config is None else {"config": config}))
    mask = env.unwrapped.core.unmodelled_observations
    assert {OBSERVATION_LABELS[i] for i in np.nonzero(mask)[0]} == expected
    obs = rollout(env, 5, actions[:4])["obs"]
    assert np.all(obs[:, mask] == 0.0)
    tip = np.array([name.startswith(("inplane", "outplane", "twist"))
                    for name in OBSERVATION_LABELS])
    assert np.all(np.ptp(obs[:, tip & ~mask], axis=0) > 0.0)


def test_reward_terms_sum_to_reward_and_follow_the_weights(actions):
    base = FlexArm2BTEnv()
    heavy = FlexArm2BTEnv(tip_weight=2.0, deflection_weight=0.0, rate_weight=0.03,
                          control_weight=0.0)
    base.reset(seed=9)
    heavy.reset(seed=9)
    keys = ("reward_tip", "reward_deflection", "reward_rate", "reward_control",
            "reward_termination")
    for action in actions[:6]:
        _, r1, _, _, i1 = base.step(action)
        _, r2, _, _, i2 = heavy.step(action)
        assert r1 == pytest.approx(sum(i1[k] for k in keys), rel=1e-12, abs=1e-15)
        assert r2 == pytest.approx(sum(i2[k] for k in keys), rel=1e-12, abs=1e-15)
        assert all(i1[k] <= 0 for k in keys)
        assert i2["reward_tip"] == pytest.approx(2.0 * i1["reward_tip"], rel=1e-12)
        assert i2["reward_rate"] == pytest.approx(3.0 * i1["reward_rate"], rel=1e-12)
        assert i2["reward_deflection"] == 0.0 and i2["reward_control"] == 0.0
        assert i1["reward_control"] == pytest.approx(
            -0.01 * np.sum(np.clip(action, -1, 1).astype(float) ** 2), rel=1e-12)
        assert i1["reward_tip"] == pytest.approx(-i1["tip_error"], rel=1e-12)


def _elastic_terms(env, deflection, rate):
    """``reward_deflection`` and ``reward_rate`` of `env` for dynamic deflections and rates."""
    m = types.SimpleNamespace(deflection=np.atleast_2d(deflection),
                              static_deflection=np.zeros((1, 6)),
                              deflection_rate=np.atleast_2d(rate), tip_error=np.zeros(1))
    _, terms = env.core.reward(m, np.zeros((1, 2)), np.zeros(1, dtype=bool), np.ones(1))
    return terms["reward_deflection"][0], terms["reward_rate"][0]


@pytest.mark.parametrize("task", ["reach", "suppress"])
def test_reward_counts_bending_in_metres_alike_in_and_out_of_plane(task):
    """The reward's bending scale is one length for both planes (the observation scales differ
    40-fold), and its value is the task's: 2 cm for reach, 1 mm for suppress."""
    env = FlexArm2BTEnv(task=task)
    scales = TASK_REWARD_SCALES[task]
    assert env.core.reward_scales == scales
    w, wr = env.settings.deflection_weight, env.settings.rate_weight
    for i in range(4):  # in-plane link 1, 2; out-of-plane link 1, 2
        unit = np.zeros(6)
        unit[i] = 1e-3
        d, r = _elastic_terms(env, unit, 2 * unit)
        assert d == pytest.approx(-w * (1e-3 / scales.deflection) ** 2, rel=1e-12)
        assert r == pytest.approx(-wr * (2e-3 / scales.deflection_rate) ** 2, rel=1e-12)
    for i in (4, 5):  # twists
        unit = np.zeros(6)
        unit[i] = 0.01
        d, r = _elastic_terms(env, unit, 3 * unit)
        assert d == pytest.approx(-w * (0.01 / scales.twist) ** 2, rel=1e-12)
        assert r == pytest.approx(-wr * (0.03 / scales.twist_rate) ** 2, rel=1e-12)


def test_reward_scales_override_entry_by_entry_over_the_task_defaults(env_yaml):
    env = FlexArm2BTEnv(task="suppress", reward_scales={"deflection": 5e-3})
    assert env.core.reward_scales == dataclasses.replace(TASK_REWARD_SCALES["suppress"],
                                                         deflection=5e-3)
    assert env.settings.reward_scales == RewardScales(deflection=5e-3)
    # Unset entries follow the task, also when a config's scales meet a task given later.
    reach = FlexArm2BTEnv(config={**env_yaml(),
                                  "env": {"reward_scales": {"twist": 0.05}}}, task="suppress")
    assert reach.core.reward_scales == dataclasses.replace(TASK_REWARD_SCALES["suppress"],
                                                           twist=0.05)
    with pytest.raises(ConfigError, match=r"reward_scales\.deflection must be > 0"):
        FlexArm2BTEnv(reward_scales={"deflection": -1.0})
    with pytest.raises(ConfigError, match="rate"):
        FlexArm2BTEnv(reward_scales={"rate": 1.0})


def test_at_rest_on_the_target_nothing_is_punished_and_success():
    """The quasi-static sag (6 mm at theta2 = 90 deg) is neither tip error nor deflection."""
    env = FlexArm2BTEnv()
    env.reset(seed=0, options={"start_theta": [0.2, 1.5708], "target_theta": [0.2, 1.5708]})
    _, reward, terminated, _, info = env.step(np.zeros(2))
    assert info["tip_position"][2] < -0.005  # really sagging
    assert info["tip_error"] < 1e-7
    assert abs(info["reward_deflection"]) < 1e-7 and abs(info["reward_rate"]) < 1e-7
    assert reward > -1e-6 and info["is_success"] and not terminated


def test_info_has_the_documented_keys_and_copies():
    env = FlexArm2BTEnv()
    _, reset_info = env.reset(seed=1)
    _, _, _, _, info = env.step(np.zeros(2))
    documented = set(re.findall(r"``(\w+)``", FlexArm2BTEnv.__doc__.split("## Information")[1]
                                .split("For privileged")[0]))
    documented -= {"info", "reset"}
    rewards = {"reward_tip", "reward_deflection", "reward_rate", "reward_control",
               "reward_termination"}
    assert set(info) == documented | rewards
    assert set(reset_info) == documented
    info["state"][:] = 123.0
    info["target_theta"][:] = 5.0
    assert not np.any(env.get_state() == 123.0) and not np.any(env.target == 5.0)
    assert isinstance(info["is_success"], bool) and isinstance(info["tip_error"], float)
    assert info["energy_total"] == pytest.approx(
        info["energy_kinetic"] + info["energy_elastic"] + info["energy_gravity"])
    lean = FlexArm2BTEnv(energy_info=False)
    lean.reset(seed=1)
    assert not any(key.startswith("energy") for key in lean.step(np.zeros(2))[4])


def test_privileged_state_and_target_api():
    env = FlexArm2BTEnv()
    env.reset(seed=3)
    state = env.get_state()
    assert state.shape == (env.model.nx,)
    state[0] = 0.5
    env.set_state(state)
    assert env.get_state()[0] == 0.5
    with pytest.raises(ValueError, match="shape"):
        env.set_state(state[:-1])
    env.target = [0.4, -0.3]
    q = env.core.static.coordinates(np.array([[0.4, -0.3]]))
    np.testing.assert_allclose(env.target_position, tip_position(env.model, q)[0])
    _, _, _, _, info = env.step(np.zeros(2))
    np.testing.assert_allclose(info["target_position"], env.target_position)
    with pytest.raises(ValueError, match="target"):
        env.target = [np.nan, 0.0]


def test_render_rgb_array_and_warnings():
    env = FlexArm2BTEnv(render_mode="rgb_array")
    with pytest.raises(gym.error.ResetNeeded):
        env.render()
    env.reset(seed=0, options={"start_theta": [0.0, 1.5]})
    frame = env.render()
    assert frame.shape == (400, 800, 3) and frame.dtype == np.uint8
    assert len(np.unique(frame.reshape(-1, 3), axis=0)) > 10
    env.close()
    with pytest.warns(UserWarning, match="render_mode"):
        quiet = FlexArm2BTEnv()
        quiet.reset(seed=0)
        assert quiet.render() is None


def test_render_human_draws_every_reset_and_step_into_a_window_paced_at_render_fps(
        monkeypatch):
    import matplotlib
    import matplotlib.pyplot as plt

    if matplotlib.get_backend().lower() != "agg":
        pytest.skip("needs the Agg backend (no window)")
    pauses = []
    monkeypatch.setattr(plt, "pause", pauses.append)
    env = FlexArm2BTEnv(render_mode="human")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)  # "FigureCanvasAgg is non-interactive"
        env.reset(seed=0, options={"start_theta": [0.0, 1.5]})
        env.step(np.zeros(2))
        assert env.render() is None  # human mode draws, returns nothing
    figure = env._renderer.figure
    assert plt.fignum_exists(figure.number)  # a pyplot window, not an off-screen canvas
    frame = np.asarray(figure.canvas.buffer_rgba())[..., :3]
    assert len(np.unique(frame.reshape(-1, 3), axis=0)) > 10  # the arm was drawn
    assert pauses == [1.0 / env.metadata["render_fps"]] * 3  # reset, step and render
    env.close()
    assert not plt.fignum_exists(figure.number)


# ---------------------------------------------------------------------------- documentation
def _doc_table(section: str) -> list[list[str]]:
    text = FlexArm2BTEnv.__doc__.split(f"## {section}")[1].split("## ")[0]
    rows = [line.strip().strip("|").split("|") for line in text.splitlines()
            if line.strip().startswith("|") and "---" not in line]
    return [[cell.strip() for cell in row] for row in rows[1:]]


def test_documented_defaults_match_the_constructor():
    env = FlexArm2BTEnv()
    settings = env.settings
    documented = {}
    for name, default, *_ in _doc_table("Arguments"):
        if name.startswith("`") and default:
            documented[name.strip("`")] = ast.literal_eval(default.strip("`"))
    assert documented.pop("config") == gym.spec("FlexArm2BT-v0").kwargs["config"]
    assert documented.pop("render_mode") is None and env.render_mode is None
    for name, value in documented.items():
        assert np.allclose(getattr(settings, name), value) if not isinstance(value, str) else (
            getattr(settings, name) == value), name
    doc = " ".join(FlexArm2BTEnv.__doc__.split())
    for name in ("tip_weight", "deflection_weight", "rate_weight", "control_weight",
                 "termination_penalty", "max_deflection", "max_twist", "max_link_rate",
                 "success_tolerance", "success_speed", "max_episode_steps"):
        assert f"{name} = {getattr(settings, name):g}" in doc, name
    assert f"torque_limits = {tuple(settings.torque_limits)}" in doc
    assert f"({env.dt:g} s)" in doc
    low, high = settings.theta_low, settings.theta_high
    assert low[0] == -np.pi and high[0] == np.pi and "theta1 in [-pi, pi]" in doc
    assert f"theta2 in [{low[1]:g}, {high[1]:g}]" in doc
    amp = re.search(r"\+-\(([\d.e-]+) m, ([\d.e-]+) m, ([\d.e-]+) rad\)", doc).groups()
    np.testing.assert_allclose([float(a) for a in amp], settings.deflection_amplitude)


def test_documented_observation_table_matches_the_space():
    env = FlexArm2BTEnv()
    rows = _doc_table("Observation Space")
    assert [int(row[0]) for row in rows] == list(range(len(OBSERVATION_LABELS)))
    scales = [np.pi if row[2] == "pi" else float(row[2]) for row in rows]
    np.testing.assert_allclose(scales, env.core.observation_scale)
    np.testing.assert_allclose([float(row[3]) for row in rows], env.observation_space.low)
    np.testing.assert_allclose([float(row[4]) for row in rows], env.observation_space.high)


def test_the_shipped_env_configs_restate_no_setting(env_yaml):
    """Each env default lives in EnvSettings alone: the shipped arms' ``env:`` sections are
    empty, so a default changed there cannot drift from a copy in the YAML."""
    for env_id in ("FlexArm2BT-v0", "FlexArm2B-v0"):
        assert dict(env_yaml(env_id)["env"] or {}) == {}, env_id


def test_bending_only_config_is_the_same_arm(env_yaml):
    both = env_yaml()
    plane = env_yaml("FlexArm2B-v0")
    for data in (both, plane):
        for key in ("name", "description", "discretization"):
            data.pop(key)
    assert both == plane


# ---------------------------------------------------------------------------- the default arm
def test_default_arm_numbers():
    """The figures ``configs/flexarm2bt_v0.yaml`` states."""
    env = FlexArm2BTEnv()
    arm, model = env.core.arm, env.model
    assert [round(link.mass, 3) for link in arm.links] == [0.216, 0.105]
    assert arm.hubs[1].mass == 0.25 and arm.payload.mass == 0.05
    freqs = [np.round(f, 1).tolist() for f in model.mode_frequencies_hz]
    assert freqs == [[3.0, 19.4, 30.9, 111.3], [2.9, 23.8, 72.5, 82.4]]
    A, _ = model.linearize(np.zeros(model.nx), np.zeros(2), locked_joints=True)
    eig = np.linalg.eigvals(A)
    eig = eig[eig.imag > 0]
    eig = eig[np.argsort(np.abs(eig))]
    np.testing.assert_allclose(np.abs(eig) / (2 * np.pi),
                               [2.2, 6.14, 24.28, 30.91, 37.3, 74.32, 75.15, 140.12], atol=0.06)
    np.testing.assert_allclose(-100 * eig.real / np.abs(eig),  # damping ratios [%]
                               [1.78, 4.19, 0.95, 0.6, 2.99, 1.63, 1.52, 2.71], atol=0.06)
    assert env.core.stepper.substeps == 4 and env.core.stepper.scheme.name == "rk8"
    assert env.core.omega_max / (2 * np.pi) == pytest.approx(140.1, abs=0.5)
    sizing = default_torque_limits(model)
    np.testing.assert_allclose(sizing, [1.25, 0.307], atol=0.005)
    np.testing.assert_allclose(env.torque_limits, [1.25, 0.3])
    # static sag at theta2 = 90 deg: small deformation, far inside the termination limits
    q = model.static_equilibrium(np.array([0.0, np.pi / 2]))
    d = tip_deflections(model, q)
    assert abs(d.twist[0]) == pytest.approx(0.012, abs=5e-4)
    assert tip_position(model, q)[2] == pytest.approx(-0.0062, abs=2e-4)
    assert abs(d.twist[0]) < 0.05 * env.settings.max_twist
    assert max(abs(d.outplane[0]), abs(d.inplane[1])) < 1e-3 * arm.links[0].length


def test_quasi_static_table_matches_newton():
    env = FlexArm2BTEnv()
    theta = np.column_stack([np.zeros(7), np.random.default_rng(0).uniform(-np.pi, np.pi, 7)])
    exact = env.model.static_equilibrium(theta)
    table = env.core.static.coordinates(theta)
    np.testing.assert_allclose(table, exact, atol=2e-8)
    shifted = env.core.static.coordinates(theta + [1.0, 2 * np.pi])  # gravity along z:
    np.testing.assert_allclose(shifted[:, 2:], table[:, 2:], atol=1e-12)  # theta2 only


def test_in_plane_gravity_superposition_is_first_order_exact():
    """A vertical arm (gravity in the plane): the tabulated shape depends on theta1 too and is
    superposed linearly, so its error is second order in the sag."""
    from flexarm_env.dynamics.model import FlexArmModel
    from flexarm_env.envs.physics import QuasiStaticShape

    arm, _ = load_env_config()
    theta = np.array([[0.3, 0.8], [-1.2, -2.0], [2.5, 0.1]])
    errors = []
    for g in (9.81, 0.981):
        model = FlexArmModel(arm.replace(gravity=(0.0, -g, -0.5 * g)))
        exact = model.static_equilibrium(theta)[:, 2:]
        table = QuasiStaticShape(model, points=73).elastic(theta)
        errors.append(np.abs(table - exact).max() / np.abs(exact).max())
    assert errors[0] < 0.1
    assert errors[1] < errors[0] / 5


def test_settings_dataclass_round_trip():
    s = EnvSettings(task="suppress")
    assert dataclasses.replace(s, tip_weight=2.0).tip_weight == 2.0
    assert s.as_dict()["observation_scales"]["inplane"] == 0.02


def test_integrator_setting_selects_the_stepper_and_names_what_is_missing():
    """``integrator`` picks the fixed-step method; ``ros34pw2`` needs its ``substeps``
    (L-stable, so no stability bound sizes them); an unknown name is refused by name. The
    batched env steps its arms as single envs do, bit for bit, on that method too."""
    with pytest.raises(ConfigError, match="substeps.*must be given for the ros34pw2"):
        FlexArm2BTEnv(integrator="ros34pw2")
    with pytest.raises(ValueError, match="integrator"):
        FlexArm2BTEnv(integrator="euler")
    assert FlexArm2BTEnv(integrator="rk4").core.stepper.scheme.name == "rk4"
    env = FlexArm2BTEnv(integrator="ros34pw2", substeps=6, task="suppress")
    assert (env.core.stepper.scheme.name, env.core.stepper.substeps) == ("ros34pw2", 6)
    venv = gym.make_vec("FlexArm2BT-v0", num_envs=3, vectorization_mode="vector_entry_point",
                        integrator="ros34pw2", substeps=6, task="suppress")
    venv.reset(seed=11)
    rng = np.random.default_rng(0)
    actions = rng.uniform(-1.0, 1.0, (5, 3, 2)).astype(np.float32)
    for a in actions:
        _, _, _, _, info = venv.step(a)
    for i in range(3):
        env.reset(seed=11 + i)
        for a in actions:
            env.step(a[i])
        np.testing.assert_array_equal(env.get_state(), info["state"][i])
