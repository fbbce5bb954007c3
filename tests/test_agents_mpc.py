"""Linear MPC (agents/mpc.py): the condensed QP against a direct simulation of the linear
model, equality with LQR where the limits are inactive, actions within the limits for any
state, determinism, the LQR fallback on a failed solve, output-feedback MPC on small reach
moves, and its configuration file."""

from __future__ import annotations

import dataclasses
import json

import gymnasium as gym
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import flexarm_env  # noqa: F401 - registers the ids
from agents.controller_config import load_controller_config
from agents.evaluate import evaluate, parse_policy, run_episodes
from agents.mpc import (
    MPCConfig,
    MPCPolicy,
    OutputFeedbackMPC,
    load_mpc_config,
    validity_constraints,
)
from agents.report import markdown_table
from flexarm_env.config import ConfigError

ENV_ID = "FlexArm2BT-v0"


@pytest.fixture(scope="module")
def env():
    env = gym.make(ENV_ID, task="reach")
    env.reset(seed=0)
    yield env
    env.close()


@pytest.fixture(scope="module")
def config():
    return load_controller_config(ENV_ID)


@pytest.fixture(scope="module")
def mpc_config():
    return load_mpc_config(ENV_ID)


@pytest.fixture(scope="module")
def policy(env, config, mpc_config):
    return MPCPolicy.from_env(env, config, mpc_config)


def _wrap(a):
    return np.remainder(a + np.pi, 2 * np.pi) - np.pi


def test_condensed_cost_equals_the_simulated_linear_model(env, policy):
    """Away from the target (an LTV operating point), the QP's objective of any action
    sequence equals the cost of simulating the linearised plant about that point directly:
    ``x+ - x_c = Ad (x - x_c) + Bd (tau - tau_c)``, its weights on ``e = x - x*`` with its
    Riccati solution as terminal weight. Both in float64 from the same matrices: 1e-9
    relative."""
    law = policy.law
    target = np.array([0.4, 1.1])
    lqr = policy.solution(target)
    state = lqr.point.state.copy()
    state[:2] = [-0.5, 0.23]  # far from the target: plans on the grid point theta2 = 0.2
    qp = law.qp(state[:2], target)
    plant = qp.plant
    np.testing.assert_allclose(plant.point.theta, [0.0, 0.2], atol=1e-12)
    H, limits = law.horizon, law.limits
    e0 = state - lqr.point.state
    e0[:2] = _wrap(e0[:2])

    Cz, zmax = validity_constraints(policy.model, env.unwrapped.settings.max_link_rate,
                                    [0.05, 0.05])

    def simulate(a):
        x, J, z = state.copy(), 0.0, []
        for k in range(H):
            tau = limits * a[2 * k: 2 * k + 2]
            J += (tau - lqr.point.torque) @ plant.R @ (tau - lqr.point.torque)
            x = plant.point.state + plant.Ad @ (x - plant.point.state) + plant.Bd @ (
                tau - plant.point.torque)
            e = x - lqr.point.state
            e[:2] = _wrap(e[:2])
            J += e @ (plant.X if k == H - 1 else plant.Q) @ e
            z.append(Cz @ x / zmax)
        return J, np.concatenate(z)

    w = qp.offset(lqr)
    q = qp.linear_term(e0, w, lqr)
    z_free = qp.Ze @ e0 + qp.Zw @ w + np.tile(Cz @ lqr.point.state / zmax, H)
    rng = np.random.default_rng(0)
    base, _ = simulate(np.zeros(2 * H))
    for _ in range(3):
        a = rng.uniform(-1, 1, 2 * H)
        J, z = simulate(a)
        assert 0.5 * a @ qp.P @ a + q @ a == pytest.approx(0.5 * qp.scale * (J - base),
                                                           rel=1e-9)
        np.testing.assert_allclose(qp.Ge @ a + z_free, z, rtol=1e-9, atol=1e-12)


