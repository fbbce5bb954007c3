"""DAgger distillation of MPC (agents/distill.py): expert rollouts are MPC's, the refit lowers
the imitation loss, the training inputs are what the evaluated agent feeds its model
(normalised, frame-stacked), and the saved student is an SB3 model that agents.evaluate runs."""

from __future__ import annotations

import json
import subprocess
import sys

import gymnasium as gym
import numpy as np
import pytest
import torch

import flexarm_env  # noqa: F401 - registers the ids
from agents.controller_config import load_controller_config
from agents.distill import (
    ResidualLabels,
    _fit,
    _mean_action,
    _normalizer,
    _student,
    collect,
    distill,
    save_student,
    stacked_inputs,
)
from agents.evaluate import (
    PolicySpec,
    ResidualAgent,
    SB3Agent,
    UserError,
    build_policy,
    load_sb3_agent,
    run_episodes,
    saved_frame_stack,
    saved_residual,
)
from agents.mpc import MPCPolicy, load_mpc_config
from agents.residual import ResidualLaw, baseline_lqr

ENV_ID = "FlexArm2BT-v0"


@pytest.fixture(scope="module")
def venv():
    venv = gym.make_vec(ENV_ID, num_envs=2, vectorization_mode="vector_entry_point",
                        task="suppress")
    yield venv
    venv.close()


def _expert(venv):
    return MPCPolicy.from_env(venv, load_controller_config(ENV_ID), load_mpc_config(ENV_ID))


def test_expert_rollout_labels_are_the_mpc_episode(venv):
    """With beta = 1 the executed actions are the expert's, so the labels of a rollout are
    the actions of an MPC run of the same seeded episodes (the rows of both runs agree)."""
    obs, Y, mask, stats = collect(_expert(venv), None, venv, seed=7, beta=1.0,
                                  rng=np.random.default_rng(0))
    d = venv.single_observation_space.shape[0]
    assert obs.shape == (300, 2, d) and Y.shape == (300, 2, 2) and mask.all()
    assert np.all(np.abs(Y) <= 1.0)
    expert = _expert(venv)
    actions = []

    class Recorder:
        def predict(self, obs, state=None, episode_start=None, deterministic=True):
            a, s = expert.predict(obs, state, episode_start, deterministic)
            actions.append(np.asarray(a).copy())
            return a, s

    run_episodes(Recorder(), venv, seed=7)
    np.testing.assert_array_equal(np.array(actions), Y)
    assert stats["terminated_rate"] == 0.0


def test_residual_labels_on_lqr_replay_the_mpc_episode(venv):
    """A residual student's labels are ``clip(a_MPC - a_LQR, -1, 1)``; applied on LQR by the
    residual law they are MPC's actions, so a beta = 1 rollout through the law visits the
    states of the plain MPC rollout (to 1e-6: the float32 actions of the two paths can round
    one unit in the last place apart, which moves the observations by ~1e-8)."""
    law = ResidualLaw(baseline_lqr(venv, ENV_ID))
    obs_r, Y_r, _, _ = collect(ResidualLabels(_expert(venv), law), None, venv, seed=7,
                               beta=1.0, rng=np.random.default_rng(0), apply=law)
    obs, Y, _, _ = collect(_expert(venv), None, venv, seed=7, beta=1.0,
                           rng=np.random.default_rng(0))
    assert np.all(np.abs(Y_r) < 1.0)  # no label at the clip on these episodes
    assert np.abs(Y_r - Y).max() > 1e-2  # the labels are residuals, not MPC's actions
    np.testing.assert_allclose(obs_r, obs, rtol=1e-6, atol=1e-6)
    # at one state: LQR's action plus the label is the expert's action
    venv.reset(seed=11)
    start = np.ones(2, dtype=bool)
    label, _ = ResidualLabels(_expert(venv), law).predict(obs[0], None, start)
    mpc_action, _ = _expert(venv).predict(obs[0], None, start)
    base = law.lqr.act(*law.lqr.state_source())
    np.testing.assert_allclose(np.clip(base + label, -1, 1), mpc_action, atol=1e-6)


