"""The torque-limited suppression bound (agents/bound.py): prediction matrices against a direct
simulation, the metric map against the nonlinear kinematics, and optimality of the solution
(no feasible torque sequence does better; the KKT conditions hold)."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import flexarm_env  # noqa: F401 - registers the ids
from agents.bound import (
    OptimalSuppressionPolicy,
    deflection_metric_map,
    optimal_suppression,
    prediction_matrices,
)
from agents.envutils import privileged_state
from agents.lqr import design_lqr
from agents.plant import operating_point
from flexarm_env.dynamics.kinematics import tip_deflections


def test_prediction_matrices_match_a_direct_simulation():
    rng = np.random.default_rng(0)
    nx, m, p, H = 5, 2, 3, 12
    Ad = 0.3 * rng.normal(size=(nx, nx))
    Bd = rng.normal(size=(nx, m))
    C = rng.normal(size=(p, nx))
    x0 = rng.normal(size=nx)
    u = rng.normal(size=(H, m))
    F, G = prediction_matrices(Ad, Bd, C, H)
    x = x0.copy()
    y = []
    for k in range(H):
        x = Ad @ x + Bd @ u[k]
        y.append(C @ x)
    np.testing.assert_allclose(np.einsum("kpx,x->kp", F, x0).reshape(-1) + G @ u.reshape(-1),
                               np.concatenate(y), rtol=1e-12, atol=1e-12)
    with pytest.raises(ValueError, match="horizon must be at least 1"):
        prediction_matrices(Ad, Bd, C, 0)


@pytest.fixture(scope="module")
def arm(suppress_env):
    u = suppress_env.unwrapped
    return u.model, u.dt, np.asarray(u.torque_limits, dtype=float)


def _metric(model, q):
    """The four tip deflections minus the quasi-static ones at q's own joint angles."""
    d = tip_deflections(model, q)
    s = tip_deflections(model, model.static_equilibrium(q[:2]))
    return np.concatenate([np.ravel(d.inplane) - np.ravel(s.inplane),
                           np.ravel(d.outplane) - np.ravel(s.outplane)])


def test_metric_map_is_the_derivative_of_the_nonlinear_metric(arm):
    model = arm[0]
    theta = np.array([0.4, 1.2])
    Cm = deflection_metric_map(model, theta)
    q_star = operating_point(model, theta).state[: model.layout.nq]
    rng = np.random.default_rng(1)
    dq = rng.normal(size=q_star.size) * np.r_[1e-2, 1e-2, np.full(q_star.size - 2, 1e-4)]
    h = 1e-3
    reference = (_metric(model, q_star + h * dq) - _metric(model, q_star - h * dq)) / (2 * h)
    # Central differences of a smooth map: error O(h^2) relative to the derivative.
    np.testing.assert_allclose(Cm[:, : q_star.size] @ dq, reference, rtol=1e-5,
                               atol=1e-7 * np.max(np.abs(reference)))
    # The joint-angle columns hold the moving quasi-static shape: not zero at theta2 != 0.
    assert np.max(np.abs(Cm[:, 1])) > 0.0
    assert np.all(Cm[:, model.layout.nq:] == 0.0)  # deflections do not depend on rates


@pytest.fixture(scope="module")
def episode(arm, controller_config):
    model, dt, limits = arm
    venv = gym.make_vec("FlexArm2BT-v0", num_envs=1, vectorization_mode="vector_entry_point",
                        task="suppress")
    venv.reset(seed=3)
    states, targets = privileged_state(venv)
    x0, theta = states[0], targets[0]
    venv.close()
    weights = controller_config.weights_for("suppress")
    lqr = design_lqr(model, theta, dt, limits, weights)
    return lqr, x0, optimal_suppression(model, lqr, x0, limits, horizon=60)


def _linear_mean_square(model, lqr, x0, limits, actions):
    """Mean |y|^2 of an action sequence on the linearised model, simulated step by step."""
    Cm = deflection_metric_map(model, lqr.point.theta)
    dx = x0 - lqr.point.state
    total = 0.0
    for a in actions:
        dx = lqr.Ad @ dx + lqr.Bd @ (limits * a - lqr.point.torque)
        total += float(np.sum((Cm @ dx) ** 2))
    return total / len(actions)