@pytest.mark.parametrize("target", [(0.3, 1.2), (-2.0, -0.4), (1.0, 2.4)])
def test_first_action_equals_lqr_where_the_limits_are_inactive(policy, target):
    """Near the target MPC plans on LQR's plant with LQR's cost-to-go as terminal cost, so
    with no active limit its first action is LQR's. OSQP's polishing returns the exact
    minimiser on the active set (measured 4e-13 of the torque limit); the test allows
    1e-9."""
    rng = np.random.default_rng(1)
    target = np.array(target)
    lqr = policy.solution(target)
    for _ in range(5):
        x = lqr.point.state.copy()
        x[:2] += rng.normal(0.0, 0.002, 2)
        x[policy.nq: policy.nq + 2] += rng.normal(0.0, 0.01, 2)
        tau_lqr = lqr.point.torque - lqr.K @ (x - lqr.point.state)
        assert np.all(np.abs(tau_lqr) < 0.9 * policy.torque_limits)
        policy.law.reset(0)
        tau_mpc = policy.law.torque(0, x, target)
        np.testing.assert_allclose(tau_mpc / policy.torque_limits,
                                   tau_lqr / policy.torque_limits, atol=1e-9)


def test_mpc_saturates_where_lqr_would_exceed_the_limits(policy):
    """A 1.5 rad error asks LQR for more than the limits; MPC's first action is at a limit
    and differs from the clipped LQR action (it plans the saturation)."""
    target = np.array([0.0, 0.5])
    lqr = policy.solution(target)
    x = lqr.point.state.copy()
    x[0] -= 1.5
    tau_lqr = lqr.point.torque - lqr.K @ (x - lqr.point.state)
    assert np.any(np.abs(tau_lqr) > policy.torque_limits)
    policy.law.reset(0)
    a = policy.law.torque(0, x, target) / policy.torque_limits
    assert np.max(np.abs(a)) == pytest.approx(1.0, abs=1e-6)