def test_training_inputs_are_what_the_agent_feeds_its_model(venv):
    """`stacked_inputs` (the whole episode at once) equals `SB3Agent.inputs` called step by
    step: the newest normalised observation last, zeros before the episode's start."""
    obs, _, _, _ = collect(_expert(venv), None, venv, seed=3, beta=1.0,
                           rng=np.random.default_rng(0))
    obs = obs[:6]
    norm = _normalizer("suppress", ENV_ID, obs.reshape(-1, obs.shape[-1]))
    batch = stacked_inputs(obs, norm, 3)
    agent = SB3Agent(None, norm, frame_stack=3)
    for t in range(len(obs)):
        np.testing.assert_array_equal(agent.inputs(obs[t], np.full(2, t == 0)), batch[t])
    d = obs.shape[-1]
    assert np.all(batch[0, :, :2 * d] == 0) and np.all(batch[1, :, :d] == 0)
    np.testing.assert_allclose(batch[2, :, :d], norm.normalize_obs(obs[0]), rtol=1e-6)
    # a new episode on one arm clears that arm's history only
    step = agent.inputs(obs[0], np.array([True, False]))
    assert np.all(step[0, :2 * d] == 0) and np.all(step[1, :2 * d] == batch[-1, 1, d:])


def test_normaliser_floors_the_variance():
    obs = np.zeros((10, 27))
    obs[:, 0] = np.arange(10)
    norm = _normalizer("reach", ENV_ID, obs)
    assert norm.obs_rms.var[0] == pytest.approx(8.25) and np.all(norm.obs_rms.var[1:] == 1e-4)
    assert not norm.training and not norm.norm_reward


def test_refit_lowers_the_imitation_loss():
    rng = np.random.default_rng(0)
    student = _student("reach", ENV_ID, 0, (32, 32))
    X = rng.normal(size=(512, student.observation_space.shape[0])).astype(np.float32)
    Y = np.tanh(X[:, :2] - X[:, 2:4]).astype(np.float32)
    with torch.no_grad():
        before = float(torch.mean((_mean_action(student, torch.as_tensor(X)) -
                                   torch.as_tensor(Y)) ** 2))
    after = _fit(student, X, Y, epochs=30, batch=64, lr=3e-3, rng=rng)
    assert after < 0.2 * before


def test_distilled_student_loads_and_runs_as_an_sb3_agent(tmp_path, venv):
    student, norm, record = distill("suppress", ENV_ID, iterations=2, arms=2, seed=123,
                                    epochs=2, net_arch=(16,), frame_stack=2, verbose=False)
    assert [h["samples"] for h in record["history"]] == [600, 1200]
    assert record["history"][0]["beta"] == 1.0 and record["history"][1]["beta"] == 0.5
    d = venv.single_observation_space.shape[0]
    assert student.observation_space.shape == (2 * d,)
    save_student(str(tmp_path), ENV_ID, student, norm, record)
    assert saved_frame_stack(str(tmp_path / "model.zip"), ENV_ID) == 2
    agent = load_sb3_agent(PolicySpec("ppo", str(tmp_path), f"ppo:{tmp_path}"), ENV_ID, {},
                           venv.single_observation_space)
    assert agent.frame_stack == 2
    np.testing.assert_array_equal(agent.normalizer.obs_rms.mean, norm.obs_rms.mean)
    rows, _ = run_episodes(agent, venv, seed=1)
    assert len(rows) == 2 and all(np.isfinite(r["return"]) for r in rows)
    # a starting point for RL fine-tuning, as the module docstring says
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import VecFrameStack, VecNormalize

    from flexarm_env.envs.sb3 import FlexArmSB3VecEnv

    env = VecFrameStack(VecNormalize.load(str(tmp_path / "vecnormalize.pkl"),
                                          FlexArmSB3VecEnv(2, task="suppress")), 2)
    tuned = PPO.load(tmp_path / "model.zip", env=env, device="cpu", n_steps=32, batch_size=32)
    tuned.learn(64)
    assert tuned.num_timesteps >= 64
    env.close()
    # the same model without its frame stack is refused with the shapes named
    (tmp_path / ENV_ID / "config.yml").write_text("frame_stack: 1\n")
    with pytest.raises(UserError, match=r"expects observations of shape \(54,\)"):
        load_sb3_agent(PolicySpec("ppo", str(tmp_path), "ppo"), ENV_ID, {},
                       venv.single_observation_space)
    (tmp_path / ENV_ID / "config.yml").write_text("frame_stack: -3\n")
    with pytest.raises(UserError, match="frame_stack must be a positive integer"):
        saved_frame_stack(str(tmp_path / "model.zip"), ENV_ID)


