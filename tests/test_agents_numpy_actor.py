"""The numpy actor (agents/numpy_actor.py) gives SB3's deterministic action."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from stable_baselines3 import PPO, SAC, TD3

import flexarm_env  # noqa: F401 - registers the ids
from agents.evaluate import SB3Agent
from agents.numpy_actor import NumpyActor, NumpyActorAgent
from flexarm_env.envs.sb3 import FlexArmSB3VecEnv


@pytest.fixture(scope="module")
def env():
    env = FlexArmSB3VecEnv(1)
    yield env
    env.close()


def _observations(env, n=64):
    rng = np.random.default_rng(0)
    return rng.uniform(-3, 3, size=(n, *env.observation_space.shape)).astype(np.float32)


@pytest.mark.parametrize("algo, kwargs", [
    (PPO, {"net_arch": {"pi": [32, 16], "vf": [8]}, "activation_fn": torch.nn.ReLU}),
    (PPO, {"net_arch": [16], "activation_fn": torch.nn.Tanh}),
    (SAC, {"net_arch": [32, 32]}),
])
def test_numpy_actor_equals_sb3_predict(env, algo, kwargs):
    model = algo("MlpPolicy", env, seed=1, device="cpu", policy_kwargs=kwargs,
                 **({"learning_starts": 0, "buffer_size": 10} if algo is SAC else {}))
    with torch.no_grad():  # scale the weights up so that the clip to the bounds is exercised
        for p in model.policy.parameters():
            p.mul_(3.0)
    obs = _observations(env)
    expected, _ = model.predict(obs, deterministic=True)
    got = np.clip(NumpyActor.from_sb3(model)(obs), -1, 1)
    # float32 torch against float64 numpy: a few float32 roundings of O(10) activations
    np.testing.assert_allclose(got, expected, rtol=0, atol=2e-5)
    assert np.any(np.abs(expected) < 0.99)
    if algo is PPO and kwargs["activation_fn"] is torch.nn.ReLU:  # unbounded: clipped
        assert np.any(np.abs(expected) == 1.0)


@pytest.mark.parametrize("activation", [torch.nn.ReLU, torch.nn.Tanh])
def test_agent_wrapper_keeps_normalisation_and_frame_stack(env, activation):
    """Batches (the numpy path) and single observations (the compiled path) give SB3's
    action through the same normalisation and frame stack, episode starts included."""
    from stable_baselines3.common.vec_env import VecFrameStack, VecNormalize

    stacked = VecFrameStack(env, 3)
    model = PPO("MlpPolicy", stacked, seed=2, device="cpu",
                policy_kwargs={"net_arch": [64, 64], "activation_fn": activation})
    with torch.no_grad():
        for p in model.policy.parameters():
            p.mul_(3.0)
    norm = VecNormalize(env, training=False, norm_reward=False, clip_obs=2.0)
    rng = np.random.default_rng(5)
    norm.obs_rms.mean = rng.normal(size=env.observation_space.shape)
    norm.obs_rms.var = rng.uniform(0.1, 2.0, size=env.observation_space.shape)
    obs = _observations(env, 8)
    starts = [True, False, False, False, True, False, False, False]
    sb3 = SB3Agent(model, norm, frame_stack=3)
    batched = NumpyActorAgent(SB3Agent(model, norm, frame_stack=3))
    single = NumpyActorAgent(SB3Agent(model, norm, frame_stack=3))
    assert single._compiled is not None
    for o, start in zip(obs, starts, strict=True):
        a, _ = sb3.predict(o[None], None, np.array([start]))
        b, _ = batched.predict(o[None], None, np.array([start]))
        c, _ = single.predict(o, None, np.array([start]))
        np.testing.assert_allclose(b, a, rtol=0, atol=2e-5)
        np.testing.assert_allclose(c, a[0], rtol=0, atol=2e-5)
    assert np.any(np.abs(a) < 1.0)


@pytest.mark.parametrize("algo, activation", [(TD3, torch.nn.Tanh), (SAC, torch.nn.ReLU)])
def test_one_observation_at_a_time_gives_sb3_action(env, algo, activation):
    """TD3's actor ends in its own tanh (not the chain the compiled call evaluates, so it
    takes the numpy path); SAC's squashed mean takes the compiled one."""
    model = algo("MlpPolicy", env, seed=3, device="cpu", learning_starts=0, buffer_size=10,
                 policy_kwargs={"net_arch": [32, 32], "activation_fn": activation})
    agent = NumpyActorAgent(SB3Agent(model, None))
    assert (agent._compiled is not None) == (algo is SAC)
    for o in _observations(env, 6):
        expected, _ = model.predict(o, deterministic=True)
        got, _ = agent.predict(o, None, np.array([False]))
        np.testing.assert_allclose(got, expected, rtol=0, atol=2e-5)


def test_unsupported_layers_are_named(env):
    model = PPO("MlpPolicy", env, device="cpu",
                policy_kwargs={"net_arch": [8], "activation_fn": torch.nn.SiLU})
    with pytest.raises(ValueError, match="unsupported layer SiLU"):
        NumpyActor.from_sb3(model)
