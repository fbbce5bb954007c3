"""Residual RL on LQR (agents/residual.py): with a zero residual the wrapped env is the LQR
closed loop, step for step, on the single env and on the batched env's SB3 adapter; a
residual is added to the saturated LQR action and the sum saturated again; with a fade radius
it is scaled by min(1, (|theta - theta*| / fade)^2) first."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import flexarm_env  # noqa: F401 - registers the ids
from agents.controller_config import load_controller_config
from agents.lqr import FullStateLQR
from agents.residual import ResidualLQR, combine, residual_gain

STEPS = 60
#: The base controller a residual must add to: the evaluated ``lqr`` baseline.
BASELINE = load_controller_config("FlexArm2BT-v0")


def single_episode(env, act, seed):
    obs, _ = env.reset(seed=seed)
    rows = [obs]
    rewards = []
    for _ in range(STEPS):
        obs, reward, terminated, truncated, _ = env.step(act(obs))
        rows.append(obs)
        rewards.append(reward)
        if terminated or truncated:
            break
    return np.array(rows), np.array(rewards)


@pytest.mark.parametrize("task", ["reach", "suppress"])
def test_zero_residual_reproduces_the_lqr_episode_exactly(task):
    plain = gym.make("FlexArm2BT-v0", task=task, max_episode_steps=STEPS)
    lqr = FullStateLQR.from_env(plain, BASELINE)
    expected = single_episode(plain, lambda obs: lqr.predict(obs)[0], seed=11)
    wrapped = ResidualLQR(gym.make("FlexArm2BT-v0", task=task, max_episode_steps=STEPS))
    got = single_episode(wrapped, lambda obs: np.zeros(2, dtype=np.float32), seed=11)
    assert len(got[1]) == len(expected[1]) == STEPS
    np.testing.assert_array_equal(got[0], expected[0])
    np.testing.assert_array_equal(got[1], expected[1])


def test_a_residual_is_added_to_the_lqr_action_and_saturated():
    residual = np.array([0.6, -4.0], dtype=np.float32)
    plain = gym.make("FlexArm2BT-v0", task="suppress", max_episode_steps=STEPS)
    lqr = FullStateLQR.from_env(plain, BASELINE)
    raw = []

    def act(obs):
        raw.append(lqr.predict(obs)[0] + 0.5 * residual)
        return np.clip(raw[-1], -1, 1)

    expected = single_episode(plain, act, seed=3)
    wrapped = ResidualLQR(gym.make("FlexArm2BT-v0", task="suppress", max_episode_steps=STEPS),
                          scale=0.5)
    got = single_episode(wrapped, lambda obs: residual, seed=3)
    np.testing.assert_array_equal(got[0], expected[0])
    raw = np.array(raw)
    assert np.ptp(raw[:, 0]) > 0  # the LQR part moves: not a constant action
    assert (raw[:, 1] < -1.0).any()  # the saturation of the sum was exercised


def test_zero_residual_on_the_batched_env_reproduces_lqr_exactly():
    from agents.residual import ResidualLQRVecEnv
    from flexarm_env.envs.sb3 import FlexArmSB3VecEnv

    def rollout(residual_env):
        venv = FlexArmSB3VecEnv(num_envs=3, max_episode_steps=25)
        venv.seed(5)
        env = ResidualLQRVecEnv(venv, env_id="FlexArm2BT-v0") if residual_env else venv
        lqr = None if residual_env else FullStateLQR.from_env(venv.venv, BASELINE)
        obs = env.reset()
        rows, rewards, dones = [obs], [], []
        for _ in range(40):  # past the first episode end: autoreset, new targets
            action = np.zeros((3, 2)) if residual_env else lqr.predict(obs)[0]
            obs, reward, done, _ = env.step(action)
            rows.append(obs)
            rewards.append(reward)
            dones.append(done)
        return np.array(rows), np.array(rewards), np.array(dones)

    expected, got = rollout(False), rollout(True)
    assert expected[2].any()
    for a, b in zip(got, expected, strict=True):
        np.testing.assert_array_equal(a, b)


def test_the_residual_gain_fades_quadratically_with_the_joint_angle_error():
    states = np.zeros((5, 20))
    states[:, :2] = [[0.3, 0.4], [0.03, 0.04], [0.0, 0.0], [-0.06, 0.08],
                     [0.03, 2 * np.pi + 0.04]]
    target = np.zeros((5, 2))
    # |error| = 0.5, 0.05, 0, 0.1 rad against a 0.1 rad radius; angles wrap as LQR's do
    np.testing.assert_allclose(residual_gain(states, target, 0.1), [1.0, 0.25, 0.0, 1.0, 0.25])
    np.testing.assert_array_equal(residual_gain(states, target, None), np.ones(5))
    np.testing.assert_allclose(combine(np.zeros((2, 2)), np.ones((2, 2)), np.array([0.5, 2.0])),
                               [[0.5, 0.5], [1.0, 1.0]])


def test_a_faded_residual_is_scaled_by_the_gain_on_the_single_and_the_batched_env():
    from agents.residual import ResidualLQRVecEnv
    from flexarm_env.envs.sb3 import FlexArmSB3VecEnv

    residual = np.array([0.7, -0.5], dtype=np.float32)
    scale, fade = 0.6, 2.0
    plain = gym.make("FlexArm2BT-v0", task="reach", max_episode_steps=STEPS)
    lqr = FullStateLQR.from_env(plain, BASELINE)
    gains = []

    def act(obs):
        states, targets = lqr.state_source()
        error = (states[0, :2] - targets[0] + np.pi) % (2 * np.pi) - np.pi
        gains.append(min(1.0, (np.linalg.norm(error) / fade) ** 2))
        return np.clip(lqr.predict(obs)[0] + scale * gains[-1] * residual, -1, 1)

    expected = single_episode(plain, act, seed=21)
    wrapped = ResidualLQR(gym.make("FlexArm2BT-v0", task="reach", max_episode_steps=STEPS),
                          scale=scale, fade=fade)
    got = single_episode(wrapped, lambda obs: residual, seed=21)
    # float32 observations; the gain's norm is summed in another order here (1 ulp)
    np.testing.assert_allclose(got[0], expected[0], rtol=0, atol=1e-6)
    assert max(gains) == 1.0 and min(gains) < 0.9  # both sides of the radius were exercised
    # the batched env's wrapper applies the same law, arm for arm
    venv = FlexArmSB3VecEnv(num_envs=2, task="reach", max_episode_steps=STEPS)
    venv.seed(21)
    batched = ResidualLQRVecEnv(venv, scale=scale, fade=fade, env_id="FlexArm2BT-v0")
    rows = [batched.reset()]
    for _ in range(STEPS - 1):
        rows.append(batched.step(np.tile(residual, (2, 1)))[0])
    np.testing.assert_allclose(np.array(rows)[:, 0], got[0][:STEPS], atol=1e-6)


def test_bad_residual_input_is_refused():
    with pytest.raises(ValueError, match="residual scale"):
        ResidualLQR(gym.make("FlexArm2BT-v0"), scale=0.0)
    with pytest.raises(ValueError, match="residual fade"):
        ResidualLQR(gym.make("FlexArm2BT-v0"), fade=-1.0)
    with pytest.raises(ValueError, match="finite"):
        combine(np.zeros(2), np.array([np.nan, 0.0]))
    from stable_baselines3.common.vec_env import DummyVecEnv

    from agents.residual import ResidualLQRVecEnv
    from flexarm_env.envs.sb3 import FlexArmSB3VecEnv

    with pytest.raises(TypeError, match="FlexArmSB3VecEnv"):
        ResidualLQRVecEnv(DummyVecEnv([lambda: gym.make("FlexArm2BT-v0")]),
                          env_id="FlexArm2BT-v0")
    with pytest.raises(TypeError, match="needs env_id"):
        ResidualLQRVecEnv(FlexArmSB3VecEnv(num_envs=1))


def _constant_ppo(folder, action, residual=None, scale=1.0, fade=None):
    """A PPO model in `folder` whose deterministic action is always `action`, with the
    ``config.yaml`` that agents.train writes (its residual keys only)."""
    import torch
    import yaml
    from stable_baselines3 import PPO

    env = gym.make("FlexArm2BT-v0")
    model = PPO("MlpPolicy", env, n_steps=64, batch_size=64, device="cpu", seed=0)
    with torch.no_grad():
        model.policy.action_net.weight.zero_()
        model.policy.action_net.bias.copy_(torch.as_tensor(action, dtype=torch.float32))
    folder.mkdir(parents=True, exist_ok=True)
    model.save(folder / "model.zip")
    (folder / "config.yaml").write_text(yaml.safe_dump(
        {"algo": "ppo", "residual": residual, "residual_scale": scale, "residual_fade": fade}))
    return folder


def test_evaluate_runs_a_residual_run_as_trained(tmp_path):
    """agents.evaluate reads a run's ``residual: lqr`` and adds its action to LQR's: a zero
    residual gives exactly the LQR rows; a constant one gives clip(a_LQR + scale r), not r."""
    from agents.evaluate import evaluate, parse_policy

    zero = _constant_ppo(tmp_path / "zero", [0.0, 0.0], residual="lqr")
    push = _constant_ppo(tmp_path / "push", [0.4, -0.2], residual="lqr", scale=0.5)
    alone = _constant_ppo(tmp_path / "alone", [0.4, -0.2])
    faded = _constant_ppo(tmp_path / "faded", [0.4, -0.2], residual="lqr", scale=0.5, fade=10.0)
    specs = [parse_policy(p) for p in ("lqr", f"ppo:{zero}", f"ppo:{push}", f"ppo:{alone}",
                                       f"ppo:{faded}")]
    results, traces = evaluate(specs, task="reach", episodes=2, seed=7, verbose=False)
    rows = results["policies"]
    labels = list(rows)
    lqr, zero_row, push_row, alone_row, _ = (rows[k]["summary"] for k in labels)
    assert zero_row["return_mean"] == lqr["return_mean"]
    np.testing.assert_array_equal(traces[labels[1]]["torque"], traces[labels[0]]["torque"])
    assert push_row["return_mean"] != lqr["return_mean"]
    env = gym.make("FlexArm2BT-v0", task="reach").unwrapped
    env.reset(seed=7)
    first_lqr = FullStateLQR.from_env(env, BASELINE).predict(None)[0]
    expected = combine(first_lqr.reshape(2), np.array([0.4, -0.2]), 0.5) * env.torque_limits
    np.testing.assert_allclose(traces[labels[2]]["torque"][0], expected, rtol=1e-6)
    # the run's fade radius applies: far inside a 10 rad radius, gain (|theta - theta*| / 10)^2
    error = (env.get_state()[:2] - env.target + np.pi) % (2 * np.pi) - np.pi
    gain = (np.linalg.norm(error) / 10.0) ** 2
    expected = combine(first_lqr.reshape(2), np.array([0.4, -0.2]), 0.5 * gain)
    np.testing.assert_allclose(traces[labels[4]]["torque"][0], expected * env.torque_limits,
                               rtol=1e-6)
    np.testing.assert_allclose(traces[labels[3]]["torque"][0],
                               np.array([0.4, -0.2]) * env.torque_limits, rtol=1e-6)
    assert alone_row["return_mean"] != push_row["return_mean"]


def test_evaluate_refuses_an_unknown_residual(tmp_path):
    from agents.evaluate import UserError, evaluate, parse_policy

    bad = _constant_ppo(tmp_path / "bad", [0.0, 0.0], residual="pid")
    with pytest.raises(UserError, match="residual must be 'lqr' or null, got 'pid'"):
        evaluate([parse_policy(f"ppo:{bad}")], episodes=1, verbose=False)
