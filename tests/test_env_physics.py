"""Physical behaviour of the FlexArm environments: damping, a joint PD, constant torque,
planarity of the bending-only arm, torsion of the bending-torsion arm, validity limits, and long
random runs (no NaN, every termination flagged)."""

from __future__ import annotations

import numpy as np
import pytest

from flexarm_env.dynamics import kernel
from flexarm_env.envs.core import FlexArmCore
from flexarm_env.envs.flexarm import FlexArm2BTEnv
from flexarm_env.envs.vector import FlexArm2BTVectorEnv


def vibration(info) -> float:
    """Norm of the tip deflections and twists from their quasi-static values [m, rad]."""
    d = np.concatenate([info["deflection_inplane"], info["deflection_outplane"], info["twist"]])
    return float(np.linalg.norm(d - info["static_deflection"]))


def test_suppress_with_zero_torque_decays_only_by_structural_damping(env_yaml):
    undamped_cfg = env_yaml()
    undamped_cfg["damping"] = {"kelvin_voigt": 0.0, "rayleigh_alpha": 0.0, "rayleigh_beta": 0.0}
    runs = {}
    for name, config in (("damped", None), ("undamped", undamped_cfg)):
        env = FlexArm2BTEnv(config=config, task="suppress")
        _, info = env.reset(seed=21)
        energy, amplitude = [info["energy_total"]], [vibration(info)]
        elastic = info["energy_elastic"]
        for _ in range(100):
            _, _, terminated, _, info = env.step(np.zeros(2))
            assert not terminated
            energy.append(info["energy_total"])
            amplitude.append(vibration(info))
        runs[name] = np.array(energy), np.array(amplitude), elastic
    energy, amplitude, elastic = runs["undamped"]
    drift = np.ptp(energy)
    assert drift < 1e-3 * elastic  # conserved, to the fixed-step scheme's error
    assert amplitude[-20:].max() > 0.5 * amplitude[0]  # and it keeps vibrating
    energy, amplitude, elastic = runs["damped"]
    assert np.all(np.diff(energy) <= 1e-9 * elastic)  # no torque: never gains energy
    assert energy[0] - energy[-1] > max(0.05 * elastic, 100 * drift)  # damping takes it
    assert amplitude[-20:].max() < 0.8 * amplitude[0]


def test_joint_pd_holds_the_arm_without_blowing_up():
    env = FlexArm2BTEnv(task="suppress")
    _, info = env.reset(seed=5)
    target = env.target
    start_vibration = vibration(info)
    for _ in range(200):
        state = env.get_state()
        theta, rate = state[:2], state[env.model.nq: env.model.nq + 2]
        action = np.clip(-2.0 * (theta - target) - np.array([0.5, 0.2]) * rate, -1.0, 1.0)
        _, _, terminated, _, info = env.step(action)
        assert not terminated
    assert np.all(np.abs(env.get_state()[:2] - target) < 0.05)
    assert vibration(info) < start_vibration


@pytest.mark.parametrize("joint", [0, 1])
@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_constant_torque_moves_the_joint_its_way(joint, sign):
    env = FlexArm2BTEnv()
    env.reset(seed=0, options={"start_theta": [0.0, 0.0], "target_theta": [0.0, 0.0]})
    action = np.zeros(2)
    action[joint] = 0.5 * sign
    for _ in range(30):
        env.step(action)
    state = env.get_state()
    assert sign * state[joint] > 0.05
    assert sign * state[env.model.nq + joint] > 0.2


def test_bending_only_arm_never_leaves_the_plane():
    env = FlexArm2BTEnv(config="flexarm2b_v0")
    rng = np.random.default_rng(0)
    obs, _ = env.reset(seed=3)
    for _ in range(40):
        obs, _, _, _, info = env.step(rng.uniform(-1, 1, 2))
        assert info["tip_position"][2] == 0.0
        np.testing.assert_array_equal(info["deflection_outplane"], 0.0)
        np.testing.assert_array_equal(info["twist"], 0.0)
        np.testing.assert_array_equal(obs[[8, 9, 10, 11, 14, 15, 16, 17, 21, 24]], 0.0)
    assert np.abs(info["deflection_inplane"]).max() > 1e-4  # it does bend


