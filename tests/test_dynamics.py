"""Physics checks of the coupled rigid-flexible model against independent references.

References: the FE modal analysis (flexarm_env.fem), the closed-form rigid two-link arm of
uniform rods, Euler-Bernoulli cantilever statics, and energy conservation / balance.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import solve_ivp

from flexarm_env.config import ModalReduction, config_from_dict, config_to_dict, load_config
from flexarm_env.dynamics import kernel
from flexarm_env.dynamics.integrate import FixedStepper, simulate
from flexarm_env.dynamics.kinematics import (
    link_points,
    ob_lengths,
    rigid_tip_position,
    tip_deflections,
    tip_motion,
    tip_position,
)
from flexarm_env.dynamics.model import FlexArmModel
from flexarm_env.fem.modal import arm_modes

CONFIGS = Path(__file__).resolve().parents[1] / "configs"
HUBS = [{"mass": 0.5, "inertia": 0.05}, {"mass": 1.0, "inertia": [1e-3, 2e-3, 0.02]}]
PAYLOAD = {"mass": 0.5, "inertia": [1e-3, 2e-3, 0.01]}


def arm(name: str, **changes) -> object:
    """A paper config with some top-level keys replaced."""
    data = config_to_dict(load_config(CONFIGS / f"{name}.yaml"))
    data.update(changes)
    return config_from_dict(data)


def random_state(model: FlexArmModel, rng: np.random.Generator, batch: int = 1,
                 elastic: float = 1e-3, rate: float = 1e-2) -> np.ndarray:
    x = np.zeros((batch, model.nx))
    nq = model.nq
    x[:, :2] = rng.uniform(-np.pi, np.pi, (batch, 2))
    x[:, nq:nq + 2] = rng.normal(0.0, 2.0, (batch, 2))
    x[:, 2:nq] = rng.normal(0.0, elastic, (batch, nq - 2))
    x[:, nq + 2:] = rng.normal(0.0, rate, (batch, nq - 2))
    return x


@pytest.fixture(scope="module")
def space_arm():
    cfg = arm("paper_table3_consistent", hubs=HUBS, payload=PAYLOAD, gravity=[0.0, -9.81, -9.81],
              damping={"kelvin_voigt": 1e-3, "rayleigh_alpha": 0.1})
    return FlexArmModel(cfg, elements_per_link=3, modes=None)


# ----------------------------------------------------------------------------- mass matrix
@settings(max_examples=30, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), scale=st.floats(1e-6, 2e-2))
def test_mass_matrix_symmetric_positive_definite(space_arm, seed, scale):
    rng = np.random.default_rng(seed)
    q = random_state(space_arm, rng, elastic=scale)[0, : space_arm.nq]
    M = space_arm.mass_matrix(q)
    np.testing.assert_allclose(M, M.T, rtol=0, atol=1e-14 * np.abs(M).max())
    assert np.linalg.eigvalsh(M).min() > 0.0


def test_kernel_matches_numpy_reference(space_arm):
    """The compiled kernel and the numpy model are two writings of the same equations."""
    if not kernel.available():
        pytest.skip("numba not available")
    rng = np.random.default_rng(3)
    for model in (space_arm,
                  FlexArmModel(space_arm.config, elements_per_link=3,
                               modes={"inplane": 2, "outplane": 1, "torsion": 1}),
                  FlexArmModel(arm("paper_table5", hubs=HUBS, payload=PAYLOAD,
                                   gravity=[0.0, -9.81, 0.0]), modes=None)):
        X = random_state(model, rng, batch=6)
        T = rng.normal(size=(6, 2))
        ref = model.rhs(X, T)
        got = kernel.rhs_batch(X, T, kernel.pack(model))
        # Round-off of two different summation orders, amplified by the solve: eps times
        # the mass matrix's condition number (1e5-1e6 here) of the largest entry; a wrong
        # term shows at 1e-3 and more.
        cond = np.linalg.cond(model.mass_matrix(X[:, :model.nq])).max()
        tol = 4 * np.finfo(float).eps * cond
        np.testing.assert_allclose(got, ref, rtol=0, atol=tol * np.abs(ref).max())


def test_compiled_energies_match_numpy_reference(space_arm):
    rng = np.random.default_rng(5)
    X = random_state(space_arm, rng, batch=4)
    got, ref = kernel.energies(space_arm, X), space_arm.energies(X)
    for name in ("kinetic", "elastic", "gravity"):
        a, b = getattr(got, name), getattr(ref, name)
        np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-12 * np.abs(b).max())


def test_linearize_complex_step_agrees_with_central_differences(space_arm):
    rng = np.random.default_rng(4)
    x = random_state(space_arm, rng)[0]
    tau = np.array([0.1, -0.05])
    A, B = space_arm.linearize(x, tau)
    A_fd, B_fd = space_arm.linearize(x, tau, method="central", eps=1e-6)
    # Central differences carry O(eps^2) truncation and O(1e-16/eps) round-off: ~1e-8 relative.
    np.testing.assert_allclose(A_fd, A, rtol=0, atol=1e-6 * np.abs(A).max())
    np.testing.assert_allclose(B_fd, B, rtol=0, atol=1e-6 * np.abs(B).max())
    # B is exactly the torque columns of M^-1.
    M = space_arm.mass_matrix(x[: space_arm.nq])
    np.testing.assert_allclose(B[space_arm.nq:], np.linalg.inv(M)[:, :2], rtol=1e-9,
                               atol=1e-12 * np.abs(B).max())


# ----------------------------------------------------------------------------- vs FE modes
@pytest.mark.parametrize("name", ["paper_table5", "paper_table3_consistent"])
@pytest.mark.parametrize("theta2", [0.0, 0.7])
def test_locked_linearisation_reproduces_fe_modal_frequencies(name, theta2):
    """Both joints held, about rest: the coupled model's frequencies are the FE modes.

    The floating-frame model and the assembled FE frame span the same displacement field (rigid
    motions are in the Hermite space), so they agree to round-off; 1e-8 leaves margin for the
    eigen-solvers (the issue asks for 0.1%).
    """
    cfg = arm(name, hubs=HUBS, payload=PAYLOAD, gravity=[0.0, 0.0, 0.0])
    model = FlexArmModel(cfg, elements_per_link=3, modes=None)
    x = np.zeros(model.nx)
    x[1] = theta2
    A, _ = model.linearize(x, np.zeros(2), locked_joints=True)
    freqs = np.sort(np.abs(np.linalg.eigvals(A).imag))[::2] / (2 * np.pi)
    fe = np.sort(arm_modes(cfg, joints="locked", theta2=theta2, elements_per_link=3)
                 .frequencies_hz)
    count = min(8, fe.size)
    np.testing.assert_allclose(freqs[:count], fe[:count], rtol=1e-8)


# ----------------------------------------------------------------------------- energy
def _energy_drift(model, x0, duration):
    traj = simulate(model, duration, x0=x0, torque=lambda t: np.zeros(2), method="DOP853",
                    rtol=1e-11, atol=1e-13, dt_out=5e-3)
    energies = model.energies(traj.states)
    total = energies.total
    return np.abs(total - total[0]).max() / energies.kinetic.max()


@pytest.mark.parametrize("element", ["plane", "space"])
def test_energy_conserved_undamped_unforced_with_gravity(element):
    """T + V is a constant of the full coupled motion (10 s, deformed and moving start).

    Drift measured relative to the peak kinetic energy; 1e-6 is the issue's bound, the
    integrator's tolerance (1e-11) sets the floor.
    """
    cfg = arm("paper_table3_consistent", hubs=HUBS, payload=PAYLOAD,
              gravity=[0.0, -9.81, -9.81])
    modes = ({"inplane": 2} if element == "plane"
             else {"inplane": 2, "outplane": 1, "torsion": 1})
    model = FlexArmModel(cfg, element=element, elements_per_link=4, modes=modes)
    x0 = random_state(model, np.random.default_rng(7), elastic=5e-4, rate=5e-3)[0]
    x0[:2] = [0.3, 1.2]
    assert _energy_drift(model, x0, 10.0) < 1e-6


def test_energy_balance_with_torques_and_damping(space_arm):
    """E(t) - E(0) - W_in + W_damp = 0 with square-wave torques and structural damping."""
    cfg = arm("paper_table3_consistent", hubs=HUBS, payload=PAYLOAD,
              gravity=[0.0, -9.81, -9.81],
              damping={"kelvin_voigt": 2e-3, "rayleigh_alpha": 0.5})
    model = FlexArmModel(cfg, elements_per_link=4,
                         modes={"inplane": 2, "outplane": 1, "torsion": 1})
    traj = simulate(model, 2.0, method="DOP853", rtol=1e-10, atol=1e-12)
    err = traj.energy_balance_error(model)
    e = model.energies(traj.states)
    peak = np.max(e.kinetic + e.elastic + np.abs(e.gravity - e.gravity[0]))
    assert traj.work_damping[-1] > 1e-3 * peak  # damping did real work
    assert np.abs(err).max() < 1e-5 * peak


# ----------------------------------------------------------------------------- rigid limit
def rigid_two_link(cfg, duration: float) -> np.ndarray:
    """Closed-form rigid two-link arm of uniform rods with hubs, payload and in-plane gravity.

    Independent of the package: T = 1/2 a w1^2 + b L1 cos(t2) w1 (w1 + w2) + 1/2 c (w1 + w2)^2.
    """
    L1, L2 = (link.length for link in cfg.links)
    m1, m2 = (link.mass for link in cfg.links)
    hub1, hub2 = cfg.hubs
    pay = cfg.payload
    gx, gy = cfg.gravity[0], cfg.gravity[1]
    M2 = hub2.mass + m2 + pay.mass
    a = hub1.inertia[2] + m1 * L1**2 / 3 + M2 * L1**2
    b = m2 * L2 / 2 + pay.mass * L2
    c = hub2.inertia[2] + m2 * L2**2 / 3 + pay.mass * L2**2 + pay.inertia[2]

    def f(t, y):
        t1, t2, w1, w2 = y
        c2, s2 = np.cos(t2), np.sin(t2)
        M = np.array([[a + c + 2 * b * L1 * c2, c + b * L1 * c2], [c + b * L1 * c2, c]])
        h = np.array([-b * L1 * s2 * (2 * w1 * w2 + w2**2), b * L1 * s2 * w1**2])
        # Potential V = -g . S with S = d1 e(t1) + b e(t1 + t2) the first mass moment:
        # generalised gravity force Q = g . dS/dtheta.
        d1 = (m1 / 2 + M2) * L1
        s1, c1, s12, c12 = np.sin(t1), np.cos(t1), np.sin(t1 + t2), np.cos(t1 + t2)
        Q = np.array([gx * (-d1 * s1 - b * s12) + gy * (d1 * c1 + b * c12),
                      -gx * b * s12 + gy * b * c12])
        tau = np.array([cfg.torques[0](t), cfg.torques[1](t)])
        return np.r_[w1, w2, np.linalg.solve(M, tau - h + Q)]

    t = np.linspace(0.0, duration, int(round(duration / 1e-3)) + 1)
    y0 = [*cfg.initial.theta, *cfg.initial.dtheta]
    sol = solve_ivp(f, (0.0, duration), y0, t_eval=t, method="DOP853", rtol=1e-11, atol=1e-12)
    return sol.y.T


@pytest.fixture(scope="module")
def gravity_arm():
    return arm("paper_table5", hubs=HUBS, payload=PAYLOAD, gravity=[1.5, -9.81, 0.0])


def test_frozen_elastic_coordinates_give_the_rigid_arm(gravity_arm):
    model = FlexArmModel(gravity_arm, modes={"inplane": 0})
    assert model.layout.n1 == model.layout.n2 == 0
    traj = simulate(model, 2.0, method="DOP853", rtol=1e-11, atol=1e-12)
    ref = rigid_two_link(gravity_arm, 2.0)
    # Both solved to 1e-11 tolerance: agreement to ~1e-9 rad shows the rigid part is exact.
    assert np.abs(traj.states[:, :2] - ref[:, :2]).max() < 1e-8


@pytest.mark.slow
def test_very_stiff_links_approach_the_rigid_arm(gravity_arm):
    """E and G scaled up 1e4: joint trajectories within 1e-3 rad of the rigid arm over 2 s."""
    data = config_to_dict(gravity_arm)
    for link in data["links"]:
        link["E"] *= 1e4
        link["G"] *= 1e4
    model = FlexArmModel(config_from_dict(data), modes={"inplane": 1})
    traj = simulate(model, 2.0, method="DOP853", rtol=1e-9, atol=1e-11)
    err = np.abs(traj.states[:, :2] - rigid_two_link(gravity_arm, 2.0)[:, :2]).max()
    assert err < 1e-3
    # ... while the flexible arm itself departs from it by far more.
    flexible = simulate(FlexArmModel(gravity_arm, modes={"inplane": 1}), 2.0)
    assert np.abs(flexible.states[:, :2] - rigid_two_link(gravity_arm, 2.0)[:, :2]).max() > 1e-3


# ----------------------------------------------------------------------------- statics
def test_static_sag_matches_the_analytic_cantilever():
    """Straight Table 5 arm (a uniform 2 m cantilever), joints held, gravity across it.

    Weak gravity keeps the tip deflection at 5e-4 of the length, so the geometric nonlinearity
    (relative O((delta/L)^2)) is below 1e-6 and the FE solution of a uniform load is nodally
    exact: expect q L^4 / 8 EI to 1e-5.
    """
    g = 0.0981
    cfg = arm("paper_table5", gravity=[0.0, -g, 0.0])
    model = FlexArmModel(cfg, elements_per_link=4, modes=None)
    q = model.static_equilibrium(np.array([0.0, 0.0]))
    link = cfg.links[0]
    w = link.mass_per_length * g
    expected = -w * 2.0**4 / (8 * link.EIz)
    assert tip_position(model, q)[1] == pytest.approx(expected, rel=1e-5)
    assert np.abs(model.accelerations(q[None], np.zeros((1, model.nq)), np.zeros((1, 2)),
                                      locked_joints=True)).max() < 1e-9


# ----------------------------------------------------------------------------- torsion, plane
def test_bending_only_model_stays_planar():
    cfg = arm("paper_table3_consistent", gravity=[0.0, -9.81, -9.81], hubs=HUBS,
              payload=PAYLOAD)
    model = FlexArmModel(cfg, element="plane", elements_per_link=2, modes={"inplane": 2})
    traj = simulate(model, 0.5, dt_out=5e-3)
    q = traj.states[:, : model.nq]
    assert np.all(tip_position(model, q)[:, 2] == 0.0)
    defl = tip_deflections(model, q)
    assert np.all(defl.twist[0] == 0.0) and np.all(defl.outplane[1] == 0.0)


def test_out_of_plane_weight_twists_link_one_and_lifts_tip_out_of_plane():
    """Horizontal arm, gravity along -Z, elbow at 90 deg: link 2's weight twists link 1."""
    cfg = arm("paper_table3_consistent", gravity=[0.0, 0.0, -9.81], hubs=HUBS,
              payload={"mass": 0.05, "inertia": 0.0},
              initial={"theta": [0.0, np.pi / 2], "dtheta": [0.0, 0.0]},
              torques=[{"kind": "zero"}, {"kind": "zero"}])
    model = FlexArmModel(cfg, elements_per_link=3,
                         modes={"inplane": 1, "outplane": 1, "torsion": 1})
    q = model.static_equilibrium(np.array([0.0, np.pi / 2]))
    defl = tip_deflections(model, q)
    L2 = cfg.links[1].length
    # Twist of link 1 is link 2's weight moment over its torsional stiffness, the tip drops by
    # the twist times L2 plus the bending sag: check the sign and size of each effect.
    assert abs(defl.twist[0]) > 1e-3
    tip = tip_position(model, q)
    assert tip[2] < -abs(defl.twist[0]) * L2 * 0.5
    flex, rigid = ob_lengths(model, q)
    assert abs(flex - rigid) > 1e-6
    # Dynamic: released from undeformed, the twist rings up and the tip leaves the plane.
    traj = simulate(model, 0.3, dt_out=2e-3)
    tips = tip_position(model, traj.states[:, : model.nq])
    assert np.abs(tips[:, 2]).max() > 1e-3


