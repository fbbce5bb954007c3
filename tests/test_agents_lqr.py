"""LQR and baseline policies: closed-form Riccati solutions, input checks, the arm's designs,
closed-loop behaviour on the env (suppress, small reach moves) and the SB3 predict contract."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest
import scipy.linalg
import scipy.signal

import flexarm_env  # noqa: F401 - registers the ids
from agents.baselines import PDPolicy, ZeroPolicy
from agents.bound import OptimalSuppressionPolicy
from agents.controller_config import ControllerConfig, LQRWeights, load_controller_config
from agents.envutils import privileged_state
from agents.evaluate import run_episodes
from agents.linalg import dlqe, dlqr, zoh
from agents.lqr import FullStateLQR, OutputFeedbackLQR, design_lqr
from agents.plant import operating_point
from flexarm_env.config import ConfigError
from flexarm_env.envs.settings import TASK_REWARD_SCALES, EnvSettings


def scalar_dare(a, b, q, r):
    """Positive root of ``b^2 X^2 + (r (1 - a^2) - q b^2) X - q r = 0`` (the scalar DARE)."""
    p = r * (1.0 - a * a) - q * b * b
    return (-p + math.sqrt(p * p + 4.0 * b * b * q * r)) / (2.0 * b * b)


# ---------------------------------------------------------------------------- Riccati
@pytest.mark.parametrize("a, b, q, r", [(1.0, 1.0, 1.0, 1.0), (1.5, 0.5, 2.0, 0.1),
                                        (0.9, 2.0, 1e-3, 10.0), (-1.2, 1.0, 1.0, 1.0)])
def test_dlqr_matches_the_closed_form_scalar_solution(a, b, q, r):
    K, X, E = dlqr([[a]], [[b]], [[q]], [[r]])
    x = scalar_dare(a, b, q, r)
    assert X[0, 0] == pytest.approx(x, rel=1e-10)
    assert K[0, 0] == pytest.approx(a * b * x / (b * b * x + r), rel=1e-10)
    assert E[0] == pytest.approx(a - b * K[0, 0], rel=1e-10)
    assert abs(E[0]) < 1.0


def test_dlqr_golden_ratio_and_cross_term():
    K, X, _ = dlqr([[1.0]], [[1.0]], [[1.0]], [[1.0]])
    assert X[0, 0] == pytest.approx((1 + math.sqrt(5)) / 2, rel=1e-12)
    # A cross term N is the same problem with A - B R^-1 N^T and Q - N R^-1 N^T.
    rng = np.random.default_rng(0)
    A = rng.normal(size=(4, 4))
    B = rng.normal(size=(4, 2))
    N = 0.1 * rng.normal(size=(4, 2))
    Q, R = np.eye(4), np.eye(2)
    K, X, E = dlqr(A, B, Q, R, N)
    K2, X2, _ = dlqr(A - B @ N.T, B, Q - N @ N.T, R)
    np.testing.assert_allclose(X, X2, rtol=1e-8, atol=1e-10)
    np.testing.assert_allclose(K, K2 + N.T, rtol=1e-8, atol=1e-10)
    assert np.all(np.abs(E) < 1.0)


@pytest.mark.parametrize("a, c, w, v", [(1.0, 1.0, 1.0, 1.0), (1.3, 0.7, 0.5, 2.0)])
def test_dlqe_matches_the_dual_scalar_solution(a, c, w, v):
    L, P, E = dlqe([[a]], [[1.0]], [[c]], [[w]], [[v]])
    p = scalar_dare(a, c, w, v)
    assert P[0, 0] == pytest.approx(p, rel=1e-10)
    assert L[0, 0] == pytest.approx(p * c / (c * c * p + v), rel=1e-10)
    assert E[0] == pytest.approx((1 - L[0, 0] * c) * a, rel=1e-10)
    assert abs(E[0]) < 1.0


@pytest.mark.parametrize("args, words", [
    (([[1.0, 0.0]], [[1.0]], [[1.0]], [[1.0]]), "A must be square"),
    (([[1.0]], [[1.0], [1.0]], [[1.0]], [[1.0]]), "B must have 1 rows"),
    ((np.eye(2), np.ones((2, 1)), np.eye(3), [[1.0]]), "Q must have shape (2, 2)"),
    ((np.eye(2), np.ones((2, 1)), [[1.0, 1.0], [0.0, 1.0]], [[1.0]]), "Q must be symmetric"),
    ((np.eye(2), np.ones((2, 1)), [[1.0, 0.0], [0.0, -1.0]], [[1.0]]),
     "Q must be positive semi-definite"),
    ((np.eye(2), np.ones((2, 1)), np.eye(2), [[0.0]]), "R must be positive definite"),
    ((np.eye(2), np.ones((2, 1)), np.eye(2), [[np.nan]]), "R has NaN"),
    ((np.eye(2), np.zeros((2, 1)), np.eye(2), [[1.0]]), "no stabilising solution"),
])
def test_dlqr_rejects_bad_input_with_a_clear_message(args, words):
    with pytest.raises(ValueError, match=words.replace("(", r"\(").replace(")", r"\)")):
        dlqr(*args)


@pytest.mark.parametrize("env_id, theta, scipy_outcomes, scipy_fails", [
    # scipy itself: its balanced solver succeeds on this design since the geometric
    # stiffening (before it, it failed and scipy without balancing succeeded; on the clamped
    # basis both failed): whether it fails turns on round-off
    ("FlexArm2BT-v0", (0.0, 0.5), ["ok"], False),
    # the doubling algorithm, with scipy made to fail on the same designs (whether scipy's
    # balanced solver fails on the 2B design also turns on round-off: it did until the tip
    # kinematics' round-off changed with the one-source kernel)
    ("FlexArm2BT-v0", (0.0, 0.5), ["ValueError", "ValueError"], True),
    ("FlexArm2B-v0", (0.0, 1.25), ["ValueError", "ValueError"], True),
])
def test_riccati_fallbacks_solve_the_arms_suppress_designs_where_scipy_fails(
        monkeypatch, env_id, theta, scipy_outcomes, scipy_fails):
    # Where scipy.linalg.solve_discrete_are fails on these arms' own suppress designs (by
    # itself or made to), the fallbacks of agents.linalg still give a stabilising solution.
    outcomes = []
    solve = scipy.linalg.solve_discrete_are

    def recorded(*args, **kwargs):
        try:
            if scipy_fails:
                raise ValueError("made to fail")
            X = solve(*args, **kwargs)
        except ValueError:
            outcomes.append("ValueError")
            raise
        outcomes.append("ok")
        return X

    monkeypatch.setattr(scipy.linalg, "solve_discrete_are", recorded)
    env = gym.make(env_id, task="suppress")
    u = env.unwrapped
    weights = load_controller_config(env_id).weights_for("suppress")
    sol = design_lqr(u.model, theta, u.dt, u.torque_limits, weights)
    env.close()
    assert outcomes == scipy_outcomes
    assert sol.spectral_radius < 1.0
    G = sol.Bd.T @ sol.X @ sol.Ad
    residual = (sol.Ad.T @ sol.X @ sol.Ad - sol.X
                - G.T @ np.linalg.solve(sol.Bd.T @ sol.X @ sol.Bd + sol.R, G) + sol.Q)
    assert np.max(np.abs(residual)) < 1e-6 * np.max(np.abs(sol.X))


def test_zoh_matches_scipy_cont2discrete():
    rng = np.random.default_rng(1)
    A = rng.normal(size=(5, 5))
    B = rng.normal(size=(5, 2))
    Ad, Bd = zoh(A, B, 0.05)
    ref = scipy.signal.cont2discrete((A, B, np.eye(5), np.zeros((5, 2))), 0.05, method="zoh")
    np.testing.assert_allclose(Ad, ref[0], rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(Bd, ref[1], rtol=1e-10, atol=1e-12)
    with pytest.raises(ValueError, match="dt must be a positive"):
        zoh(A, B, 0.0)


# ---------------------------------------------------------------------------- the arm
def test_operating_point_is_an_equilibrium(reach_env):
    model = reach_env.unwrapped.model
    point = operating_point(model, [0.4, 1.2])
    assert np.max(np.abs(model.rhs(point.state, point.torque))) < 1e-9
    assert np.all(point.state[model.nq:] == 0.0)
    # Gravity is out of plane: link 2's weight twists link 1 and needs no joint-1 torque.
    assert abs(point.torque[0]) < 1e-9


@pytest.mark.parametrize("theta", [(0.0, 0.0), (0.4, 1.2), (-2.5, -2.0), (3.0, 0.3)])
def test_closed_loop_eigenvalues_inside_the_unit_circle(reach_env, controller_config, theta):
    u = reach_env.unwrapped
    sol = design_lqr(u.model, theta, u.dt, u.torque_limits, controller_config.weights)
    assert sol.K.shape == (2, u.model.nx)
    assert np.all(np.abs(sol.eigenvalues) < 1.0)
    np.testing.assert_allclose(np.sort(np.abs(sol.eigenvalues)),
                               np.sort(np.abs(np.linalg.eigvals(sol.Ad - sol.Bd @ sol.K))),
                               rtol=1e-8)


def test_designs_are_cached_per_target_and_relinearised_for_a_new_one(reach_env,
                                                                       controller_config):
    policy = FullStateLQR.from_env(reach_env, controller_config)
    a = policy.solution([0.1, 0.5])
    assert policy.solution([0.1, 0.5]) is a
    assert policy.solution([0.1 + 2 * np.pi, 0.5]) is a  # angles are wrapped
    b = policy.solution([0.1, 1.5])
    assert b is not a and not np.allclose(a.K, b.K)


def test_predict_contract_and_saturation(reach_env, controller_config):
    policy = FullStateLQR.from_env(reach_env, controller_config)
    obs, _ = reach_env.reset(seed=3)
    actions, state = policy.predict(obs, state=None, episode_start=np.array([True]))
    assert actions.shape == (2,) and actions.dtype == np.float32 and state is None
    # A large error saturates at the torque limits.
    u = reach_env.unwrapped
    sol = policy.solution(u.target)
    far = sol.point.state.copy()
    far[0] += 1.0
    assert np.all(np.abs(policy.act(far[None], u.target[None])) <= 1.0)
    assert np.max(np.abs(policy.act(far[None], u.target[None]))) == 1.0
    for p in (ZeroPolicy(), PDPolicy.from_env(reach_env, controller_config)):
        a, _ = p.predict(np.stack([obs, obs]))
        assert a.shape == (2, 2) and a.dtype == np.float32 and np.all(np.abs(a) <= 1.0)


def test_controller_config_errors_name_the_problem(tmp_path):
    with pytest.raises(ConfigError, match="no entry for env id 'Nope-v0'"):
        load_controller_config("Nope-v0")
    bad = tmp_path / "lqr.yaml"
    bad.write_text("FlexArm2BT-v0:\n  weights: {tip: -1.0}\n")
    with pytest.raises(ConfigError, match=r"FlexArm2BT-v0.weights.tip must be > 0"):
        load_controller_config("FlexArm2BT-v0", bad)
    bad.write_text("FlexArm2BT-v0:\n  weights: {tipp: 1.0}\n")
    with pytest.raises(ConfigError, match="tipp"):
        load_controller_config("FlexArm2BT-v0", bad)
    assert isinstance(LQRWeights(), LQRWeights) and isinstance(ControllerConfig(),
                                                               ControllerConfig)


# ---------------------------------------------------------------------------- closed loop
@pytest.fixture(scope="module")
def suppress_runs(controller_config):
    venv = gym.make_vec("FlexArm2BT-v0", num_envs=8, vectorization_mode="vector_entry_point",
                        task="suppress")
    runs = {}
    config = controller_config
    for name, policy in (("zero", ZeroPolicy()), ("lqr", FullStateLQR.from_env(venv, config)),
                         ("lqr-output", OutputFeedbackLQR.from_env(venv, config)),
                         ("pd", PDPolicy.from_env(venv, config))):
        runs[name], _ = run_episodes(policy, venv, seed=0)
    venv.close()
    return runs


def _rms(rows):
    return math.sqrt(np.mean([r["rms_tip_deflection"] ** 2 for r in rows]))


def test_suppress_reward_deflection_term_ranks_policies_by_their_vibration(suppress_runs):
    """The suppress reward's deflection term orders zero torque, PD and LQR as their RMS tip
    deflection does. With the observation scales as reward scales (20 mm in plane, 0.5 mm out
    of plane) it did not: zero torque scored best (-0.53 against -0.58 over 20 episodes),
    because the 40-fold smaller out-of-plane scale and the twist outweighed the in-plane
    vibration that the controllers remove."""
    scales = TASK_REWARD_SCALES["suppress"]
    weight = EnvSettings().deflection_weight
    names = ("zero", "pd", "lqr")
    rms = [_rms(suppress_runs[n]) for n in names]
    cost = [-np.mean([r["return_terms"]["deflection"] for r in suppress_runs[n]])
            for n in names]
    assert rms[0] > rms[1] > rms[2], rms
    assert cost[0] > cost[1] > cost[2], cost
    # The term is the bending, w |d|^2 / s^2 with d the four tip deflections in metres (what
    # the RMS metric squares), plus the twists, which no policy reaches: the twist part is
    # within 15 % across the three (measured over 20 episodes: 0.38, 0.36, 0.36).
    twist = []
    for n in names:
        rows = suppress_runs[n]
        bending = [weight * r["rms_tip_deflection"] ** 2 * r["length"] / scales.deflection ** 2
                   for r in rows]
        rest = [-r["return_terms"]["deflection"] - b for r, b in zip(rows, bending, strict=True)]
        assert min(rest) >= -1e-9 * max(bending)
        twist.append(np.mean(rest))
    assert max(twist) < 1.15 * min(twist), twist


def test_lqr_suppresses_vibration_against_zero_torque(suppress_runs):
    zero, lqr = _rms(suppress_runs["zero"]), _rms(suppress_runs["lqr"])
    assert zero / lqr >= SUPPRESS_RATIO, (zero, lqr)
    assert not any(r["terminated"] for r in suppress_runs["lqr"])


@pytest.fixture(scope="module")
def suppress_optimum(controller_config):
    """The torque-limited optimum (agents/bound.py) of each of suppress_runs' episodes, and its
    torques replayed on the nonlinear env."""
    venv = gym.make_vec("FlexArm2BT-v0", num_envs=8, vectorization_mode="vector_entry_point",
                        task="suppress")
    venv.reset(seed=0)
    states, _ = privileged_state(venv)
    policy = OptimalSuppressionPolicy.from_env(venv)
    plans = [policy.plan(x) for x in states]
    rows, _ = run_episodes(policy, venv, seed=0)
    venv.close()
    return plans, rows


def _mean_rms(rows):
    return float(np.mean([r["rms_tip_deflection"] for r in rows]))


def test_fivefold_suppression_is_beyond_any_torque_limited_controller(suppress_runs,
                                                                      suppress_optimum):
    """A fivefold cut of the RMS tip deflection against zero torque is out of reach: on these
    episodes no controller within the torque limits reaches it over the episodes' mean square
    (as ``_rms``); over their mean RMS (as the evaluation table) only the exact optimum does,
    on the linearised model.

    The optimum over every torque sequence on the linearised model, planned from the initial
    state (the system is deterministic, so no feedback does better), measured: 4.55x (mean
    square) and 5.01x (mean RMS) on the linearised model, 4.35x and 4.83x when its torques run
    open loop on the nonlinear env. The linearisation is checked against the nonlinear runs.
    """
    plans, replay = suppress_optimum
    assert all(p.status in (1, 2, 3) for p in plans)
    zero = suppress_runs["zero"]
    # Linearised zero-torque response against the nonlinear one (measured 0.3 % apart) and the
    # optimum's predicted RMS against its nonlinear replay (measured 4.3 %: the plan saturates
    # the elbow, the largest joint motion of any policy here).
    assert math.sqrt(np.mean([p.free_mean_square for p in plans])) == pytest.approx(
        _rms(zero), rel=0.02)
    assert math.sqrt(np.mean([p.mean_square for p in plans])) == pytest.approx(
        _rms(replay), rel=0.08)
    assert not any(r["terminated"] for r in replay)
    linear = math.sqrt(sum(p.free_mean_square for p in plans)
                       / sum(p.mean_square for p in plans))
    assert linear < 5.0 and _rms(zero) / _rms(replay) < 5.0
    assert _mean_rms(zero) / _mean_rms(replay) < 5.0


def test_lqr_gets_most_of_the_reduction_the_torque_limits_allow(suppress_runs,
                                                                suppress_optimum):
    _, replay = suppress_optimum
    zero = _rms(suppress_runs["zero"])
    lqr, best = zero / _rms(suppress_runs["lqr"]), zero / _rms(replay)
    # Measured: LQR 3.70x, the replayed optimum 4.27x (LQR at 87 % of it; 92 % on the clamped
    # basis before 2026-12-17, with the same weights, which were tuned on it). Asserted with
    # the same margin as then. A feedback law cannot beat the optimum by more than the
    # linearisation error.
    assert 0.83 * best <= lqr <= 1.05 * best, (lqr, best)


def test_output_feedback_lqr_stays_stable_and_suppresses(suppress_runs, reach_env,
                                                          controller_config):
    rows = suppress_runs["lqr-output"]
    assert not any(r["terminated"] for r in rows)
    assert _rms(suppress_runs["zero"]) / _rms(rows) >= SUPPRESS_RATIO_OUTPUT
    policy = OutputFeedbackLQR.from_env(reach_env, controller_config)
    kf = policy.kalman([0.4, 1.2])
    assert np.all(np.abs(kf.eigenvalues) < 1.0)
    assert np.all(np.abs(kf.controller_eigenvalues) < 1.0)


@pytest.mark.parametrize("cls", [FullStateLQR, OutputFeedbackLQR])
def test_lqr_settles_on_small_reach_moves(cls, controller_config):
    env = gym.make("FlexArm2BT-v0", task="reach")
    policy = cls.from_env(env, controller_config)
    for k, (start, target) in enumerate([((0.3, 0.8), (0.45, 0.7)), ((-1.0, -1.5),
                                                                     (-1.1, -1.35))]):
        obs, info = env.reset(seed=k, options={"start_theta": start, "target_theta": target})
        state, start_flag = None, True
        errors = []
        for _ in range(300):
            action, state = policy.predict(obs, state, np.array([start_flag]))
            start_flag = False
            obs, _, terminated, truncated, info = env.step(action)
            errors.append(info["tip_error"])
            assert not terminated
        assert info["is_success"], (cls.__name__, k, info["tip_error"])
        assert max(errors[-50:]) < env.unwrapped.settings.success_tolerance
    env.close()


@pytest.mark.parametrize("seed", [1011, 1024])
def test_output_feedback_estimate_holds_on_large_reach_moves(controller_config, seed):
    """Moves of 2-3 rad, on which the filter fed every observation entry lost the joint
    angles (measured 2.9-3.0 rad of estimate error) and the arm hit the link-rate limit
    within 0.45 s. On the filtered entries the estimate stays within 0.12 rad (measured
    0.097 and 0.116) and the move ends in success."""
    env = gym.make("FlexArm2BT-v0", task="reach")
    policy = OutputFeedbackLQR.from_env(env, controller_config)
    obs, info = env.reset(seed=seed)
    memory, start, worst = None, True, 0.0
    for _ in range(300):
        action, memory = policy.predict(obs, memory, np.array([start]))
        start = False
        states, _ = privileged_state(env)
        error = np.remainder(memory[0, :2] - states[0, :2] + np.pi, 2 * np.pi) - np.pi
        worst = max(worst, float(np.max(np.abs(error))))
        obs, _, terminated, truncated, info = env.step(action)
        assert not terminated
        if truncated:
            break
    assert info["is_success"] and worst < 0.2, (info["tip_error"], worst)
    env.close()


@pytest.mark.parametrize("theta", [(0.0, 0.0), (0.4, 1.2), (-2.5, -2.0), (3.0, 0.3)])
def test_sampled_pd_loop_is_stable(reach_env, controller_config, theta):
    """The PD's linearised loop, sampled at the control period, has every eigenvalue inside
    the unit circle (with the earlier damping ratio 1.5 one sat at |z| = 1.11)."""
    u = reach_env.unwrapped
    sol = design_lqr(u.model, theta, u.dt, u.torque_limits, controller_config.weights)
    policy = PDPolicy.from_env(reach_env, controller_config)
    _, kp, kd = policy._design(np.asarray(theta, dtype=float))
    nq = u.model.layout.nq
    K = np.zeros((2, 2 * nq))
    K[[0, 1], [0, 1]] = kp
    K[[0, 1], [nq, nq + 1]] = kd
    assert np.max(np.abs(np.linalg.eigvals(sol.Ad - sol.Bd @ K))) < 1.0


def test_kalman_noise_is_chosen_per_task(controller_config):
    config = controller_config
    assert config.kalman_for("suppress") is config.suppress_kalman is not None
    assert config.kalman_for("reach") is config.kalman is config.kalman_for(None)
    assert config.kalman.observation < config.suppress_kalman.observation


#: Reduction of the RMS tip deflection by the full-state LQR against zero torque (measured
#: 3.99x on these episodes). A fivefold cut is out of reach of every controller within the
#: torque limits here (the torque-limited optimum is 4.35x, see
#: test_fivefold_suppression_is_beyond_any_torque_limited_controller and docs/results.md).
SUPPRESS_RATIO = 3.5
#: What the output-feedback variant must at least reach (it must above all stay stable).
SUPPRESS_RATIO_OUTPUT = 2.0  # measured 3.02: the filter starts without the rates


def test_docstring_examples():
    import doctest

    import agents.linalg

    result = doctest.testmod(agents.linalg)
    assert result.attempted >= 3 and result.failed == 0
