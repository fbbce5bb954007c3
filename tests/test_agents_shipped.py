"""The shipped reference agents (agents/shipped.py): every one loads by its short name in
agents.evaluate and by rl_zoo3's enjoy and runs an episode; ``add`` copies a run into zoo's
layout and refuses what it cannot ship."""

from __future__ import annotations

import subprocess
import sys

import gymnasium as gym
import numpy as np
import pytest

import flexarm_env  # noqa: F401 - registers the ids
from agents import shipped
from agents.evaluate import evaluate, parse_policy

AGENTS = shipped.shipped_agents()


def _run_folder(path, residual=None, seed=0):
    """A tiny agents.train-like run folder: a PPO model, zoo's config.yml, config.yaml."""
    import yaml
    from stable_baselines3 import PPO

    model = PPO("MlpPolicy", gym.make("FlexArm2BT-v0", max_episode_steps=20), n_steps=64,
                batch_size=64, n_epochs=1, device="cpu", seed=seed)
    model.learn(64)  # Adam has moments to save
    (path / "FlexArm2BT-v0").mkdir(parents=True)
    model.save(path / "model.zip")
    (path / "FlexArm2BT-v0" / "config.yml").write_text("frame_stack: 1\n")
    (path / "config.yaml").write_text(yaml.safe_dump({"residual": residual}))
    return path


@pytest.mark.parametrize("name", sorted(AGENTS))
def test_every_shipped_agent_loads_by_name_and_runs_an_episode(name):
    agent = AGENTS[name]
    assert agent.model.stat().st_size < shipped.MAX_BYTES
    results, _ = evaluate([parse_policy(name)], env_id=agent.env_id, task=agent.task,
                          episodes=1, seed=0, verbose=False)
    summary = results["policies"][name]["summary"]
    assert summary["length_mean"] > 0


def test_agents_are_evaluated_on_another_plant_as_trained(tmp_path):
    """``evaluate(plant_config=...)`` (``--plant-config``): the episodes run on that arm
    (here the env arm with a 70 g payload instead of 50 g) for every policy, a shipped
    network acting on it as trained."""
    import yaml

    from agents.report import write_markdown
    from flexarm_env.envs.settings import CONFIG_DIR

    data = yaml.safe_load((CONFIG_DIR / "flexarm2bt_v0.yaml").read_text())
    data["payload"]["mass"] = 0.07
    plant = tmp_path / "plant.yaml"
    plant.write_text(yaml.safe_dump(data))
    policies = [parse_policy(p) for p in ("lqr", "distilled-reach")]
    results, _ = evaluate(policies, task="reach", episodes=2, seed=0, verbose=False,
                          plant_config=str(plant))
    assert results["plant_config"] == str(plant)
    own, _ = evaluate(policies[1:], task="reach", episodes=2, seed=0, verbose=False)
    assert own["plant_config"] is None
    # the same network on another arm gives other episodes
    moved = results["policies"]["distilled-reach"]["summary"]["return_mean"]
    assert moved != own["policies"]["distilled-reach"]["summary"]["return_mean"]
    # every policy's episodes run on the plant, not on the env arm
    lqr_own, _ = evaluate(policies[:1], task="reach", episodes=2, seed=0, verbose=False)
    assert (results["policies"]["lqr"]["summary"]["return_mean"]
            != lqr_own["policies"]["lqr"]["summary"]["return_mean"])
    write_markdown(results, str(tmp_path / "results.md"))
    assert f"on the arm of `{plant}`" in (tmp_path / "results.md").read_text()


def test_held_entries_reach_the_model_as_zero_and_the_rest_unchanged():
    from agents.evaluate import SB3Agent, unmodelled_on_own_arm
    from flexarm_env.envs.core import OBSERVATION_LABELS

    held = unmodelled_on_own_arm("FlexArm2BT-v0")
    assert [OBSERVATION_LABELS[i] for i in np.nonzero(held)[0]] == ["outplane_2",
                                                                    "outplane_2_rate"]
    obs = np.random.default_rng(0).uniform(-1, 1, (3, held.size)).astype(np.float32)
    expected = obs.copy()
    expected[:, held] = 0.0
    np.testing.assert_array_equal(SB3Agent(None, None, held=held).inputs(obs), expected)
    np.testing.assert_array_equal(SB3Agent(None, None).inputs(obs), obs)
    stacked = SB3Agent(None, None, frame_stack=2, held=held).inputs(obs)
    np.testing.assert_array_equal(stacked[:, held.size:], expected)