def test_straight_arm_with_in_plane_loads_shows_no_twist():
    cfg = arm("paper_table3_consistent", gravity=[0.0, -9.81, 0.0], hubs=HUBS,
              payload={"mass": 0.05, "inertia": 0.0})
    model = FlexArmModel(cfg, elements_per_link=3,
                         modes={"inplane": 2, "outplane": 1, "torsion": 1})
    traj = simulate(model, 0.5, dt_out=5e-3)
    defl = tip_deflections(model, traj.states[:, : model.nq])
    assert np.abs(defl.inplane[0]).max() > 1e-5  # it does bend
    for twist in defl.twist:
        assert np.abs(twist).max() < 1e-12
    assert np.abs(tip_position(model, traj.states[:, : model.nq])[:, 2]).max() < 1e-12


def test_rigid_tip_is_the_joint_angle_kinematics():
    cfg = arm("paper_table5")
    model = FlexArmModel(cfg, modes={"inplane": 1})
    theta = np.array([[0.3, -1.1]])
    expected = [np.cos(0.3) + np.cos(0.3 - 1.1), np.sin(0.3) + np.sin(0.3 - 1.1), 0.0]
    np.testing.assert_allclose(rigid_tip_position(model, theta)[0], expected, atol=1e-15)
    q = np.zeros((1, model.nq))
    q[:, :2] = theta
    np.testing.assert_allclose(tip_position(model, q), rigid_tip_position(model, theta),
                               atol=1e-15)


