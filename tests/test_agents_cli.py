"""``python -m agents.train`` and ``python -m agents.evaluate`` as a user runs them: subprocess
smoke runs of PPO and SAC into temporary folders, resume, Ctrl-C, evaluation outputs,
determinism, and one-line errors that overwrite nothing."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
ENV = {**os.environ, "OPENBLAS_NUM_THREADS": "1", "PYTHONPATH": ROOT}

#: Small, fast runs: short episodes, tiny rollouts, one evaluation and one checkpoint.
TINY_PPO = ["--algo", "ppo", "--n-envs", "2", "--seed", "3", "--eval-freq", "128",
            "--eval-episodes", "2", "--checkpoint-freq", "128", "--no-progress",
            "--env-kwargs", "max_episode_steps=40",
            "--hyperparams", "n_steps=64", "batch_size=64", "n_epochs=2"]
TINY_SAC = ["--algo", "sac", "--n-envs", "2", "--seed", "3", "--eval-freq", "0",
            "--checkpoint-freq", "0", "--no-progress", "--env-kwargs", "max_episode_steps=40",
            "--hyperparams", "learning_starts=50", "buffer_size=1000", "batch_size=32"]


def run(module, *args, timeout=240):
    return subprocess.run([sys.executable, "-m", module, *map(str, args)], cwd=ROOT, env=ENV,
                          capture_output=True, text=True, timeout=timeout)


def one_line_error(proc, *words):
    assert proc.returncode == 2, (proc.returncode, proc.stdout, proc.stderr)
    lines = [line for line in proc.stderr.splitlines() if line.strip()]
    assert len(lines) == 1, proc.stderr
    for word in words:
        assert word in lines[0], lines[0]


@pytest.fixture(scope="module")
def ppo_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("runs") / "ppo"
    proc = run("agents.train", *TINY_PPO, "--timesteps", 256, "--out", out)
    assert proc.returncode == 0, proc.stderr
    return out, proc


# ---------------------------------------------------------------------------- train
def test_train_ppo_smoke_run_writes_a_loadable_model(ppo_run):
    import yaml
    from stable_baselines3 import PPO

    out, proc = ppo_run
    for name in ("model.zip", "vecnormalize.pkl", "best_model.zip", "best_vecnormalize.pkl",
                 "config.yaml", "evaluations.npz", "train_0.monitor.csv",
                 "FlexArm2BT-v0/config.yml", "FlexArm2BT-v0/vecnormalize.pkl"):
        assert (out / name).is_file(), name
    assert list((out / "checkpoints").glob("rl_model_*_steps.zip"))
    model = PPO.load(out / "model.zip", device="cpu")
    assert model.num_timesteps >= 256
    config = yaml.safe_load((out / "config.yaml").read_text())
    assert config["seed"] == 3 and config["algo"] == "ppo" and config["n_envs"] == 2
    assert config["hyperparams"]["n_steps"] == 64 and config["vec_env"] == "native"
    assert config["env_kwargs"] == {"max_episode_steps": 40}
    assert config["hyperparams"]["policy_kwargs"].startswith("dict(")  # as zoo read it
    assert "seed 3" in proc.stdout
    events = list((out / "tb").rglob("events.out.tfevents.*"))
    assert events and b"reward_terms/reward_tip" in events[0].read_bytes()


def test_train_resume_continues_the_step_count(ppo_run, tmp_path):
    import shutil

    from stable_baselines3 import PPO

    out = tmp_path / "ppo"
    shutil.copytree(ppo_run[0], out)
    before = PPO.load(out / "model.zip", device="cpu").num_timesteps
    proc = run("agents.train", "--out", out, "--resume", "--timesteps", 512, "--no-progress")
    assert proc.returncode == 0, proc.stderr
    after = PPO.load(out / "model.zip", device="cpu").num_timesteps
    assert after >= 512 and after > before
    import yaml

    commands = yaml.safe_load((out / "config.yaml").read_text())["commands"]
    assert len(commands) == 2 and "--resume" in commands[1]


def test_train_sac_smoke_run(tmp_path):
    from stable_baselines3 import SAC

    out = tmp_path / "sac"
    proc = run("agents.train", *TINY_SAC, "--timesteps", 200, "--out", out)
    assert proc.returncode == 0, proc.stderr
    model = SAC.load(out / "model.zip", device="cpu")
    assert model.num_timesteps >= 200
    assert (out / "vecnormalize.pkl").is_file() and (out / "replay_buffer.pkl").is_file()
    proc = run("agents.train", "--out", out, "--resume", "--timesteps", 300, "--no-progress")
    assert proc.returncode == 0, proc.stderr
    assert SAC.load(out / "model.zip", device="cpu").num_timesteps >= 300


def test_train_refuses_to_overwrite_a_run_without_force(ppo_run):
    out = ppo_run[0]
    model = (out / "model.zip").read_bytes()
    proc = run("agents.train", *TINY_PPO, "--timesteps", 64, "--out", out)
    one_line_error(proc, "already holds a run", "--force")
    assert (out / "model.zip").read_bytes() == model


@pytest.mark.parametrize("args, words", [
    (["--algo", "ppo", "--env", "Nope-v0"], ["unknown env id 'Nope-v0'"]),
    (["--algo", "ppo", "--hyperparams", "learning_rat=1e-3"], ["unknown PPO hyperparameter",
                                                               "learning_rat"]),
    (["--algo", "ppo", "--hyperparams", "oops"], ["KEY=VALUE"]),
    (["--algo", "dqn"], ["invalid choice"]),
    (["--algo", "ppo", "--hyperparams-file", "nope.yaml"], ["nope.yaml"]),
    (["--resume"], ["holds no run to resume"]),
    (["--algo", "ppo", "--residual", "lqr", "--residual-scale", "0"],
     ["--residual-scale must be a positive number"]),
    (["--algo", "ppo", "--residual-fade", "0.1"], ["--residual-fade needs --residual"]),
    (["--algo", "ppo", "--residual", "lqr", "--residual-fade", "nan"],
     ["--residual-fade must be a positive number"]),
])
def test_train_bad_input_is_one_line(tmp_path, args, words):
    proc = run("agents.train", *args, "--out", tmp_path / "x", "--timesteps", 64)
    one_line_error(proc, *words)
    assert not (tmp_path / "x" / "model.zip").exists()


def test_train_resume_of_a_run_from_before_rl_zoo3_is_one_line(tmp_path):
    out = tmp_path / "old"
    out.mkdir()
    (out / "config.yaml").write_text("algo: ppo\nn_envs: 8\nhyperparams: {n_steps: 256}\n")
    (out / "model.zip").write_bytes(b"old")
    one_line_error(run("agents.train", "--out", out, "--resume"),
                   "not a run configuration of this version")
    assert (out / "model.zip").read_bytes() == b"old"


def test_train_zoo_file_without_the_env_id_is_one_line(tmp_path):
    conf = tmp_path / "other.yaml"
    conf.write_text("Pendulum-v1:\n  n_timesteps: 100\n  policy: MlpPolicy\n")
    proc = run("agents.train", "--algo", "ppo", "--hyperparams-file", conf, "--out",
               tmp_path / "x")
    one_line_error(proc, "Hyperparameters not found", "FlexArm2BT-v0")
    assert not (tmp_path / "x").exists()


def test_train_help():
    proc = run("agents.train", "--help")
    assert proc.returncode == 0
    for flag in ("--algo", "--env", "--timesteps", "--seed", "--n-envs", "--out", "--resume",
                 "--force", "--hyperparams"):
        assert flag in proc.stdout


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_train_ctrl_c_saves_and_resume_loses_nothing(tmp_path, sig):
    from stable_baselines3 import PPO

    out = tmp_path / "ppo"
    cmd = [sys.executable, "-m", "agents.train", *TINY_PPO, "--eval-freq", "0",
           "--timesteps", "1000000", "--out", str(out)]
    # A shell without job control starts background commands with SIGINT ignored, and a
    # Python started so keeps ignoring it: give the child the default disposition, as a
    # terminal would, so that the test does not depend on how pytest was launched.
    proc = subprocess.Popen(cmd, cwd=ROOT, env=ENV, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    deadline = time.time() + 120
    while time.time() < deadline and not list((out / "checkpoints").glob("*.zip")):
        time.sleep(0.2)
    proc.send_signal(sig)
    stdout, stderr = proc.communicate(timeout=120)
    assert proc.returncode == 130, stderr
    assert "interrupted at" in stdout and "--resume" in stdout
    saved = PPO.load(out / "model.zip", device="cpu").num_timesteps
    assert saved >= 128 and (out / "vecnormalize.pkl").is_file()
    proc = run("agents.train", "--out", out, "--resume", "--timesteps", saved + 128,
               "--no-progress")
    assert proc.returncode == 0, proc.stderr
    assert PPO.load(out / "model.zip", device="cpu").num_timesteps >= saved + 128



def test_a_signal_ends_training_at_the_next_step_and_a_second_one_raises():
    """Under :class:`~agents.zoo_experiment.StopOnSignal` a SIGINT only records itself: the
    code it lands in runs on (one raised as KeyboardInterrupt inside tqdm's lock creation, in
    SB3's log dump, once came out as an AttributeError and lost the run), ``learn`` returns
    normally at the next step, a second signal raises, and the handlers are put back."""
    from stable_baselines3 import PPO
    from stable_baselines3.common.callbacks import BaseCallback

    from agents.zoo_experiment import StopOnSignal

    class SignalAtStep(BaseCallback):
        def _on_step(self) -> bool:
            if self.n_calls == 10:
                os.kill(os.getpid(), signal.SIGINT)
            return True

    model = PPO("MlpPolicy", "CartPole-v1", n_steps=64, batch_size=64, n_epochs=1,
                device="cpu", seed=0)
    before = signal.getsignal(signal.SIGINT), signal.getsignal(signal.SIGTERM)
    stop = StopOnSignal()
    with stop.installed():
        model.learn(10_000, callback=[SignalAtStep(), stop])  # returns, does not raise
        assert stop.received == signal.SIGINT
        assert model.num_timesteps == 10  # stopped at the step the signal came in
        with pytest.raises(KeyboardInterrupt):
            os.kill(os.getpid(), signal.SIGTERM)
            time.sleep(5)
    assert (signal.getsignal(signal.SIGINT), signal.getsignal(signal.SIGTERM)) == before

# ---------------------------------------------------------------------------- evaluate
EVAL = ["--task", "suppress", "--episodes", 2, "--seed", 5]


def test_evaluate_writes_every_field_for_every_policy_and_is_deterministic(ppo_run, tmp_path):
    from agents.evaluate import METRICS

    policies = ["lqr", "zero", f"ppo:{ppo_run[0]}"]
    a, b = tmp_path / "a", tmp_path / "b"
    for out, extra in ((a, []), (b, ["--no-plots"])):
        proc = run("agents.evaluate", "--policy", *policies, *EVAL, "--out", out, *extra)
        assert proc.returncode == 0, proc.stderr
    for name in ("results.json", "results.md", "episode.png", "metrics.png"):
        assert (a / name).is_file(), name
    ra = json.loads((a / "results.json").read_text())
    rb = json.loads((b / "results.json").read_text())
    assert ra["seeds"] == [5, 6] and set(ra["policies"]) == {"lqr", "zero", "ppo"}
    for entry in ra["policies"].values():
        summary = entry["summary"]
        for key, *_ in METRICS:
            assert f"{key}_mean" in summary and f"{key}_std" in summary
        assert "success_rate" in summary
        assert len(entry["episodes"]) == 2
        for row in entry["episodes"]:
            assert {key for key, *_ in METRICS} <= set(row)
    ra.pop("command")
    rb.pop("command")
    for results in (ra, rb):  # wall times: the one entry that is not reproducible
        for entry in results["policies"].values():
            assert entry.pop("timing")["action_time_median_ms"] >= 0
    assert ra == rb
    table = (a / "results.md").read_text()
    assert "`lqr`" in table and "`ppo`" in table and "RMS tip deflection" in table
    # each later policy against the first, episode by episode
    assert set(ra["paired"]) == {"zero", "ppo"} and "Each policy minus the first" in table
    lqr, zero = ra["policies"]["lqr"]["episodes"], ra["policies"]["zero"]["episodes"]
    diff = [z["return"] - q["return"] for q, z in zip(lqr, zero, strict=True)]
    assert ra["paired"]["zero"]["return"]["mean"] == pytest.approx(np.mean(diff))


def test_evaluate_a_checkpoint_runs_with_the_statistics_saved_with_it(ppo_run, tmp_path):
    import shutil

    from agents.evaluate import PolicySpec, UserError, resolve_model

    model = sorted((ppo_run[0] / "checkpoints").glob("rl_model_*_steps.zip"))[0]
    steps = model.stem.split("_")[-2]
    norm = model.parent / f"rl_model_vecnormalize_{steps}_steps.pkl"
    assert norm.is_file()
    assert resolve_model(PolicySpec("ppo", str(model), f"ppo:{model}")) == (str(model), str(norm))
    # without its own statistics a checkpoint is refused, not run unnormalised
    alone = tmp_path / model.name
    shutil.copy(model, alone)
    (tmp_path / "vecnormalize.pkl").write_bytes(b"")  # another model's: must not be taken
    with pytest.raises(UserError, match="rl_model_vecnormalize_"):
        resolve_model(PolicySpec("ppo", str(alone), f"ppo:{alone}"))


def test_select_checkpoint_ranks_every_model_of_a_run_on_validation_episodes(ppo_run, tmp_path):
    out = tmp_path / "select"
    proc = run("agents.select_checkpoint", ppo_run[0], "--episodes", 2, "--out", out)
    assert proc.returncode == 0, proc.stderr
    record = json.loads((out / "selection.json").read_text())
    assert (out / "selection.png").is_file()
    assert record["seed"] == 5000 and record["task"] == "reach"
    names = [os.path.basename(r["model"]) for r in record["models"]]
    steps = [r["steps"] for r in record["models"]]
    assert names[-2:] == ["best_model.zip", "model.zip"] and steps[-2:] == [None, None]
    assert steps[:-2] == sorted(steps[:-2]) and len(steps) >= 3
    ranked = max(record["models"], key=lambda r: (r["success_rate"], r["return_mean"]))
    assert record["best"] == ranked and record["best"]["model"] in proc.stdout
    # a checkpoint is judged exactly as agents.evaluate judges it on the same episodes
    first = record["models"][0]
    again = tmp_path / "again"
    proc = run("agents.evaluate", "--policy", f"ppo:{first['model']}", "--episodes", 2,
               "--seed", 5000, "--out", again, "--no-plots")
    assert proc.returncode == 0, proc.stderr
    summary = json.loads((again / "results.json").read_text())["policies"]["ppo"]["summary"]
    assert summary["return_mean"] == first["return_mean"]
    one_line_error(run("agents.select_checkpoint", tmp_path, "--out", out), "no config.yaml")


def test_seeds_aggregates_runs_with_rliable_intervals_and_curves(ppo_run, tmp_path):
    import shutil

    # a second seed: the same tiny training with another seed
    other = tmp_path / "ppo-seed4"
    args = [a if a != "3" else "4" for a in TINY_PPO]
    proc = run("agents.train", *args, "--timesteps", 256, "--out", other)
    assert proc.returncode == 0, proc.stderr
    out = tmp_path / "seeds"
    group = f"ppo={ppo_run[0]},{other}"
    proc = run("agents.seeds", "--group", group, "--episodes", 2, "--test-episodes", 3,
               "--baseline", "zero", "--out", out)
    assert proc.returncode == 0, proc.stderr
    assert "`zero` (baseline)" in (out / "seeds.md").read_text()
    for name in ("seeds.json", "seeds.md", "curves.png", "profile.png"):
        assert (out / name).is_file(), name
    record = json.loads((out / "seeds.json").read_text())
    runs = record["runs"]["ppo"]
    assert [r["seed"] for r in runs] == [3, 4]
    success = record["summary"]["ppo"]["test_success_rate"]
    per_run = [r["test_success_rate"] for r in runs]
    assert success["per_run"] == per_run
    assert min(per_run) <= success["iqm"] <= max(per_run)  # IQM of two values is their mean
    assert np.isclose(success["iqm"], np.mean(per_run))
    lo, hi = success["ci95"]
    assert min(per_run) - 1e-12 <= lo <= success["iqm"] <= hi <= max(per_run) + 1e-12
    curve = record["curves"]["ppo"]
    assert curve["steps"] == sorted(curve["steps"]) and len(curve["steps"]) >= 1
    seconds = [s for s in curve["seconds"] if s is not None]
    assert seconds == sorted(seconds) and all(s > 0 for s in seconds)
    # each run's model is scored as agents.evaluate scores it on the test episodes
    proc = run("agents.evaluate", "--policy", f"ppo:{runs[1]['model']}", "--episodes", 3,
               "--seed", 1000, "--out", tmp_path / "check", "--no-plots")
    assert proc.returncode == 0, proc.stderr
    check = json.loads((tmp_path / "check" / "results.json").read_text())
    assert check["policies"]["ppo"]["summary"]["return_mean"] == runs[1]["test_return"]
    # the baseline on the same test episodes: zero torque never succeeds
    zero = record["baselines"]["zero"]["test"]
    assert zero["success_rate"] == 0.0 and zero["return"] < 0.0
    cache = out / "ppo" / "ppo-seed4" / "selection.json"
    before = cache.stat().st_mtime_ns
    proc = run("agents.seeds", "--group", group, "--episodes", 2, "--test-episodes", 3,
               "--out", out)
    assert proc.returncode == 0, proc.stderr
    assert cache.stat().st_mtime_ns == before  # the cached selection is reused
    # a run that has changed (a new checkpoint) is selected again
    shutil.copy(other / "model.zip", other / "checkpoints" / "rl_model_999999_steps.zip")
    shutil.copy(other / "vecnormalize.pkl",
                other / "checkpoints" / "rl_model_vecnormalize_999999_steps.pkl")
    proc = run("agents.seeds", "--group", group, "--episodes", 2, "--test-episodes", 3,
               "--out", out)
    assert proc.returncode == 0, proc.stderr
    steps = [r["steps"] for r in json.loads(cache.read_text())["models"]]
    assert 999999 in steps
    one_line_error(run("agents.seeds", "--group", "nogroup", "--out", out), "NAME=RUN")
    one_line_error(run("agents.seeds", "--group", group, "--baseline", "bogus", "--out", out),
                   "unknown policy 'bogus'")


def test_run_seconds_adds_a_resumed_part_to_the_time_before_it(tmp_path):
    from agents.seeds import run_seconds

    header = '#{"t_start": 0, "env_id": "None"}\nr,l,t,is_success\n'
    (tmp_path / "train_0.monitor.csv").write_text(header + "-1,100,10.0,False\n"
                                                           "-1,100,20.0,False\n")
    (tmp_path / "train_200.monitor.csv").write_text(header + "-1,100,5.0,False\n")
    assert run_seconds(str(tmp_path), [0, 50, 200, 250, 300, 301]) == [
        0.0, 5.0, 20.0, 22.5, 25.0, None]


def test_evaluate_bad_input_is_one_line_and_overwrites_nothing(tmp_path):
    out = tmp_path / "res"
    proc = run("agents.evaluate", "--policy", "zero", *EVAL, "--out", out, "--no-plots")
    assert proc.returncode == 0, proc.stderr
    before = (out / "results.json").read_bytes()
    one_line_error(run("agents.evaluate", "--policy", "lqr", "bogus", *EVAL, "--out", out),
                   "unknown policy 'bogus'")
    one_line_error(run("agents.evaluate", "--policy", f"ppo:{tmp_path / 'missing.zip'}",
                       *EVAL, "--out", out), "not found")
    one_line_error(run("agents.evaluate", "--policy", "ppo", *EVAL, "--out", out),
                   "needs a model path")
    one_line_error(run("agents.evaluate", "--policy", "optimal", *EVAL, "--task", "reach",
                       "--out", out, "--force"), "defined on task 'suppress' only")
    one_line_error(run("agents.evaluate", "--policy", "zero", "--env", "Nope-v0", *EVAL,
                       "--out", out), "unknown env id 'Nope-v0'")
    one_line_error(run("agents.evaluate", "--policy", "zero", *EVAL, "--plant-config",
                       tmp_path / "missing.yaml", "--out", out, "--force"),
                   "configuration file not found")
    one_line_error(run("agents.evaluate", "--policy", "zero", *EVAL, "--out", out),
                   "exists", "--force")
    assert (out / "results.json").read_bytes() == before
    proc = run("agents.evaluate", "--policy", "zero", "--task", "suppress", "--episodes", 1,
               "--seed", 9, "--out", out, "--no-plots", "--force")
    assert proc.returncode == 0, proc.stderr
    assert json.loads((out / "results.json").read_text())["seeds"] == [9]


def test_evaluate_help():
    proc = run("agents.evaluate", "--help")
    assert proc.returncode == 0
    for word in ("--policy", "--task", "--episodes", "--seed", "--out", "--plant-config",
                 "lqr-output", "pd",
                 "optimal",
                 "ppo:PATH", "sac:PATH"):
        assert word in proc.stdout


def test_agents_import_does_no_work():
    code = ("import sys, agents, agents.lqr, agents.train, agents.evaluate, agents.baselines; "
            "print('torch' in sys.modules, 'stable_baselines3' in sys.modules)")
    proc = subprocess.run([sys.executable, "-c", code], cwd=ROOT, env=ENV, capture_output=True,
                          text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.split() == ["False", "False"]


def test_throughput_cartpole_reference_uses_the_ppo_configs_settings():
    """The CartPole-v1 reference of ``agents.throughput`` trains at the FlexArm2BT-v0 entry's
    n_envs, n_steps, batch size, epochs, network and normalisation."""
    import yaml
    from stable_baselines3.common.vec_env import VecNormalize
    from torch import nn

    from agents.throughput import cartpole_model, measure_cartpole
    from agents.train import config_file

    with open(config_file("ppo"), encoding="utf-8") as stream:
        hp = yaml.safe_load(stream)["FlexArm2BT-v0"]
    model = cartpole_model(hp["n_envs"])
    assert model.n_envs == hp["n_envs"] and model.n_steps == hp["n_steps"]
    assert model.batch_size == hp["batch_size"] and model.n_epochs == hp["n_epochs"]
    assert model.policy.net_arch == {"pi": [64, 64], "vf": [64, 64]}
    assert model.policy.activation_fn is nn.Tanh
    assert isinstance(model.get_env(), VecNormalize)
    run = measure_cartpole(2, 512)
    assert run["timesteps"] >= 512 and run["steps_per_second"] > 0
    assert 0 < run["env_time_share"] < 1