def test_bending_torsion_arm_twists_at_ninety_degrees():
    env = FlexArm2BTEnv()
    _, straight = env.reset(seed=0, options={"start_theta": [0.0, 0.0]})
    _, bent = env.reset(seed=0, options={"start_theta": [0.0, np.pi / 2]})
    assert abs(straight["twist"][0]) < 1e-9
    assert abs(bent["twist"][0]) > 0.01  # link 2's weight twists link 1 ...
    assert bent["tip_position"][2] < -0.005  # ... which drops the tip out of the plane
    assert bent["ob_error"] != 0.0
    # and it keeps twisting while the arm moves
    for _ in range(20):
        _, _, _, _, info = env.step(np.array([1.0, 0.0]))
    assert abs(info["twist"][0]) > 0.005 and abs(info["tip_position"][2]) > 0.003


def test_divergence_is_flagged_and_the_observation_stays_finite():
    env = FlexArm2BTEnv()
    env.reset(seed=0)
    state = env.get_state()
    state[env.model.nq:] = 1e200
    env.set_state(state)
    obs, reward, terminated, truncated, info = env.step(np.zeros(2))
    assert terminated and info["diverged"] and not truncated
    remaining = env.settings.max_episode_steps - 1  # terminated by its first step
    cost = info["tip_error"] - info["reward_deflection"] - info["reward_rate"]
    assert info["reward_termination"] == pytest.approx(
        -(env.settings.termination_penalty + remaining * cost), rel=1e-12)
    assert not np.isnan(reward)
    assert np.all(np.isfinite(obs)) and env.observation_space.contains(obs)
    np.testing.assert_array_equal(info["state"], state)  # the last finite state


@pytest.mark.parametrize("task", ["reach", "suppress"])
def test_a_termination_costs_the_penalty_and_the_remaining_steps_state_cost(task):
    """Full torque drives the arm past a (lowered) link-rate limit. The terminating step pays
    ``termination_penalty`` plus its state cost (tip, deflection and rate terms) for each step
    the episode will not take: ending early does not stop those costs (the exploits
    ``docs/results.md`` describes), they are charged at once, with the penalty on top."""
    steps, tip_weight, penalty = 300, 2.0, 50.0
    env = FlexArm2BTEnv(max_link_rate=4.0, tip_weight=tip_weight, termination_penalty=penalty,
                        max_episode_steps=steps, task=task)
    options = {"start_theta": (0.0, 0.0), "target_theta": (1.0, -1.0)} if task == "reach" else {}
    env.reset(seed=4, options=options)
    terminated, k = False, 0
    while not terminated:
        _, _, terminated, truncated, info = env.step(np.ones(2))
        k += 1
        assert not truncated and k < steps
        if not terminated:
            assert info["reward_termination"] == 0.0
    assert info["out_of_range"] and 1 <= k < 100  # suppress: in one step
    tip_cost = tip_weight * info["tip_error"]
    assert info["reward_tip"] == pytest.approx(-tip_cost, rel=1e-12)
    cost = tip_cost - info["reward_deflection"] - info["reward_rate"]
    assert info["reward_deflection"] < 0 and info["reward_rate"] < 0
    assert info["reward_termination"] == pytest.approx(-(penalty + (steps - k) * cost),
                                                       rel=1e-12)


def check_flags(core: FlexArmCore, info: dict, terminated: np.ndarray) -> None:
    """Every termination is flagged, and the flags follow the documented limits."""
    s = core.settings
    lengths = core.link_lengths
    state = info["state"]
    rates = state[:, core.model.nq: core.model.nq + 2]
    beyond = (np.any(np.abs(info["deflection_inplane"]) > s.max_deflection * lengths, axis=1)
              | np.any(np.abs(info["deflection_outplane"]) > s.max_deflection * lengths, axis=1)
              | np.any(np.abs(info["twist"]) > s.max_twist, axis=1)
              | (np.abs(rates[:, 0]) > s.max_link_rate)
              | (np.abs(rates.sum(axis=1)) > s.max_link_rate))
    live = info["_reward_tip"]  # arms that stepped (not autoreset) this step
    np.testing.assert_array_equal(info["out_of_range"][live], beyond[live])
    np.testing.assert_array_equal(terminated, (info["out_of_range"] | info["diverged"]) & live)


