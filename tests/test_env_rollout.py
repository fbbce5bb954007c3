"""A short seeded rollout of each env, pinned bit for bit to values recorded from the code.

``tests/data/env_rollout_v0.npz`` holds the observations, rewards and every numeric ``info``
entry of a few seeded episodes of the single envs (both ids, both tasks) and of the batched
env. A refactoring must leave them unchanged to the last bit. Only a deliberate change of the
dynamics, reward, spaces or defaults (which gets a new version id or a CHANGELOG entry) may
regenerate the file: ``python tests/test_env_rollout.py tests/data/env_rollout_v0.npz``.
"""

from __future__ import annotations

import pathlib
import sys

import gymnasium as gym
import numpy as np
import pytest

import flexarm_env  # noqa: F401 - registers the ids

DATA = pathlib.Path(__file__).parent / "data" / "env_rollout_v0.npz"

#: (env id, task, seed) of the single-env episodes.
CASES = (("FlexArm2BT-v0", "reach", 3), ("FlexArm2BT-v0", "suppress", 5),
         ("FlexArm2B-v0", "reach", 7))
STEPS = 12


def actions(steps: int) -> np.ndarray:
    """A fixed torque pattern ``(steps, 2)`` that moves both joints both ways."""
    k = np.arange(steps)[:, None]
    return np.concatenate([np.sin(0.7 * k + 0.3), 0.8 * np.cos(1.3 * k)], axis=1)


def rollout(env_id: str, task: str, seed: int) -> dict[str, np.ndarray]:
    env = gym.make(env_id, task=task)
    obs, _ = env.reset(seed=seed)
    observations, rewards, infos = [obs], [], {}
    for a in actions(STEPS):
        obs, reward, _, _, info = env.step(a.astype(np.float32))
        observations.append(obs)
        rewards.append(reward)
        for key, value in info.items():
            infos.setdefault(key, []).append(np.asarray(value, dtype=float))
    env.close()
    out = {"obs": np.array(observations), "reward": np.array(rewards)}
    out.update({f"info_{key}": np.array(value) for key, value in infos.items()})
    return out


def vector_rollout(seed: int = 11, n: int = 3) -> dict[str, np.ndarray]:
    env = gym.make_vec("FlexArm2BT-v0", num_envs=n, vectorization_mode="vector_entry_point",
                       task="suppress")
    obs, _ = env.reset(seed=seed)
    observations, rewards = [obs], []
    signs = np.linspace(1.0, -1.0, n)[:, None].astype(np.float32)
    for a in actions(STEPS):
        obs, reward, *_ = env.step(np.tile(a.astype(np.float32), (n, 1)) * signs)
        observations.append(obs)
        rewards.append(reward)
    env.close()
    return {"obs": np.array(observations), "reward": np.array(rewards)}


def record() -> dict[str, np.ndarray]:
    data = {}
    for env_id, task, seed in CASES:
        for key, value in rollout(env_id, task, seed).items():
            data[f"{env_id}/{task}/{key}"] = value
    for key, value in vector_rollout().items():
        data[f"vector/{key}"] = value
    return data


@pytest.fixture(scope="module")
def pinned():
    with np.load(DATA) as data:
        return dict(data)


@pytest.mark.parametrize("env_id, task, seed", CASES)
def test_single_env_rollout_is_bit_identical_to_the_pinned_one(pinned, env_id, task, seed):
    got = rollout(env_id, task, seed)
    prefix = f"{env_id}/{task}/"
    expected = {key[len(prefix):]: value for key, value in pinned.items()
                if key.startswith(prefix)}
    assert sorted(got) == sorted(expected)
    for key, value in expected.items():
        np.testing.assert_array_equal(got[key], value, err_msg=f"{env_id} {task}: {key}")


def test_batched_env_rollout_is_bit_identical_to_the_pinned_one(pinned):
    got = vector_rollout()
    for key in ("obs", "reward"):
        np.testing.assert_array_equal(got[key], pinned[f"vector/{key}"], err_msg=key)


if __name__ == "__main__":
    np.savez_compressed(sys.argv[1], **record())