def test_compiled_tip_kinematics_match_the_numpy_frames(space_arm):
    """Tip B from the kernel's frame chain against the numpy model's frames and the FE shape
    functions (:func:`link_points` at link 2's end), on deformed 3-D configurations; its
    velocity against a finite difference of positions. Same equations written twice: round-off
    (1e-12 m); the central difference of step 1e-6 s is accurate to O(h^2 |d3 tip/dt3|)."""
    model = space_arm
    rng = np.random.default_rng(3)
    q = np.zeros((6, model.nq))
    q[:, :2] = rng.uniform(-3.0, 3.0, (6, 2))
    q[:, 2:] = 0.05 * rng.standard_normal((6, model.nq - 2))
    L2 = model.config.links[1].length
    expected = link_points(model, q, 1, np.array([L2]))[:, 0]
    np.testing.assert_allclose(tip_position(model, q), expected, rtol=0, atol=1e-12)
    qd = rng.standard_normal((6, model.nq))
    h = 1e-6
    motion = tip_motion(model, np.concatenate([q, qd], axis=1), h)
    np.testing.assert_allclose(motion[:, 0], expected, rtol=0, atol=1e-12)
    fd = (link_points(model, q + 1e-4 * qd, 1, np.array([L2]))[:, 0]
          - link_points(model, q - 1e-4 * qd, 1, np.array([L2]))[:, 0]) / 2e-4
    np.testing.assert_allclose(motion[:, 1], fd, rtol=0, atol=1e-6 * np.abs(fd).max())
    np.testing.assert_allclose(motion[:, 2], rigid_tip_position(model, q[:, :2]), atol=1e-15)