def random_run(num_envs: int, steps: int, seed: int, **kwargs) -> dict:
    """Random actions: on two arms in three held for random stretches, often at full torque
    (which drives the arm to its limits, so episodes end by termination), on every third arm
    small and fresh each step (so episodes also run to the time limit). Returns counts."""
    envs = FlexArm2BTVectorEnv(num_envs, energy_info=False, **kwargs)
    rng = np.random.default_rng(seed)
    obs, _ = envs.reset(seed=seed)
    action = rng.uniform(-1, 1, (num_envs, 2))
    counts = {"steps": 0, "terminated": 0, "truncated": 0, "diverged": 0, "rate_limited": 0,
              "fastest": 0.0}
    limit = envs.core.settings.max_link_rate
    for _ in range(steps):
        switch = rng.random(num_envs) < 0.05
        action[switch] = np.sign(rng.uniform(-1, 1, (switch.sum(), 2)))
        jitter = rng.random(num_envs) < 0.5
        action[jitter] = rng.uniform(-1, 1, (jitter.sum(), 2))
        action[::3] = rng.uniform(-0.3, 0.3, action[::3].shape)
        obs, reward, terminated, truncated, info = envs.step(action.astype(np.float32))
        assert np.all(np.isfinite(obs)) and np.all(np.isfinite(reward))
        assert all(envs.single_observation_space.contains(o) for o in obs[:4])
        assert np.all(np.abs(obs) <= envs.single_observation_space.high)
        check_flags(envs.core, info, terminated)
        counts["steps"] += int(info["_reward_tip"].sum())
        counts["terminated"] += int(terminated.sum())
        counts["truncated"] += int(truncated.sum())
        counts["diverged"] += int(info["diverged"].sum())
        nq = envs.core.model.nq
        live = info["_reward_tip"]
        w = np.abs(np.stack([info["state"][:, nq], info["state"][:, nq:nq + 2].sum(axis=1)]))
        counts["fastest"] = max(counts["fastest"], float(w[:, live].max(initial=0.0)))
        counts["rate_limited"] += int(((w > limit).any(axis=0) & live).sum())
    envs.close()
    return counts


def test_random_steps_no_nan_every_termination_flagged():
    counts = random_run(48, 60, seed=1, max_episode_steps=25, max_link_rate=4.0)
    assert counts["steps"] > 2000
    assert counts["terminated"] > 0 and counts["truncated"] > 0


def slow_without_kernel(test):
    """Mark `test` slow only without the compiled kernel: with it the 100k steps take about
    35 s on a 2-core machine, on the numpy fallback several minutes."""
    return test if kernel.available() else pytest.mark.slow(test)


@slow_without_kernel
def test_100k_random_steps_with_the_default_limits():
    counts = random_run(330, 320, seed=2)  # episodes of 300 steps: truncations happen too
    print(counts)
    assert counts["steps"] >= 100_000
    assert counts["truncated"] > 0 and counts["terminated"] > 0
    # With the geometric stiffening (the default) the link rate is no validity bound: no
    # episode ends on the 40 rad/s backstop, none diverges.
    assert counts["rate_limited"] == 0 and counts["diverged"] == 0