def test_no_feasible_torque_sequence_beats_the_optimum(arm, episode):
    model, _, limits = arm
    lqr, x0, opt = episode
    assert opt.status in (1, 2, 3)
    assert np.all(np.abs(opt.actions) <= 1.0 + 1e-12)
    H = opt.actions.shape[0]
    # The optimum's own prediction, re-simulated step by step.
    assert _linear_mean_square(model, lqr, x0, limits, opt.actions) == pytest.approx(
        opt.mean_square, rel=1e-9)
    assert _linear_mean_square(model, lqr, x0, limits, np.zeros((H, 2))) == pytest.approx(
        opt.free_mean_square, rel=1e-9)
    rng = np.random.default_rng(2)
    candidates = [np.zeros((H, 2)), np.sign(rng.normal(size=(H, 2))),
                  np.clip(opt.actions + 0.05 * rng.normal(size=(H, 2)), -1.0, 1.0)]
    # The saturated LQR torques along the linearised closed loop.
    dx = x0 - lqr.point.state
    lqr_actions = []
    for _ in range(H):
        a = np.clip((lqr.point.torque - lqr.K @ dx) / limits, -1.0, 1.0)
        lqr_actions.append(a)
        dx = lqr.Ad @ dx + lqr.Bd @ (limits * a - lqr.point.torque)
    candidates.append(np.array(lqr_actions))
    for actions in candidates:
        assert _linear_mean_square(model, lqr, x0, limits, actions) >= opt.mean_square
    assert opt.ratio > 1.0


def test_the_optimum_satisfies_the_kkt_conditions(arm, episode):
    model, _, limits = arm
    lqr, x0, opt = episode
    H = opt.actions.shape[0]
    # Gradient of the objective in the actions, by adjoint-free finite differences of the
    # exactly quadratic cost: g_i = (J(a + h e_i) - J(a - h e_i)) / (2 h).
    a = opt.actions.reshape(-1)
    h = 1e-4
    grad = np.empty_like(a)
    for i in range(a.size):
        e = np.zeros_like(a)
        e[i] = h
        plus = _linear_mean_square(model, lqr, x0, limits, (a + e).reshape(H, 2))
        minus = _linear_mean_square(model, lqr, x0, limits, (a - e).reshape(H, 2))
        grad[i] = (plus - minus) / (2 * h)
    scale = np.max(np.abs(grad))
    interior = np.abs(a) < 1.0 - 1e-9
    # Interior actions: zero gradient; at +1 the cost may only fall upward (g <= 0), at -1
    # only downward (g >= 0). Tolerance: the solver's (tol 1e-12 on the scaled problem).
    assert np.all(np.abs(grad[interior]) <= 1e-6 * scale)
    assert np.all(grad[a >= 1.0 - 1e-9] <= 1e-6 * scale)
    assert np.all(grad[a <= -1.0 + 1e-9] >= -1e-6 * scale)


def test_policy_replays_its_plan_and_replans_at_episode_start(arm):
    venv = gym.make_vec("FlexArm2BT-v0", num_envs=2, vectorization_mode="vector_entry_point",
                        task="suppress")
    obs, _ = venv.reset(seed=4)
    policy = OptimalSuppressionPolicy.from_env(venv)
    policy.horizon = 5
    states, _ = privileged_state(venv)
    plans = [policy.plan(x).actions for x in states]
    for k in range(7):  # past the horizon the last action is held
        actions, _ = policy.predict(obs, episode_start=np.array([k == 0, k == 0]))
        expected = np.stack([p[min(k, 4)] for p in plans]).astype(np.float32)
        np.testing.assert_array_equal(actions, expected)
        obs, *_ = venv.step(actions)
    # Arm 1 starts a new episode: only it is replanned, from its current state.
    states, _ = privileged_state(venv)
    fresh = policy.plan(states[1]).actions
    actions, _ = policy.predict(obs, episode_start=np.array([False, True]))
    np.testing.assert_array_equal(actions[0], plans[0][4].astype(np.float32))
    np.testing.assert_array_equal(actions[1], fresh[0].astype(np.float32))
    venv.close()
    reach = gym.make("FlexArm2BT-v0", task="reach")
    with pytest.raises(ValueError, match="defined on task 'suppress' only"):
        OptimalSuppressionPolicy.from_env(reach)