# ----------------------------------------------------------------------------- paper cases
def _run_paper_case(name: str, duration: float) -> None:
    """Full FE model, full coupling, the paper's loads: runs on, energy balanced.

    The paper's ode45 stopped at 0.018 s (0.336 s and 0.207 s with the coupling scaled down).
    DOP853, not Radau: the undamped kHz element modes are excited by the torque steps and must
    be resolved by any method, so the explicit scheme is the faster one (measured: Table 3,
    0.2 s, DOP853 59k evaluations vs Radau 205k). Energy balance to 1e-4 of the energy moved,
    the integrator tolerance (1e-7) being the limit.
    """
    cfg = load_config(CONFIGS / f"{name}.yaml")
    model = FlexArmModel(cfg)
    assert model.modes is None  # the paper configs are the full FE model
    traj = simulate(model, duration, method="DOP853", rtol=1e-7, atol=1e-10, dt_out=2e-3)
    assert traj.t[-1] == pytest.approx(duration)
    assert np.all(np.isfinite(traj.states))
    err = traj.energy_balance_error(model)
    e = model.energies(traj.states)
    peak = np.max(e.kinetic + e.elastic + np.abs(e.gravity - e.gravity[0]))
    assert np.abs(err).max() < 1e-4 * peak


@pytest.mark.parametrize("name, duration", [("paper_table2", 1.0), ("paper_table5", 0.5),
                                            ("paper_table3", 0.3)])
