"""Residual RL on LQR (agents/residual.py): with a zero residual the wrapped env is the LQR
closed loop, step for step, on the single env and on the batched env's SB3 adapter; a
residual is added to the saturated LQR action and the sum saturated again."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import flexarm_env  # noqa: F401 - registers the ids
from agents.lqr import FullStateLQR
from agents.residual import ResidualLQR, combine

STEPS = 60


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
    lqr = FullStateLQR.from_env(plain)
    expected = single_episode(plain, lambda obs: lqr.predict(obs)[0], seed=11)
    wrapped = ResidualLQR(gym.make("FlexArm2BT-v0", task=task, max_episode_steps=STEPS))
    got = single_episode(wrapped, lambda obs: np.zeros(2, dtype=np.float32), seed=11)
    assert len(got[1]) == len(expected[1]) == STEPS
    np.testing.assert_array_equal(got[0], expected[0])
    np.testing.assert_array_equal(got[1], expected[1])


def test_a_residual_is_added_to_the_lqr_action_and_saturated():
    residual = np.array([0.6, -4.0], dtype=np.float32)
    plain = gym.make("FlexArm2BT-v0", task="suppress", max_episode_steps=STEPS)
    lqr = FullStateLQR.from_env(plain)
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
        env = ResidualLQRVecEnv(venv) if residual_env else venv
        lqr = None if residual_env else FullStateLQR.from_env(venv.venv)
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


def test_bad_residual_input_is_refused():
    with pytest.raises(ValueError, match="residual scale"):
        ResidualLQR(gym.make("FlexArm2BT-v0"), scale=0.0)
    with pytest.raises(ValueError, match="finite"):
        combine(np.zeros(2), np.array([np.nan, 0.0]))
    from stable_baselines3.common.vec_env import DummyVecEnv

    from agents.residual import ResidualLQRVecEnv

    with pytest.raises(TypeError, match="FlexArmSB3VecEnv"):
        ResidualLQRVecEnv(DummyVecEnv([lambda: gym.make("FlexArm2BT-v0")]))
