"""The natively batched FlexArm environment and its Stable-Baselines3 adapter."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode

import flexarm_env  # noqa: F401 - registers the ids
from flexarm_env.envs.flexarm import FlexArm2BTEnv
from flexarm_env.envs.vector import FlexArm2BTVectorEnv

# Short episodes and a low link-rate limit, so that a few steps see both autoreset causes.
SHORT = {"max_episode_steps": 6, "max_link_rate": 5.0}


def held_actions(steps: int, num_envs: int, seed: int = 0) -> np.ndarray:
    """Random actions; arm 0 pushes joint 1 at full torque, so it terminates early."""
    actions = np.random.default_rng(seed).uniform(-1.2, 1.2, size=(steps, num_envs, 2))
    actions[:, 0] = [1.0, 0.3]
    return actions.astype(np.float32)


def single_trajectories(env_id, config, seeds, actions, **kwargs):
    """Per arm: observations, rewards, flags and states of single envs under NEXT_STEP
    autoreset semantics (the step after an episode ends resets and ignores the action);
    `config` is the env id's config as a dict (the ``env_yaml`` fixture).

    The time limit is Gymnasium's, applied here: truncated on the episode's
    ``max_episode_steps``-th step, terminated or not (``gymnasium.wrappers.TimeLimit``). The
    single envs' own TimeLimit (the registered 300 steps) is never reached; using it for the
    short limit would make the test depend on what else the process imported: rl_zoo3
    replaces ``gymnasium.wrappers.TimeLimit`` process-wide on import (``rl_zoo3.gym_patches``)
    by one that reports no truncation on a step that also terminates."""
    steps = kwargs["max_episode_steps"]
    out = []
    for i, seed in enumerate(seeds):
        # the env's own max_episode_steps (the horizon its termination charge counts to)
        # comes from the config's env section
        short = {**config, "env": {**(config.get("env") or {}), "max_episode_steps": steps}}
        env = gym.make(env_id, config=short,
                       **{k: v for k, v in kwargs.items() if k != "max_episode_steps"})
        obs, info = env.reset(seed=seed)
        rec = {"obs": [obs], "reward": [], "terminated": [], "truncated": [],
               "state": [info["state"]]}
        done, elapsed = False, 0
        for action in actions[:, i]:
            if done:
                obs, info = env.reset()
                reward, terminated, truncated, elapsed = 0.0, False, False, 0
            else:
                obs, reward, terminated, truncated, info = env.step(action)
                elapsed += 1
                assert not truncated  # the registered limit lies beyond these steps
                truncated = elapsed >= steps
            done = terminated or truncated
            for key, value in (("obs", obs), ("reward", reward), ("terminated", terminated),
                               ("truncated", truncated), ("state", info["state"])):
                rec[key].append(value)
        out.append({key: np.array(value) for key, value in rec.items()})
    return out


@pytest.mark.parametrize("env_id", ["FlexArm2BT-v0", "FlexArm2B-v0"])
def test_batched_equals_single_envs_including_autoreset(env_yaml, env_id):
    n, steps, seed = 3, 16, 40
    actions = held_actions(steps, n)
    envs = gym.make_vec(env_id, num_envs=n, vectorization_mode="vector_entry_point", **SHORT)
    obs, info = envs.reset(seed=seed)
    batched = {"obs": [obs], "reward": [], "terminated": [], "truncated": [],
               "state": [info["state"]]}
    for action in actions:
        obs, reward, terminated, truncated, info = envs.step(action)
        for key, value in (("obs", obs), ("reward", reward), ("terminated", terminated),
                           ("truncated", truncated), ("state", info["state"])):
            batched[key].append(value)
    batched = {key: np.array(value) for key, value in batched.items()}
    singles = single_trajectories(env_id, env_yaml(env_id), [seed + i for i in range(n)],
                                  actions, **SHORT)
    for i, single in enumerate(singles):
        np.testing.assert_allclose(batched["state"][:, i], single["state"], rtol=0, atol=1e-10)
        np.testing.assert_allclose(batched["reward"][:, i], single["reward"], rtol=0,
                                   atol=1e-10)
        np.testing.assert_allclose(batched["obs"][:, i], single["obs"], rtol=0, atol=1e-6)
        np.testing.assert_array_equal(batched["terminated"][:, i], single["terminated"])
        np.testing.assert_array_equal(batched["truncated"][:, i], single["truncated"])
    assert batched["terminated"].any()  # termination-driven autoresets happened ...
    assert batched["truncated"].any()  # ... and truncation-driven ones


def test_same_step_autoreset_matches_next_step():
    """Until an arm's first episode ends the two modes agree; SAME_STEP then returns the last
    observation in ``final_obs`` and the new episode's first, which NEXT_STEP returns one step
    later (the same draw from the arm's generator)."""
    n, steps, seed = 3, 10, 3
    actions = held_actions(steps, n)
    nxt = FlexArm2BTVectorEnv(n, **SHORT)
    same = FlexArm2BTVectorEnv(n, autoreset_mode="SameStep", **SHORT)
    assert same.metadata["autoreset_mode"] == AutoresetMode.SAME_STEP
    np.testing.assert_array_equal(nxt.reset(seed=seed)[0], same.reset(seed=seed)[0])
    first_end = np.full(n, -1)
    reset_obs = {}
    for k, action in enumerate(actions):
        o_n, r_n, te_n, tr_n, _ = nxt.step(action)
        for i, obs in list(reset_obs.items()):
            np.testing.assert_array_equal(o_n[i], obs)  # NEXT_STEP resets one step later
            del reset_obs[i]
        o_s, r_s, te_s, tr_s, info = same.step(action)
        live = first_end < 0
        np.testing.assert_array_equal(r_s[live], r_n[live])
        np.testing.assert_array_equal((te_s | tr_s)[live], (te_n | tr_n)[live])
        done = te_s | tr_s
        if done.any():
            np.testing.assert_array_equal(info["_final_obs"], done)
            assert np.all(info["final_info"]["_tip_error"] == done)
        for i in np.flatnonzero(done & live):
            np.testing.assert_array_equal(info["final_obs"][i], o_n[i])
            assert info["final_info"]["reward_tip"][i] == pytest.approx(info["reward_tip"][i])
            assert not info["_reward_tip"][i] and info["time"][i] == 0.0
            reset_obs[i] = o_s[i]
            first_end[i] = k
    assert np.all(first_end >= 0)


def test_spaces_metadata_and_make_vec_kwargs():
    envs = gym.make_vec("FlexArm2BT-v0", num_envs=4, vectorization_mode="vector_entry_point",
                        task="suppress", tip_weight=2.0)
    env = envs.unwrapped
    assert env.settings.task == "suppress" and env.settings.tip_weight == 2.0
    assert env.max_episode_steps == 300
    assert env.single_observation_space == FlexArm2BTEnv().observation_space
    assert env.single_action_space.shape == (2,)
    assert env.observation_space.shape == (4, 27) and env.action_space.shape == (4, 2)
    assert env.metadata["autoreset_mode"] == AutoresetMode.NEXT_STEP
    obs, info = envs.reset(seed=0)
    assert obs.shape == (4, 27) and obs.dtype == np.float32
    assert envs.observation_space.contains(obs)
    assert info["state"].shape == (4, env.model.nx) and info["_state"].all()
    obs, reward, terminated, truncated, info = envs.step(envs.action_space.sample())
    assert reward.shape == terminated.shape == truncated.shape == (4,)
    assert info["reward_tip"].shape == (4,) and info["tip_position"].shape == (4, 3)
    with pytest.raises(ValueError, match="num_envs"):
        FlexArm2BTVectorEnv(0)


def test_seed_lists_and_partial_reset():
    envs = FlexArm2BTVectorEnv(3)
    obs, _ = envs.reset(seed=[5, None, 9])
    single = FlexArm2BTEnv()
    np.testing.assert_array_equal(obs[0], single.reset(seed=5)[0])
    np.testing.assert_array_equal(obs[2], single.reset(seed=9)[0])
    before = envs.get_state()
    obs2, _ = envs.reset(options={"reset_mask": np.array([False, True, False])})
    after = envs.get_state()
    np.testing.assert_array_equal(after[[0, 2]], before[[0, 2]])
    assert not np.array_equal(after[1], before[1])
    with pytest.raises(ValueError, match="reset_mask"):
        envs.reset(options={"reset_mask": [1, 0, 1]})
    with pytest.raises(ValueError, match="list of 3 seeds"):
        envs.reset(seed=[1, 2])
    envs.reset(options={"start_theta": [0.1, 0.2]})
    np.testing.assert_allclose(envs.get_state()[:, :2], [[0.1, 0.2]] * 3)


def test_disabled_autoreset_asks_for_a_reset():
    envs = FlexArm2BTVectorEnv(2, autoreset_mode=AutoresetMode.DISABLED, max_episode_steps=2)
    envs.reset(seed=0)
    envs.step(np.zeros((2, 2)))
    _, _, _, truncated, _ = envs.step(np.zeros((2, 2)))
    assert truncated.all()
    with pytest.raises(RuntimeError, match="reset_mask"):
        envs.step(np.zeros((2, 2)))
    envs.reset(options={"reset_mask": np.array([True, True])})
    envs.step(np.zeros((2, 2)))


@pytest.mark.parametrize("bad, words", [
    (np.zeros((2, 3)), "shape (2, 2)"),
    (np.zeros(2), "shape (2, 2)"),
    (np.array([[0.0, 0.0], [np.nan, 0.0]]), "NaN"),
])
def test_batched_bad_actions_raise_and_change_nothing(bad, words):
    envs = FlexArm2BTVectorEnv(2)
    envs.reset(seed=1)
    envs.step(np.full((2, 2), 0.5))
    before = envs.get_state()
    with pytest.raises(ValueError, match=words.replace("(", r"\(").replace(")", r"\)")):
        envs.step(bad)
    np.testing.assert_array_equal(envs.get_state(), before)
    with pytest.raises(gym.error.ResetNeeded):
        FlexArm2BTVectorEnv(1).step(np.zeros((1, 2)))


def test_batched_privileged_api_and_render():
    envs = FlexArm2BTVectorEnv(2, render_mode="rgb_array")
    envs.reset(seed=0)
    envs.target = [[0.1, 0.2], [0.3, 0.4]]
    np.testing.assert_allclose(envs.target, [[0.1, 0.2], [0.3, 0.4]])
    assert envs.target_position.shape == (2, 3)
    frames = envs.render()
    assert len(frames) == 2 and frames[0].shape == (400, 800, 3)
    envs.close()


# ---------------------------------------------------------------------------- SB3 adapter
def test_sb3_adapter_follows_the_vecenv_api():
    from stable_baselines3.common.utils import check_for_correct_spaces
    from stable_baselines3.common.vec_env import VecCheckNan

    from flexarm_env.envs.sb3 import FlexArmSB3VecEnv

    venv = FlexArmSB3VecEnv(num_envs=3, max_episode_steps=4)
    single = FlexArm2BTEnv()
    check_for_correct_spaces(venv, single.observation_space, single.action_space)
    venv.seed(7)
    obs = venv.reset()
    for i in range(3):  # SB3 seeding: arm i gets seed 7 + i
        np.testing.assert_array_equal(obs[i], FlexArm2BTEnv().reset(seed=7 + i)[0])
    assert len(venv.reset_infos) == 3 and "tip_error" in venv.reset_infos[0]
    checked = VecCheckNan(venv, raise_exception=True)
    for _ in range(4):
        obs, rewards, dones, infos = checked.step(np.zeros((3, 2), dtype=np.float32))
        assert obs.shape == (3, 27) and rewards.dtype == np.float32
        assert isinstance(infos, list) and len(infos) == 3
    assert dones.all()  # truncated at 4 steps, reset in the same step
    for info in infos:
        assert info["TimeLimit.truncated"] is True
        assert info["terminal_observation"].shape == (27,)
        assert "reward_tip" in info and "is_success" in info
    assert not np.array_equal(obs[0], infos[0]["terminal_observation"])
    assert venv.get_attr("dt") == [0.01] * 3
    assert venv.env_method("get_state")[0].shape == (3, venv.venv.model.nx)
    assert venv.env_is_wrapped(gym.Wrapper) == [False] * 3
    venv.close()


def test_sb3_adapter_infos_are_each_arms_rows_and_do_not_alias():
    from flexarm_env.envs.sb3 import FlexArmSB3VecEnv

    venv = FlexArmSB3VecEnv(num_envs=3, max_episode_steps=50)
    venv.seed(3)
    venv.reset()
    _, _, _, infos = venv.step(np.full((3, 2), 0.5, dtype=np.float32))
    states = venv.venv.get_state()
    for i, info in enumerate(infos):
        np.testing.assert_array_equal(info["state"], states[i])
        assert isinstance(info["tip_error"], float) and isinstance(info["is_success"], bool)
    before = [info["tip_position"].copy() for info in infos]
    infos[0]["tip_position"][:] = np.nan
    infos[0]["state"][:] = np.nan
    for i in (1, 2):
        np.testing.assert_array_equal(infos[i]["tip_position"], before[i])
    assert np.isfinite(venv.venv.get_state()).all()
    venv.close()


def test_sb3_ppo_trains_on_the_batched_env():
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import VecMonitor, VecNormalize

    from flexarm_env.envs.sb3 import FlexArmSB3VecEnv

    venv = VecNormalize(VecMonitor(FlexArmSB3VecEnv(num_envs=4, max_episode_steps=30,
                                                    energy_info=False)))
    model = PPO("MlpPolicy", venv, n_steps=32, batch_size=64, n_epochs=2, seed=0, verbose=0,
                policy_kwargs={"net_arch": [32, 32]})
    model.learn(total_timesteps=256)
    assert model.num_timesteps >= 256
    episodes = model.ep_info_buffer
    assert len(episodes) >= 4 and all(np.isfinite(e["r"]) for e in episodes)
    action, _ = model.predict(venv.reset(), deterministic=True)
    assert action.shape == (4, 2)