def test_distilled_residual_is_evaluated_on_lqr(tmp_path, venv):
    """A student distilled with ``residual="lqr"`` records the residual in its run folder, and
    ``agents.evaluate`` runs it as LQR plus its action (scale 1, no fade)."""
    student, norm, record = distill("suppress", ENV_ID, iterations=1, arms=2, seed=5,
                                    epochs=1, net_arch=(16,), frame_stack=2,
                                    residual="lqr", verbose=False)
    assert record["residual"] == "lqr" and 0.0 <= record["history"][0]["clipped_labels"] < 1
    save_student(str(tmp_path), ENV_ID, student, norm, record)
    assert saved_residual(str(tmp_path / "model.zip")) == ("lqr", 1.0, None)
    assert "agents.residual.ResidualLQR" in (tmp_path / ENV_ID / "config.yml").read_text()
    policy = build_policy(PolicySpec("ppo", str(tmp_path), f"ppo:{tmp_path}"), venv, ENV_ID,
                          {}, load_controller_config(ENV_ID))
    assert isinstance(policy, ResidualAgent) and policy.residual_law.fade is None
    obs, _ = venv.reset(seed=2)
    start = np.ones(2, dtype=bool)
    applied, _ = policy.predict(obs, None, start)
    residual, _ = SB3Agent(student, norm, frame_stack=2).predict(obs, None, start)
    base = policy.residual_law.lqr.act(*policy.residual_law.lqr.state_source())
    np.testing.assert_allclose(applied, np.clip(base + residual, -1, 1), atol=1e-6)
    # distilled again without the residual into the same folder: the record says so
    record["residual"] = None
    save_student(str(tmp_path), ENV_ID, student, norm, record)
    assert saved_residual(str(tmp_path / "model.zip")) == (None, 1.0, None)


def test_plants_cycle_the_iterations_over_arms_each_with_its_own_expert(tmp_path,
                                                                        monkeypatch):
    """``plants``: iteration i collects on arm i % (1 + len(plants)), 0 the env's own, with an
    MPC designed on that arm (its model's size); the normalisation comes from arm 0."""
    import yaml

    import agents.distill as distill_module
    from flexarm_env.envs.settings import CONFIG_DIR

    data = yaml.safe_load((CONFIG_DIR / "flexarm2bt_v0.yaml").read_text())
    data["discretization"]["modes"][1]["outplane"] = 1
    plant = tmp_path / "plant.yaml"
    plant.write_text(yaml.safe_dump(data))
    seen = []
    real_collect = distill_module.collect

    def spy(expert, student, venv, *args, **kwargs):
        seen.append((venv.unwrapped.model.nq, expert.law.model.nq))
        return real_collect(expert, student, venv, *args, **kwargs)

    monkeypatch.setattr(distill_module, "collect", spy)
    _, norm, record = distill("suppress", ENV_ID, iterations=3, arms=2, seed=9, epochs=1,
                              net_arch=(8,), frame_stack=1, plants=[str(plant)],
                              verbose=False)
    assert seen == [(10, 10), (11, 11), (10, 10)]
    assert record["plants"] == [str(plant)]
    assert [h["plant"] for h in record["history"]] == [0, 1, 0]
    outplane_2 = list(flexarm_env.envs.core.OBSERVATION_LABELS).index("outplane_2")
    assert norm.obs_rms.mean[outplane_2] == 0.0  # arm 0 has no such coordinate


def test_cli_rejects_bad_arguments_in_one_line(tmp_path):
    out = subprocess.run([sys.executable, "-m", "agents.distill", "--iterations", "0",
                          "--out", str(tmp_path)], capture_output=True, text=True)
    assert out.returncode == 2
    assert out.stderr.strip().count("\n") == 0 and "--iterations" in out.stderr
    (tmp_path / "distill.json").write_text(json.dumps({}))
    out = subprocess.run([sys.executable, "-m", "agents.distill", "--out", str(tmp_path)],
                         capture_output=True, text=True)
    assert out.returncode == 2 and "--force" in out.stderr