def test_hold_unmodelled_feeds_the_networks_what_their_training_arm_gave(tmp_path):
    """A plant whose link 2 keeps an out-of-plane mode (the env arm's 8 coordinates and one
    more): it sags out of plane, so the network's link-2 out-of-plane inputs move there.
    ``hold_unmodelled`` holds them at 0; on the env's own arm, where they are 0 anyway, it
    changes nothing."""
    import yaml

    from agents.report import write_markdown
    from flexarm_env.envs.settings import CONFIG_DIR

    data = yaml.safe_load((CONFIG_DIR / "flexarm2bt_v0.yaml").read_text())
    data["discretization"]["modes"][1]["outplane"] = 1
    plant = tmp_path / "plant.yaml"
    plant.write_text(yaml.safe_dump(data))
    sag = gym.make("FlexArm2BT-v0", config=str(plant)).reset(seed=0)[0]
    assert abs(sag[list(flexarm_env.envs.core.OBSERVATION_LABELS).index("outplane_2")]) > 0.01
    policy = [parse_policy("distilled-reach")]
    runs = {hold: evaluate(policy, task="reach", episodes=2, seed=0, verbose=False,
                           plant_config=str(plant), hold_unmodelled=hold)[0]
            for hold in (False, True)}
    assert runs[False]["held_observations"] == []
    assert runs[True]["held_observations"] == ["outplane_2", "outplane_2_rate"]
    returns = {hold: [e["return"] for e in r["policies"]["distilled-reach"]["episodes"]]
               for hold, r in runs.items()}
    assert returns[True] != returns[False]
    own = {hold: evaluate(policy, task="reach", episodes=2, seed=0, verbose=False,
                          hold_unmodelled=hold)[0]["policies"]["distilled-reach"]["episodes"]
           for hold in (False, True)}
    assert [e["return"] for e in own[True]] == [e["return"] for e in own[False]]
    write_markdown(runs[True], str(tmp_path / "results.md"))
    assert ("inputs `outplane_2`, `outplane_2_rate` held at 0"
            in (tmp_path / "results.md").read_text())