@pytest.mark.parametrize("config", ["flexarm2bt_v0", "flexarm2b_v0"])
def test_compiled_tip_kinematics_match_the_model_frames(config):
    """Tip B of the compiled loop is ``A + R2 (L2 e1 + Tb q2 - e1 q2 H_tip q2 / 2)`` of
    ``FlexArmModel.frames`` (link 2's tip, foreshortened),
    its velocity the central difference along ``qd``, the rigid tip the joint-angle formula."""
    from flexarm_env.dynamics.kinematics import tip_motion, tip_position

    model = FlexArm2BTEnv(config).model
    rng = np.random.default_rng(5)
    states = rng.normal(size=(64, model.nx))
    states[:, 2: model.nq] *= 0.02
    q, qd = states[:, : model.nq], states[:, model.nq:]
    _, R2, A, _ = model.frames(q)
    body = model.bodies[1]
    q2 = q[:, model.layout.link2]
    local = q2 @ body.tip_displacement.T
    local[:, 0] += body.length - 0.5 * np.einsum("Bk,kl,Bl->B", q2, body.H_tip, q2)
    expected = A + np.einsum("Bab,Bb->Ba", R2, local)
    np.testing.assert_allclose(tip_position(model, q), expected, rtol=0, atol=1e-15)
    np.testing.assert_allclose(tip_position(model, q[3]), expected[3], rtol=0, atol=1e-15)
    points = tip_motion(model, states, 1e-5)
    np.testing.assert_array_equal(points[:, 0], tip_position(model, q))
    velocity = (tip_position(model, q + 1e-5 * qd) - tip_position(model, q - 1e-5 * qd)) / 2e-5
    np.testing.assert_array_equal(points[:, 1], velocity)
    L1, L2 = (link.length for link in model.config.links)
    a1, a12 = q[:, 0], q[:, 0] + q[:, 1]
    rigid = np.stack([L1 * np.cos(a1) + L2 * np.cos(a12), L1 * np.sin(a1) + L2 * np.sin(a12),
                      np.zeros_like(a1)], axis=-1)
    np.testing.assert_array_equal(points[:, 2], rigid)


def test_without_numba_the_env_runs_on_the_numpy_model_and_agrees():
    # FLEXARM_NO_NUMBA=1 makes the kernel unavailable: the env then steps the numpy model.
    import json
    import os
    import subprocess
    import sys

    code = """
import json, numpy as np, gymnasium as gym, flexarm_env
from flexarm_env.dynamics import kernel
env = gym.make("FlexArm2BT-v0", task="suppress")
obs, _ = env.reset(seed=5)
rewards = []
for _ in range(5):
    obs, reward, *_ = env.step(np.array([0.3, -0.2], dtype=np.float32))
    rewards.append(reward)
print(json.dumps([kernel.available(), obs.tolist(), rewards]))
"""
    result = {}
    for flag in ("1", "0"):
        proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                              timeout=300, env={**os.environ, "FLEXARM_NO_NUMBA": flag})
        assert proc.returncode == 0, proc.stderr
        result[flag] = json.loads(proc.stdout.strip().splitlines()[-1])
    assert result["1"][0] is False and result["0"][0] is kernel.available()
    np.testing.assert_allclose(result["1"][1], result["0"][1], rtol=1e-5, atol=1e-6)
    np.testing.assert_allclose(result["1"][2], result["0"][2], rtol=1e-9)


def test_full_torque_for_a_whole_episode_stays_finite():
    """The default (stiffened) arm, both motors at full torque for 300 steps (3 s), the limits
    lifted: no divergence. Same signs: the arm spins up past 25 rad/s with its deflections
    within the default 10 % of a link. Opposite signs: link 2 whirls round the elbow; its
    deflection grows past the small-deformation range (the default env ends the episode
    there) but stays finite."""
    env = FlexArm2BTEnv(max_link_rate=1e6, max_deflection=1e6,
                        max_twist=1e6, energy_info=False)
    nq = env.model.nq
    lengths = np.array([link.length for link in env.model.config.links] * 2)
    for sign in ((1.0, 1.0), (1.0, -1.0)):
        env.reset(seed=0)
        fastest = deflection = 0.0
        for _ in range(300):
            obs, reward, terminated, truncated, info = env.step(np.array(sign, np.float32))
            assert not terminated and not info["diverged"]
            assert np.all(np.isfinite(obs)) and np.isfinite(reward)
            x = info["state"]
            fastest = max(fastest, abs(x[nq]), abs(x[nq] + x[nq + 1]))
            d = np.concatenate([info["deflection_inplane"], info["deflection_outplane"]])
            deflection = max(deflection, float(np.max(np.abs(d) / lengths)))
        if sign == (1.0, 1.0):
            assert fastest > 25.0 and deflection < 0.1