def test_paper_cases_run_past_the_papers_failure_times(name, duration):
    _run_paper_case(name, duration)


@pytest.mark.slow
@pytest.mark.parametrize("name", ["paper_table2", "paper_table5", "paper_table3"])
def test_paper_cases_run_five_seconds_with_full_coupling(name):
    _run_paper_case(name, 5.0)


# ----------------------------------------------------------------------------- reduction
def _table5_deflections(modes, duration, cfg=None):
    """``(cfg, (2, T) in-plane tip deflections of links 1 and 2)`` of the Table 5 case run for
    `duration` s with ``modes`` (None: the full FE model; a count of in-plane modes; or
    :class:`FlexArmModel`'s ``modes``), DOP853 at rtol 1e-9."""
    cfg = cfg or load_config(CONFIGS / "paper_table5.yaml")
    modes = {"inplane": modes} if isinstance(modes, int) else modes
    model = FlexArmModel(cfg, modes=modes)
    traj = simulate(model, duration, method="DOP853", rtol=1e-9, atol=1e-11, dt_out=2e-3)
    defl = tip_deflections(model, traj.states[:, : model.nq])
    return cfg, np.stack([defl.inplane[0], defl.inplane[1]])


@pytest.fixture(scope="module")
def table5_full_deflections():
    return _table5_deflections(None, 5.0)