@settings(max_examples=25, deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(theta=st.tuples(st.floats(-3.2, 3.2), st.floats(-2.6, 2.6)),
       target=st.tuples(st.floats(-3.2, 3.2), st.floats(-2.5, 2.5)),
       rates=st.tuples(st.floats(-12.0, 12.0), st.floats(-12.0, 12.0)),
       elastic=st.floats(-1.0, 1.0), seed=st.integers(0, 2**16))
def test_actions_within_the_limits_for_any_state(policy, theta, target, rates, elastic, seed):
    rng = np.random.default_rng(seed)
    lqr = policy.solution(np.array(target))
    x = lqr.point.state.copy()
    x[:2] = theta
    nq = policy.nq
    x[2:nq] += elastic * rng.normal(0.0, 1e-2, nq - 2) * np.abs(lqr.point.state[2:nq]).max()
    x[nq: nq + 2] = rates
    policy.law.reset(0)
    tau = policy.law.torque(0, x, np.array(target))
    assert np.all(np.isfinite(tau))
    assert np.all(np.abs(tau) <= policy.torque_limits * (1 + 1e-12))


def test_state_constraints_keep_a_large_move_within_the_link_rate_limit(config, mpc_config):
    """A 3.6 rad move of joint 1 with joint 2 swinging 3 rad, with the link-rate limit at
    10 rad/s (the default 40 is a backstop the motors do not reach): without state
    constraints MPC drives link 2 past it, with them the link rates stay within it."""
    env = gym.make(ENV_ID, task="reach", max_link_rate=10.0)
    peaks = {}
    for margin in (None, mpc_config.constraint_margin):
        policy = MPCPolicy.from_env(env, config,
                                    dataclasses.replace(mpc_config, constraint_margin=margin))
        obs, _ = env.reset(seed=0, options={"start_theta": (-2.69, 1.58),
                                            "target_theta": (0.90, -1.52)})
        peak, start = 0.0, True
        for _ in range(100):
            action, _ = policy.predict(obs, None, np.array([start]))
            start = False
            obs, _, terminated, _, _ = env.step(action)
            rates = env.unwrapped.get_state()[policy.nq: policy.nq + 2]
            peak = max(peak, abs(rates[0]), abs(rates[0] + rates[1]))
            if terminated:
                break
        peaks[margin] = peak
    limit = env.unwrapped.settings.max_link_rate
    assert peaks[None] > limit
    assert peaks[mpc_config.constraint_margin] < limit
    env.close()


def test_deterministic_given_the_seed(config, mpc_config):
    """Two runs of the same seeded episodes give identical rows; so does a run after the
    same policy object has run other episodes (the warm start is per episode)."""
    venv = gym.make_vec(ENV_ID, num_envs=3, vectorization_mode="vector_entry_point")
    policy = MPCPolicy.from_env(venv, config, mpc_config)
    first, _ = run_episodes(policy, venv, seed=5)
    run_episodes(policy, venv, seed=77)
    again, _ = run_episodes(policy, venv, seed=5)
    fresh, _ = run_episodes(MPCPolicy.from_env(venv, config, mpc_config), venv, seed=5)
    assert first == again == fresh
    venv.close()


def test_failed_solve_falls_back_to_saturated_lqr(env, config, mpc_config):
    """With one OSQP iteration allowed every solve fails: the action is the saturated LQR
    action and is counted; a solver returning NaN takes the same path."""
    failing = dataclasses.replace(mpc_config, solver=dataclasses.replace(mpc_config.solver,
                                                                         max_iter=1))
    policy = MPCPolicy.from_env(env, config, failing)
    target = np.array([0.2, -0.7])
    lqr = policy.solution(target)
    x = lqr.point.state.copy()
    x[0] += 0.8
    tau = policy.law.torque(0, x, target)
    expected = np.clip(lqr.point.torque - lqr.K @ (x - lqr.point.state),
                       -policy.torque_limits, policy.torque_limits)
    np.testing.assert_allclose(tau, expected, rtol=0, atol=1e-12)  # angle wrapping round-off
    assert policy.law.fallbacks == 1 and policy.law.solves == 1

    policy = MPCPolicy.from_env(env, config, mpc_config)
    qp = policy.law.qp(x[:2], target)

    class NaNResult:
        def __init__(self, result):
            self.info, self.y = result.info, result.y
            self.x = np.full_like(result.x, np.nan)

    solve = qp.solver.solve
    qp.solver.solve = lambda **kwargs: NaNResult(solve(**kwargs))
    tau = policy.law.torque(0, x, target)
    np.testing.assert_allclose(tau, expected, rtol=0, atol=1e-12)
    assert policy.law.fallbacks == 1


@pytest.mark.parametrize("start, target", [((0.3, 0.8), (0.45, 0.7)),
                                           ((-1.0, -1.5), (-1.1, -1.35))])
def test_output_feedback_mpc_settles_on_small_reach_moves(config, mpc_config, start, target):
    env = gym.make(ENV_ID, task="reach")
    policy = OutputFeedbackMPC.from_env(env, config, mpc=mpc_config)
    obs, info = env.reset(seed=3, options={"start_theta": start, "target_theta": target})
    memory, start_flag, errors = None, True, []
    for _ in range(300):
        action, memory = policy.predict(obs, memory, np.array([start_flag]))
        start_flag = False
        assert np.all(np.abs(action) <= 1.0)
        obs, _, terminated, truncated, info = env.step(action)
        errors.append(info["tip_error"])
        assert not terminated
    assert info["is_success"]
    assert max(errors[-50:]) < env.unwrapped.settings.success_tolerance
    assert policy.law.fallbacks == 0
    env.close()


def test_shipped_config_loads_and_errors_name_the_key(tmp_path):
    cfg = load_mpc_config(ENV_ID)
    assert isinstance(cfg, MPCConfig) and cfg.horizon >= 1
    assert load_mpc_config("FlexArm2B-v0") == cfg
    bad = tmp_path / "mpc.yaml"
    bad.write_text(f"{ENV_ID}:\n  horizon: 0\n")
    with pytest.raises(ConfigError, match="horizon"):
        load_mpc_config(ENV_ID, bad)
    bad.write_text(f"{ENV_ID}:\n  horizn: 30\n")
    with pytest.raises(ConfigError, match="horizn"):
        load_mpc_config(ENV_ID, bad)
    with pytest.raises(ConfigError, match="Nope-v0"):
        load_mpc_config("Nope-v0")


def test_evaluate_reports_mpc_time_per_action_and_fallbacks():
    results, _ = evaluate([parse_policy("mpc"), parse_policy("mpc-output"),
                           parse_policy("zero")], ENV_ID, task="suppress", episodes=2,
                          seed=11, verbose=False)
    for name in ("mpc", "mpc-output"):
        timing = results["policies"][name]["timing"]
        assert timing["solves"] == 2 * 300 and timing["fallbacks"] == 0
        assert timing["action_time_source"] == "per arm"
        assert 0 < timing["action_time_median_ms"] <= timing["action_time_p99_ms"]
    zero = results["policies"]["zero"]["timing"]
    assert zero["action_time_source"] == "per call / arms" and "fallbacks" not in zero
    table = markdown_table(results)
    assert "Time/action [ms]" in table.splitlines()[0]
    assert json.loads(json.dumps(results, allow_nan=False)) == results
