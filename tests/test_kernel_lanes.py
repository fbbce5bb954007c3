"""The kernel in blocks of many lanes (SIMD across arms) against its scalar specialisation."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import flexarm_env  # noqa: F401  (registers the ids)
from flexarm_env.dynamics import kernel
from flexarm_env.dynamics.kernel import LANE_SPEEDUP, lanes_for

pytestmark = pytest.mark.skipif(not kernel.available(), reason="numba not available")

ENV_IDS = ("FlexArm2BT-v0", "FlexArm2B-v0")
BATCH = 37
#: The same operations in the same order, without fastmath: the results are bit-identical.
TOL = 0.0


def _states(env_id: str, task: str, steps: int):
    """``(states (BATCH, nx), torques (BATCH, 2), stepper)`` after ``steps`` random actions."""
    venv = gym.make_vec(env_id, num_envs=BATCH, vectorization_mode="vector_entry_point",
                        task=task)
    _, info = venv.reset(seed=0)
    rng = np.random.default_rng(1)
    for _ in range(steps):
        _, _, _, _, info = venv.step(rng.uniform(-1.0, 1.0, venv.action_space.shape))
    core = venv.unwrapped.core
    states = np.array(info["state"], dtype=float)
    torques = rng.uniform(-1.0, 1.0, (BATCH, 2)) * core.torque_limits
    stepper = core.stepper
    venv.close()
    return states, torques, stepper


@pytest.fixture(scope="module", params=[(e, t, s) for e in ENV_IDS
                                        for t, s in (("suppress", 0), ("reach", 0),
                                                     ("suppress", 6), ("reach", 6))],
                ids=lambda p: f"{p[0]}-{p[1]}-{p[2]}steps")
def case(request):
    return _states(*request.param)


def _rel(out, ref):
    return float(np.max(np.abs(out - ref)) / np.max(np.abs(ref)))


@pytest.mark.parametrize("lanes", [4, 8, 16])
def test_agrees_with_one_lane(case, lanes):
    states, torques, st = case
    for batch in sorted({1, 3, lanes, BATCH}):
        X, T = states[:batch], torques[:batch]
        ref = st.period(X, T, 1)
        out = st.period(X, T, lanes)
        assert out.shape == ref.shape
        assert np.all(np.isfinite(out))
        assert _rel(out, ref) <= TOL, (batch, _rel(out, ref))


def test_inputs_untouched(case):
    states, torques, st = case
    X0, T0 = states.copy(), torques.copy()
    ref = st.period(states, torques, 1)
    out = st.period(states, torques, 16)
    assert _rel(out, ref) <= TOL
    np.testing.assert_array_equal(states, X0)
    np.testing.assert_array_equal(torques, T0)


def test_empty_batch():
    states, torques, st = _states("FlexArm2B-v0", "suppress", 0)
    for lanes in (1, 4):
        out = st.period(states[:0], torques[:0], lanes)
        assert out.shape == (0, states.shape[1])
    with pytest.raises(ValueError, match="lanes"):
        st.period(states, torques, 0)
    assert out.shape == (0, states.shape[1])


def test_nan_path_per_lane():
    """Lanes whose mass matrix is not positive definite get NaN, the others are unaffected.

    The env's mass matrix is positive definite for every state tried, so the model is made
    marginal: link 2's modal mass ``M_uu`` scaled by 0.93 (below about 0.9135 the matrix is
    indefinite at the zero state), after which it fails for some random states and not others;
    a 1 us single-substep period keeps the passing states from drifting into failure.
    """
    states, torques, st = _states("FlexArm2BT-v0", "suppress", 0)
    p = st._params
    b2 = list(p[3])
    b2[10] = b2[10] * 0.93
    params = p[:3] + (tuple(b2),) + p[4:]
    nq = states.shape[1] // 2
    rng = np.random.default_rng(0)
    X = np.zeros((BATCH, states.shape[1]))
    X[:, :2] = rng.uniform(-3.0, 3.0, (BATCH, 2))
    X[:, 2:nq] = 0.3 * rng.standard_normal((BATCH, nq - 2))
    dt, substeps = 1e-6, 1
    ref = kernel.rk_period(X, torques, dt, substeps, st.scheme.a, st.scheme.b, params, 1)
    bad = np.isnan(ref).any(axis=1)
    if not (bad.any() and not bad.all()):
        pytest.skip(f"no mixed batch: {bad.sum()} of {BATCH} rows fail")
    for lanes in (4, 8):
        out = kernel.rk_period(X, torques, dt, substeps, st.scheme.a, st.scheme.b, params, lanes)
        np.testing.assert_array_equal(np.isnan(out), np.isnan(ref))
        ok = ~bad
        assert _rel(out[ok], ref[ok]) <= TOL


def test_nan_state_stays_in_its_lane():
    states, torques, st = _states("FlexArm2BT-v0", "suppress", 0)
    X2 = states.copy()
    X2[5, 3] = np.nan
    ref = st.period(X2, torques, 1)
    out = st.period(X2, torques, 8)
    np.testing.assert_array_equal(np.isnan(out), np.isnan(ref))
    assert np.isnan(out[5]).all() and np.isfinite(np.delete(out, 5, axis=0)).all()
    assert _rel(np.delete(out, 5, axis=0), np.delete(ref, 5, axis=0)) <= TOL


def test_fixed_stepper_runs_batches_on_lanes_bit_identically(case):
    """The stepper's choice of lanes (and its thread split from 64 arms) leaves every arm's
    result exactly what the scalar specialisation gives it alone."""
    states, torques, st = case
    X = np.concatenate([states, states[::-1]])[:70]
    T = np.concatenate([torques, torques[::-1]])[:70]
    for batch in (1, 6, 8, 37, 70):
        out = st.step(X[:batch], T[:batch])
        for row in (0, batch - 1):
            ref = st.period(X[row:row + 1], T[row:row + 1])
            np.testing.assert_array_equal(out[row:row + 1], ref)
        np.testing.assert_array_equal(
            out, st.period(X[:batch], T[:batch], 1))


@pytest.mark.parametrize("lanes", [8, 16])
@pytest.mark.parametrize("mode, width", [(kernel._RHS, None), (kernel._ENERGIES, 3),
                                         (kernel._TIPS, 9)], ids=["rhs", "energies", "tips"])
def test_other_outputs_agree_across_lanes(case, mode, width, lanes):
    """The right-hand side, energies and tip kinematics share the blocks and the source."""
    states, torques, st = case
    common = (mode, states, torques, 1e-6, 1, *kernel._NO_STEP, st._params)
    ref = kernel._run(*common, kernel.lane_tag(1))
    out = kernel._run(*common, kernel.lane_tag(lanes))
    assert out.shape == (BATCH, width or states.shape[1])
    assert np.all(np.isfinite(out))
    np.testing.assert_array_equal(out, ref)


def test_lane_tags_and_lanes_for():
    assert kernel.lane_tag(1) == (0.0,) and kernel.lane_tag(8) == (0.0,) * 8
    assert isinstance(kernel.lane_tag(16), np.ndarray) and len(kernel.lane_tag(16)) == 16
    assert lanes_for(1) == 1 and lanes_for(2) == 1 and lanes_for(8) == 8
    assert lanes_for(256) == 64
    for batch in range(1, 300):
        lanes = lanes_for(batch)
        cost = batch if lanes == 1 else -(-batch // lanes) * lanes / LANE_SPEEDUP[lanes]
        assert cost <= batch


@pytest.mark.parametrize("lanes", [4, 8])
def test_rosenbrock_period_agrees_with_one_lane(lanes):
    """The ROS34PW2 period (:func:`kernel.rosenbrock_period`) in blocks of lanes: bit for bit
    the scalar specialisation's, padding included."""
    from flexarm_env.dynamics.integrate import ROS34PW2

    states, torques, st = _states("FlexArm2BT-v0", "suppress", 6)
    ref = kernel.rosenbrock_period(states, torques, 0.01, 3, ROS34PW2, st._params, 1)
    out = kernel.rosenbrock_period(states, torques, 0.01, 3, ROS34PW2, st._params, lanes)
    assert np.all(np.isfinite(ref))
    np.testing.assert_array_equal(out, ref)