def _reduction_errors(cfg, reference, modes, duration=5.0):
    """Max tip-deflection error of each link over `duration`, relative to its peak, with
    ``modes`` (as :func:`_table5_deflections` takes them)."""
    got = _table5_deflections(modes, duration, cfg)[1]
    return np.abs(got - reference).max(axis=1) / np.abs(reference).max(axis=1)


def test_modal_reduction_tracks_the_full_model_on_table5_for_one_second():
    """The default run's form of the two slow checks below: over 1 s (about 40 cycles of the
    25-45 Hz free-joint modes whose phase drift makes the error) the default modes stay within
    the 1 % of the peak deflection they are chosen for, and 3 modes a link do not. Measured:
    0.05 % and 0.28 % (links 1 and 2) with the default 5, 0.21 % and 2.8 % with 3 (4 modes,
    1.0 % on link 2, sit on the bound at this length and are not asserted)."""
    cfg, reference = _table5_deflections(None, 1.0)
    defaults = cfg.with_discretization(modes=ModalReduction())
    assert np.all(_reduction_errors(defaults, reference, "config", 1.0) < 0.01)
    assert _reduction_errors(cfg, reference, 3, 1.0)[1] > 0.01


@pytest.mark.slow
def test_modal_reduction_tracks_the_full_model_on_table5(table5_full_deflections):
    """With the default modes (``ModalReduction()``: 5 in-plane a link on this plane arm) the
    tip deflections stay within 1 % of their peak of the full model's over 5 s.

    The 1 % is the accuracy the default mode counts are chosen for (the fewest meeting it).
    Measured: 0.11 % (link 1) and 0.37 % (link 2); the next-smaller count, 4, gives 1.8 % on
    link 2 and fails it.
    """
    cfg, reference = table5_full_deflections
    defaults = cfg.with_discretization(modes=ModalReduction())
    assert np.all(_reduction_errors(defaults, reference, "config") < 0.01)


@pytest.mark.slow
def test_modal_reduction_converges_with_the_number_of_modes(table5_full_deflections):
    """Measured (link 1, link 2): 1 mode 9.5 %, 26 %; 2: 3.6 %, 20 %; 3: 1.2 %, 6.3 %;
    4: 0.46 %, 1.8 % of the peak deflection over 5 s (5, the default: 0.11 %, 0.37 %, in the
    test above). Assert the monotone decrease, and the 4-mode level with about 2x (link 1)
    and 1.4x (link 2) margin: below 1 % and 2.5 %, the latter above the 1 % criterion, which
    is why the default keeps 5."""
    cfg, reference = table5_full_deflections
    errors = np.array([_reduction_errors(cfg, reference, k) for k in (1, 2, 3, 4)])
    assert np.all(np.diff(errors, axis=0) < 0)
    assert errors[-1, 0] < 0.01 and errors[-1, 1] < 0.025
    assert errors[-1, 1] > 0.01