@pytest.mark.parametrize("name", sorted(AGENTS))
def test_every_shipped_agent_replays_in_rl_zoo3_enjoy(name):
    agent = AGENTS[name]
    done = subprocess.run(
        [sys.executable, "-m", "rl_zoo3.enjoy", "--algo", agent.algo, "--env", agent.env_id,
         "--gym-packages", "flexarm_env", "-f", str(shipped.SHIPPED_DIR), "--exp-id",
         str(agent.exp_id), "-n", "20", "--no-render", "--deterministic"],
        capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr[-2000:]


def test_add_copies_a_run_into_zoo_layout_and_indexes_it(tmp_path, monkeypatch):
    monkeypatch.setattr(shipped, "SHIPPED_DIR", tmp_path / "trained")
    monkeypatch.setattr(shipped, "INDEX", tmp_path / "trained" / "index.yaml")
    run = _run_folder(tmp_path / "run", residual="lqr")
    agent = shipped.add_agent("tiny-reach", run, "ppo", "reach", "a test")
    assert agent.folder == "ppo/FlexArm2BT-v0_1" and agent.exp_id == 1
    assert agent.model.is_file()
    # shipped without the optimizer's moments: smaller, and acting the same
    from stable_baselines3 import PPO

    assert agent.model.stat().st_size < 0.5 * (run / "model.zip").stat().st_size
    source, shipped_model = PPO.load(run / "model.zip"), PPO.load(agent.model)
    assert len(source.policy.optimizer.state) > 0 and not shipped_model.policy.optimizer.state
    obs = np.random.default_rng(0).normal(size=(5, 27)).astype(np.float32)
    np.testing.assert_array_equal(source.predict(obs, deterministic=True)[0],
                                  shipped_model.predict(obs, deterministic=True)[0])
    assert (agent.path / "FlexArm2BT-v0" / "config.yml").is_file()
    assert (agent.path / "config.yaml").is_file()
    assert shipped.shipped_agents() == {"tiny-reach": agent}
    spec = parse_policy("tiny-reach")
    assert (spec.kind, spec.path) == ("ppo", str(agent.model))
    second = shipped.add_agent("tiny-reach-2", run, "ppo", "reach", "a test")
    assert second.exp_id == 2
    with pytest.raises(ValueError, match="already named 'tiny-reach'"):
        shipped.add_agent("tiny-reach", run, "ppo", "reach", "a test")
    with pytest.raises(ValueError, match="neither best_model.zip nor model.zip"):
        shipped.add_agent("nothing", tmp_path, "ppo", "reach", "a test")
    # a retrained agent replaces one in place: same folder, new files and index entry
    other = _run_folder(tmp_path / "other", residual="lqr", seed=1)
    before = agent.model.read_bytes()
    replaced = shipped.add_agent("tiny-reach", other, "ppo", "reach", "retrained",
                                 replace=True)
    assert (replaced.folder, replaced.made_by) == (agent.folder, "retrained")
    assert replaced.model.read_bytes() != before
    assert shipped.shipped_agents()["tiny-reach-2"] == second
    with pytest.raises(ValueError, match="no shipped agent is named 'nobody'"):
        shipped.add_agent("nobody", run, "ppo", "reach", "a test", replace=True)
    with pytest.raises(ValueError, match="its replacement must be too"):
        shipped.add_agent("tiny-reach", run, "sac", "reach", "a test", replace=True)
    monkeypatch.setattr(shipped, "MAX_BYTES", 10)
    with pytest.raises(ValueError, match="over 10"):
        shipped.add_agent("too-big", run, "ppo", "reach", "a test")
    with pytest.raises(ValueError, match="over 10"):  # the shipped files stay as they were
        shipped.add_agent("tiny-reach", run, "ppo", "reach", "a test", replace=True)
    assert replaced.model.is_file() and shipped.shipped_agents()["tiny-reach"] == replaced


def test_an_unknown_name_lists_the_shipped_agents():
    from agents.evaluate import UserError

    with pytest.raises(UserError, match="or a shipped agent"):
        parse_policy("no-such-agent")


def test_a_reference_agent_is_shipped_for_every_task():
    assert {agent.task for agent in AGENTS.values()} == {"reach", "suppress"}


def _documented_rows(task):
    """``{policy: (return, success, RMS tip deflection [mm])}`` of the first table under
    ``### <Task> (50 episodes, seeds 1000-1049)`` in docs/results.md."""
    import re
    from pathlib import Path

    text = (Path(__file__).resolve().parents[1] / "docs" / "results.md").read_text()
    section = text.split(f"### {task.capitalize()} (50 episodes, seeds 1000-1049)", 1)[1]
    rows = {}
    for line in section.splitlines()[2:]:
        if not line.startswith("|"):
            if rows:
                break
            continue
        cells = [c.strip() for c in line.strip("|").split("|")]
        match = re.fullmatch(r"`([^`]+)`", cells[0])
        if match:
            rows[match.group(1)] = (float(cells[1].split()[0]), float(cells[2]),
                                    float(cells[4].split()[0]))
    return rows


@pytest.mark.parametrize("task", ["reach", "suppress"])
def test_the_shipped_agents_reproduce_the_documented_tables(task):
    """docs/results.md's headline rows come from exactly these files: LQR and every shipped
    agent of the task, rerun on the 50 evaluation episodes, give the printed return (2
    decimals), success rate and RMS tip deflection (to the printed digits)."""
    documented = _documented_rows(task)
    names = ["lqr"] + sorted(a.name for a in AGENTS.values() if a.task == task)
    assert set(names) <= set(documented), sorted(documented)
    results, _ = evaluate([parse_policy(n) for n in names], task=task,
                          episodes=shipped.EPISODES, seed=shipped.SEED, verbose=False)
    for name in names:
        summary = results["policies"][name]["summary"]
        ret, success, rms_mm = documented[name]
        assert summary["return_mean"] == pytest.approx(ret, abs=0.006), name
        assert summary["success_rate"] == pytest.approx(success, abs=1e-9), name
        digits = 3 if rms_mm < 1 else 2
        assert 1e3 * summary["rms_tip_deflection_mean"] == pytest.approx(
            rms_mm, abs=0.6 * 10**-digits), name