# ----------------------------------------------------------------------------- moments
#: The moments regroup the point sums' products (another order of additions): round-off.
#: Measured on the env arm: 4.5e-15 of the largest state derivative.
MOMENT_TOL = 1e-12


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_foreshortening_moments_equal_the_point_sums(env_id):
    """The reduced links' foreshortening from the mass points' moments
    (``kernel._foreshortening_moments``, what the env arms use) against the sum over the
    points, on states far from rest (joint rates of several rad/s, large deflections) for
    the right-hand side and the energies, on one lane and on eight, and for a period."""
    model = gym.make(env_id).unwrapped.model
    with_moments, with_points = kernel.pack(model, True), kernel.pack(model, False)
    assert all(b[18] is not None for b in kernel.params(model)[2:4])  # the default
    assert all(b[18] is None for b in with_points[2:4])
    rng = np.random.default_rng(3)
    nq = model.nq
    X = rng.normal(size=(BATCH, 2 * nq)) * np.r_[np.full(nq, 0.02), np.full(nq, 1.0)]
    X[:, :2] = rng.uniform(-3.0, 3.0, (BATCH, 2))
    X[:, nq:nq + 2] = rng.normal(size=(BATCH, 2)) * 5.0
    T = rng.normal(size=(BATCH, 2))
    for lanes in (1, 8):
        for run in (kernel.rhs_batch, kernel.energies_batch):
            args = (X, T) if run is kernel.rhs_batch else (X,)
            ref = run(*args, with_points, lanes)
            assert _rel(run(*args, with_moments, lanes), ref) < MOMENT_TOL, (run, lanes)
    # A period from states of an episode (a period from the states above can leave the
    # small-deformation range: the arm model's, not the moments').
    states, torques, st = _states(env_id, "reach", 6)
    a, b = st.scheme.a, st.scheme.b
    ref = kernel.rk_period(states, torques, st.dt, st.substeps, a, b, with_points, 8)
    assert np.all(np.isfinite(ref))
    got = kernel.rk_period(states, torques, st.dt, st.substeps, a, b, with_moments, 8)
    assert _rel(got, ref) < MOMENT_TOL