# ----------------------------------------------------------------------------- fixed step
#: Per scheme: its default substeps on the arm below, bounds on the joint-angle error [rad]
#: and the tip-deflection error (of its peak) at them, and the least factor by which doubling
#: the substeps cuts both (asymptotically 16 for RK4, 256 for RK8).
FIXED_STEP_CASES = {"rk4": (11, 1e-4, 1.2e-4, 6.0), "rk8": (3, 2.4e-5, 4.4e-5, 25.0)}


@pytest.mark.parametrize("scheme_name", sorted(FIXED_STEP_CASES))
def test_fixed_step_schemes_match_the_reference_path(scheme_name):
    """The env's path: 10 ms periods, torque held, at each scheme's default substeps, vs
    DOP853 at 1e-12.

    Measured on this arm (fastest mode 81 Hz): RK4 at 11 substeps 2.7e-5 rad and 3.9e-5 of the
    peak deflection over 1 s, 3.8e-6 and 3.4e-6 at 22 (7x and 12x); RK8 at 3 substeps 6.0e-6 and
    1.1e-5, 1.5e-7 and 8.9e-8 at 6 (40x and 123x). Asserted with 3-4x margins.
    """
    substeps, angle_bound, deflection_bound, cut = FIXED_STEP_CASES[scheme_name]
    cfg = arm("paper_table3_consistent", hubs=HUBS, payload=PAYLOAD,
              gravity=[0.0, 0.0, -9.81])
    model = FlexArmModel(cfg, elements_per_link=4,
                         modes={"inplane": 2, "outplane": 1, "torsion": 1})
    tau = np.array([[0.05, -0.02]])
    x0 = np.zeros((1, model.nx))
    x0[0, 1] = 0.5
    ref = simulate(model, 1.0, x0=x0[0], torque=lambda t: tau[0], method="DOP853",
                   rtol=1e-12, atol=1e-14, dt_out=0.01)
    defl_ref = tip_deflections(model, ref.states[:, : model.nq]).inplane[0]

    def errors(n):
        stepper = FixedStepper(model, 0.01, substeps=n, scheme_name=scheme_name)
        x, states = x0, [x0[0]]
        for _ in range(100):
            x = stepper.step(x, tau)
            states.append(x[0])
        states = np.array(states)
        defl = tip_deflections(model, states[:, : model.nq]).inplane[0]
        return (np.abs(states[:, :2] - ref.states[:, :2]).max(),
                np.abs(defl - defl_ref).max() / np.abs(defl_ref).max())

    assert FixedStepper(model, 0.01, scheme_name=scheme_name).substeps == substeps
    angle_err, defl_err = errors(substeps)
    assert angle_err < angle_bound and defl_err < deflection_bound
    finer = errors(2 * substeps)
    assert finer[0] < angle_err / cut and finer[1] < defl_err / cut


def test_batched_threaded_stepping_is_bit_identical_to_one_arm_at_a_time():
    cfg = arm("paper_table3_consistent", hubs=HUBS, payload=PAYLOAD, gravity=[0.0, 0.0, -9.81])
    model = FlexArmModel(cfg, elements_per_link=2, modes={"inplane": 1, "torsion": 1})
    stepper = FixedStepper(model, 0.01)
    rng = np.random.default_rng(11)
    batch = stepper.parallel_min_batch + 6  # takes the threaded path when threads > 1
    X = random_state(model, rng, batch=batch, elastic=1e-5, rate=1e-4)
    T = rng.uniform(-0.05, 0.05, (batch, 2))
    together = stepper.step(X, T)
    one_by_one = np.concatenate([stepper.step(X[i:i + 1], T[i:i + 1]) for i in range(batch)])
    assert np.array_equal(together, one_by_one)
    assert not np.shares_memory(together, X)