def test_full_fe_links_keep_the_point_sums():
    """A full FE link's moments would span most of its coordinates (``na^4`` products):
    it sums over its mass points instead; without the stiffening neither is built."""
    from flexarm_env.dynamics.model import FlexArmModel

    arm = gym.make("FlexArm2BT-v0").unwrapped.model.config
    full = FlexArmModel(arm, modes=None)
    assert all(b[18] is None for b in kernel.pack(full)[2:4])
    linear = FlexArmModel(arm, geometric_stiffening=False)
    assert all(b[18] is None for b in kernel.pack(linear)[2:4])


def test_every_packed_array_is_writeable_and_contiguous():
    """numba types a read-only or strided array apart from a writeable contiguous one, so a
    packed model holding one (a full FE link's tip maps are read-only) would compile every
    specialisation a second time: :func:`~flexarm_env.dynamics.kernel.pack` copies them."""
    from flexarm_env.dynamics.model import FlexArmModel

    arm = gym.make("FlexArm2BT-v0").unwrapped.model.config
    full = FlexArmModel(arm, modes=None)
    assert not full.bodies[0].tip_displacement.flags.writeable  # what the copy is for
    arrays = []

    def collect(item):
        if isinstance(item, tuple):
            for part in item:
                collect(part)
        elif isinstance(item, np.ndarray):
            arrays.append(item)

    for model in (full, gym.make("FlexArm2BT-v0").unwrapped.model):
        collect(kernel.pack(model))
    assert len(arrays) > 40
    assert all(a.flags.writeable and a.flags.c_contiguous for a in arrays)


def test_evaluations_reuse_a_lane_specialisation_already_run(monkeypatch):
    """Right-hand sides, energies and tips take the lane count :func:`lanes_for` gives unless
    that specialisation has not run in the process for the model's type while another has:
    then they reuse it (no 25-40 s compile for microseconds of work), bit for bit the same.
    One or two rows keep the scalar specialisation."""
    model = gym.make("FlexArm2BT-v0").unwrapped.model
    params = kernel.params(model)
    kind = kernel._model_type(params)

    def lanes(batch, called):
        monkeypatch.setitem(kernel._CALLED, kind, set(called))
        return len(kernel._evaluation_tag(batch, None, params))

    assert lanes(41, ()) == lanes_for(41)  # nothing run yet: the batch's own choice
    assert lanes(41, {1}) == 1
    assert lanes(41, {8}) == 8
    assert lanes(41, {0}) == lanes_for(41) == 64
    assert lanes(5, {0}) == 5 and lanes(8, {0}) == 16  # run-time lanes, never the constant 8
    assert lanes(2, {8}) == 1
    assert lanes(8, {1, 8}) == 8 and lanes(256, {0, 8}) == lanes_for(256)
    assert len(kernel._evaluation_tag(41, 8, params)) == 8  # an explicit count is kept
    # and whichever is taken, the result is the same
    states, _, _ = _states("FlexArm2BT-v0", "suppress", 2)
    monkeypatch.setitem(kernel._CALLED, kind, {1})
    reused = kernel.tip_motion_batch(states, 1e-3, params)
    assert kernel._CALLED[kind] == {1}
    assert np.array_equal(reused, kernel.tip_motion_batch(states, 1e-3, params, lanes=8))
