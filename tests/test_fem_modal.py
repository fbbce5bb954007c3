"""Link meshes, arm assembly and modal analysis against closed-form beam solutions."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import scipy.optimize

from flexarm_env.config import ArmConfig, Discretization, Link, RigidBody, Section, load_config
from flexarm_env.fem.assembly import assemble_arm
from flexarm_env.fem.link import mesh_link
from flexarm_env.fem.modal import arm_modes, solve_modes

CONFIGS = Path(__file__).resolve().parents[1] / "configs"

# Clamped-free and pinned-free Euler-Bernoulli eigenvalues beta_k L.
BETA_CF = np.array([1.875104068711961, 4.694091132974175, 7.854757438237613])
BETA_PF = np.array([3.926602312047919, 7.068582745628732])

# A link whose four kinds are well separated (Iz/Iy ~ 40, torsion far from bending).
L0 = 0.8
LINK = Link(
    length=L0,
    E=7e10,
    G=2.6e10,
    rho=2700.0,
    section=Section(area=2e-4, Iy=4e-10, Iz=1.7e-8, J=1.5e-9, Ip=1.74e-8),
)

# Nodal values of a Hermite-cubic beam under uniform and end loads are exact (the exact
# deflection is a polynomial the element reproduces or interpolates at nodes); the only error
# is round-off in the solve, a few ulps times the condition number (~1e6 here).
STATIC = 1e-9


def _bending_hz(beta: np.ndarray, EI: float, rhoA: float, L: float) -> np.ndarray:
    return beta**2 / (2 * np.pi) * np.sqrt(EI / (rhoA * L**4))


def _kind(result, label: str) -> np.ndarray:
    return result.frequencies_hz[np.array(result.labels) == label]


def _link_modes(n: int, element: str = "space", axial: bool = False, root: str = "clamped"):
    mesh = mesh_link(LINK, n, element, axial=axial, root=root)
    return mesh, solve_modes(mesh.stiffness, mesh.mass, dof_kinds=mesh.dof_kinds)


def _arm(link1: Link, link2: Link, element: str, n: int, **bodies) -> ArmConfig:
    return ArmConfig(
        links=(link1, link2),
        gravity=(0.0, 0.0, 0.0),
        discretization=Discretization(element=element, elements_per_link=n),
        **bodies,
    )


# ----------------------------------------------------------------------------- link meshes


def test_link_mesh_dofs_and_mass() -> None:
    mesh = mesh_link(LINK, 3, "space")
    assert mesh.ndof == 3 * 5  # u removed, node 0 clamped
    assert mesh.dof_labels[:5] == ((1, "v"), (1, "w"), (1, "tx"), (1, "ty"), (1, "tz"))
    assert set(mesh.dof_kinds) == {"inplane", "outplane", "torsion"}
    plane = mesh_link(LINK, 3, "plane", axial=True)
    assert plane.dof_labels[:3] == ((1, "u"), (1, "v"), (1, "tz"))
    assert plane.dof_kinds[:3] == ("axial", "inplane", "inplane")
    free = mesh_link(LINK, 4, "space", axial=True, root="free")
    for k in range(3):  # a unit rigid translation carries the link's whole mass, exactly
        d = np.array([1.0 if lab[1] == "uvw"[k] else 0.0 for lab in free.dof_labels])
        assert d @ free.mass @ d == pytest.approx(LINK.mass, rel=1e-13)
    # Stiffness of the unconstrained link: exactly the six rigid-body modes in its null space.
    ev = np.linalg.eigvalsh(free.stiffness)
    assert np.sum(np.abs(ev) < 1e-10 * ev.max()) == 6
    assert mesh.stiffness.flags.writeable is False


def test_link_shape_functions_reproduce_mass_and_tip_maps() -> None:
    mesh = mesh_link(LINK, 5, "space", axial=True)
    x, w = mesh.gauss_points(4)
    assert w.sum() == pytest.approx(L0, rel=1e-14)
    n = mesh.shape(x)
    mu = np.diag([LINK.mass_per_length] * 3 + [LINK.rho_Ip])
    m_q = np.einsum("p,pri,rs,psj->ij", w, n, mu, n)
    assert np.allclose(m_q, mesh.mass, rtol=0, atol=1e-12 * abs(mesh.mass).max())
    b = mesh.strain(x)
    d = np.diag([LINK.EA, LINK.EIz, LINK.EIy, LINK.GJ])
    k_q = np.einsum("p,pri,rs,psj->ij", w, b, d, b)
    assert np.allclose(k_q, mesh.stiffness, rtol=0, atol=1e-11 * abs(mesh.stiffness).max())
    tip = mesh.shape([L0])[0]
    assert np.array_equal(tip[:3], mesh.tip_displacement_map)
    assert np.array_equal(tip[3], mesh.tip_rotation_map[0])  # phi = theta_x
    slope = mesh.shape([L0], derivative=1)[0]
    assert np.allclose(slope[1], mesh.tip_rotation_map[2])  # v' = theta_z
    assert np.allclose(slope[2], -mesh.tip_rotation_map[1])  # w' = -theta_y
    with pytest.raises(ValueError, match="x must lie"):
        mesh.shape([1.1 * L0])


# --------------------------------------------------------------------------- static checks


def test_static_cantilever_deflections_exact() -> None:
    mesh = mesh_link(LINK, 4, "space")
    q, P, T = 3.0, 5.0, 0.7
    EIz, EIy, GJ, L = LINK.EIz, LINK.EIy, LINK.GJ, L0
    u = np.linalg.solve(mesh.stiffness, mesh.load_vector([0.0, q, q]))
    tip, rot = mesh.tip_displacement_map @ u, mesh.tip_rotation_map @ u
    assert tip[1] == pytest.approx(q * L**4 / (8 * EIz), rel=STATIC)
    assert tip[2] == pytest.approx(q * L**4 / (8 * EIy), rel=STATIC)
    assert rot[2] == pytest.approx(q * L**3 / (6 * EIz), rel=STATIC)  # theta_z = v'
    assert rot[1] == pytest.approx(-q * L**3 / (6 * EIy), rel=STATIC)  # theta_y = -w'
    f = mesh.tip_displacement_map.T @ [0.0, P, P] + mesh.tip_rotation_map.T @ [T, 0.0, 0.0]
    u = np.linalg.solve(mesh.stiffness, f)
    tip, rot = mesh.tip_displacement_map @ u, mesh.tip_rotation_map @ u
    assert tip[1] == pytest.approx(P * L**3 / (3 * EIz), rel=STATIC)
    assert tip[2] == pytest.approx(P * L**3 / (3 * EIy), rel=STATIC)
    assert rot[0] == pytest.approx(T * L / GJ, rel=STATIC)
    # Mid-span deflection under the uniform load is exact too: q x^2 (6L^2 - 4Lx + x^2)/(24EI).
    u = np.linalg.solve(mesh.stiffness, mesh.load_vector([0.0, q, 0.0]))
    x = L / 2
    v_mid = (mesh.shape([x])[0] @ u)[1]
    assert v_mid == pytest.approx(q * x**2 * (6 * L**2 - 4 * L * x + x**2) / (24 * EIz), rel=STATIC)


def test_static_plane_and_axial() -> None:
    mesh = mesh_link(LINK, 3, "plane", axial=True)
    q, N = 2.0, 40.0
    u = np.linalg.solve(mesh.stiffness, mesh.load_vector([0.0, q, 0.0]))
    assert (mesh.tip_displacement_map @ u)[1] == pytest.approx(
        q * L0**4 / (8 * LINK.EIz), rel=STATIC
    )
    u = np.linalg.solve(mesh.stiffness, mesh.tip_displacement_map.T @ [N, 0.0, 0.0])
    assert (mesh.tip_displacement_map @ u)[0] == pytest.approx(N * L0 / LINK.EA, rel=STATIC)


# ------------------------------------------------------------------- natural frequencies


def test_clamped_free_bending_accuracy_at_8_elements() -> None:
    _, res = _link_modes(8)
    for label, EI in (("inplane bending", LINK.EIz), ("outplane bending", LINK.EIy)):
        exact = _bending_hz(BETA_CF, EI, LINK.mass_per_length, L0)
        err = np.abs(_kind(res, label)[:3] / exact - 1)
        # Modes 1-2 are below 1e-4 at 8 elements (2.1e-6, 8.0e-5). Mode 3 is not: its error
        # is 6.1e-4, the Hermite-cubic consistent-mass leading term (beta h)^4 / 1440 with
        # beta h = 7.85/8 (asserted here to 10%); it drops below 1e-4 at 16 elements.
        assert np.all(err[:2] < 1e-4)
        predicted = (BETA_CF / 8) ** 4 / 1440
        assert np.allclose(err, predicted, rtol=0.1)
    _, res16 = _link_modes(16)
    exact = _bending_hz(BETA_CF, LINK.EIz, LINK.mass_per_length, L0)
    assert np.all(np.abs(_kind(res16, "inplane bending")[:3] / exact - 1) < 1e-4)


def test_clamped_free_bending_converges_at_rate_four() -> None:
    ns = np.array([4, 6, 8, 12, 16])
    exact = _bending_hz(BETA_CF, LINK.EIz, LINK.mass_per_length, L0)
    errs = np.array(
        [np.abs(_kind(_link_modes(n, "plane")[1], "inplane bending")[:3] / exact - 1) for n in ns]
    )
    for k in range(3):
        slope = -np.polyfit(np.log(ns), np.log(errs[:, k]), 1)[0]
        # Hermite cubics: frequency error ~ h^4 (Strang & Fix ch. 6). Fitted slopes over 4-16
        # elements are 3.98, 3.92, 3.82 (mode 3 still slightly pre-asymptotic): allow +-0.5.
        assert 3.5 < slope < 4.5, (k, slope)


def test_pinned_free_bending() -> None:
    _, res = _link_modes(8, "plane", root="pinned")
    assert res.labels[0] == "rigid" and res.frequencies_hz[0] == 0.0
    exact = _bending_hz(BETA_PF, LINK.EIz, LINK.mass_per_length, L0)
    err = np.abs(res.frequencies_hz[1:3] / exact - 1)
    # Same leading error term as clamped-free, (beta h)^4/1440: 4.0e-5 and 4.2e-4 at h = L/8
    # (measured 3.9e-5, 4.0e-4); below 1e-4 from 16 elements on.
    assert np.allclose(err, (BETA_PF / 8) ** 4 / 1440, rtol=0.1)
    _, res16 = _link_modes(16, "plane", root="pinned")
    assert np.all(np.abs(res16.frequencies_hz[1:3] / exact - 1) < 1e-4)


def _second_order(n_values, errs) -> float:
    return -np.polyfit(np.log(n_values), np.log(errs), 1)[0]


def test_torsion_and_axial_frequencies() -> None:
    k = np.arange(1, 3)
    f_t = (2 * k - 1) / (4 * L0) * np.sqrt(LINK.GJ / LINK.rho_Ip)
    f_a = (2 * k - 1) / (4 * L0) * np.sqrt(LINK.E / LINK.rho)
    ns = np.array([10, 20, 40])
    et, ea = [], []
    for n in ns:
        _, res = _link_modes(n, "space", axial=True)
        et.append(np.abs(_kind(res, "torsion")[:2] / f_t - 1))
        ea.append(np.abs(_kind(res, "axial")[:2] / f_a - 1))
    et, ea = np.array(et), np.array(ea)
    # Linear elements with consistent mass: error ~ (k h)^2 / 24 -> 2.6e-4 for mode 1 at 20
    # elements; the first two modes stay below 2.5e-3 there, and converge at rate 2.
    assert np.all(et[1] < 2.5e-3) and np.all(ea[1] < 2.5e-3)
    assert et[1, 0] < 3e-4 and ea[1, 0] < 3e-4
    for errs in (et, ea):
        for j in range(2):
            assert 1.9 < _second_order(ns, errs[:, j]) < 2.1


def test_mode_shapes_are_mass_normalised() -> None:
    mesh, res = _link_modes(6, "space", axial=True)
    g = res.shapes.T @ mesh.mass @ res.shapes
    assert np.allclose(g, np.eye(len(res)), atol=1e-10)
    assert np.all(np.diff(res.frequencies_hz) >= 0)
    assert np.allclose(res.energy_shares.sum(axis=1), 1.0)
    few = solve_modes(mesh.stiffness, mesh.mass, count=4)
    assert np.allclose(few.frequencies_hz, res.frequencies_hz[:4], rtol=1e-10)
    assert few.labels == ("elastic",) * 4


def test_solve_modes_rejects_bad_input() -> None:
    with pytest.raises(ValueError, match="square"):
        solve_modes(np.eye(3), np.eye(2))
    with pytest.raises(ValueError, match="symmetric"):
        solve_modes(np.triu(np.ones((3, 3))), np.eye(3))
    with pytest.raises(ValueError, match="positive definite"):
        solve_modes(np.eye(2), np.diag([1.0, -1.0]))
    with pytest.raises(ValueError, match="count"):
        solve_modes(np.eye(2), np.eye(2), count=0)


# ------------------------------------------------------------------------- the two-link arm


@pytest.mark.parametrize("element", ["plane", "space"])
def test_straight_locked_arm_is_one_cantilever(element: str) -> None:
    """Two equal links, joint 2 rigid and straight: the 2L cantilever meshed with 2n elements."""
    cfg = _arm(LINK, LINK, element, 3)
    arm = arm_modes(cfg, "locked")
    long_link = Link(length=2 * L0, E=LINK.E, G=LINK.G, rho=LINK.rho, section=LINK.section)
    mesh = mesh_link(long_link, 6, element)
    ref = solve_modes(mesh.stiffness, mesh.mass, dof_kinds=mesh.dof_kinds)
    assert np.allclose(arm.frequencies_hz, ref.frequencies_hz, rtol=1e-10)
    assert arm.labels == ref.labels


def test_payload_mass_and_inertia_lumped_at_tip() -> None:
    """Tip mass (bending) and tip rotary inertia (torsion) against their exact equations."""
    mp, it = 3.0 * 2 * LINK.mass, 4.0 * 2 * L0 * LINK.rho_Ip
    cfg = _arm(LINK, LINK, "space", 8, payload=RigidBody(mass=mp, inertia=(it, 0.0, 0.0)))
    res = arm_modes(cfg, "locked")
    L = 2 * L0
    r = mp / (2 * LINK.mass)

    def tip_mass(b: float) -> float:  # clamped beam with a tip point mass
        c, ch, s, sh = np.cos(b), np.cosh(b), np.sin(b), np.sinh(b)
        return 1 + c * ch + r * b * (c * sh - s * ch)

    beta = scipy.optimize.brentq(tip_mass, 0.5, 1.875)
    exact = _bending_hz(np.array([beta]), LINK.EIz, LINK.mass_per_length, L)[0]
    # Discretisation error (beta h)^4/1440 with beta h = 1.0/16: ~1e-8; allow 1e-6.
    assert _kind(res, "inplane bending")[0] == pytest.approx(exact, rel=1e-6)

    c = np.sqrt(LINK.GJ / LINK.rho_Ip)  # shaft with a tip disk: (kL) tan(kL) = rho Ip L / I_t
    ratio = LINK.rho_Ip * L / it
    kl = scipy.optimize.brentq(lambda x: x * np.tan(x) - ratio, 1e-6, np.pi / 2 - 1e-9)
    # 16 linear elements: (k h)^2/24 with k h = kl/16 is ~ 4e-5 of error; allow 1e-4.
    assert _kind(res, "torsion")[0] == pytest.approx(kl * c / (2 * np.pi * L), rel=1e-4)


def test_joint_conditions_add_rigid_modes() -> None:
    link2 = Link(length=0.6, E=LINK.E, G=LINK.G, rho=LINK.rho, section=LINK.section)
    cfg = _arm(LINK, link2, "space", 4, hubs=(RigidBody(inertia=(0.0, 0.0, 0.01)), RigidBody()))
    counts = {"locked": 0, "free": 1, "pinned": 2}
    for joints, count in counts.items():
        res = arm_modes(cfg, joints, theta2=0.4)
        assert list(res.labels).count("rigid") == count
        assert np.all(res.frequencies_hz[:count] == 0.0)
        assert np.all(res.frequencies_hz[count:] > 1.0)
        asm = res.assembly
        # The rigid modes are strain-free: K phi = 0 up to round-off.
        kphi = asm.stiffness @ res.shapes[:, :count]
        assert np.all(np.abs(kphi) < 1e-6 * abs(asm.stiffness).max())
    # Releasing a joint adds one DOF and lowers every frequency (Rayleigh's interlacing).
    locked = arm_modes(cfg, "locked", theta2=0.4).frequencies_hz
    free = arm_modes(cfg, "free", theta2=0.4).frequencies_hz
    pinned = arm_modes(cfg, "pinned", theta2=0.4).frequencies_hz
    assert len(free) == len(locked) + 1 and len(pinned) == len(free) + 1
    assert np.all(free[:-1] <= locked * (1 + 1e-12))
    assert np.all(pinned[:-1] <= free * (1 + 1e-12))


@pytest.mark.parametrize("joints", ["locked", "free", "pinned"])
@pytest.mark.parametrize("axial", [False, True])
def test_frequencies_invariant_to_rotation_of_global_axes(joints: str, axial: bool) -> None:
    link2 = Link(length=0.5, E=LINK.E, G=LINK.G, rho=LINK.rho, section=LINK.section)
    bodies = dict(
        hubs=(RigidBody(mass=0.3, inertia=(1e-4, 2e-4, 3e-3)), RigidBody(0.2, (1e-4, 1e-4, 2e-4))),
        payload=RigidBody(0.1, (2e-5, 3e-5, 4e-5)),
    )
    cfg = _arm(LINK, link2, "space", 3, **bodies)
    rng = np.random.default_rng(7)
    q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    q *= np.sign(np.linalg.det(q))
    ref = arm_modes(cfg, joints, theta2=0.9, axial=axial)
    rot = arm_modes(cfg, joints, theta2=0.9, axial=axial, rotation=q)
    n = len(ref) - list(ref.labels).count("rigid")
    # Rotation changes only round-off; elastic frequencies agree to ~1e-12 relative.
    assert np.allclose(rot.frequencies_hz[-n:], ref.frequencies_hz[-n:], rtol=1e-9)
    assert rot.labels == ref.labels
    c, s = np.cos(1.1), np.sin(1.1)
    rz = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]])
    ref2 = arm_modes(cfg, joints, theta2=0.9, axial=axial, element="plane")
    rot2 = arm_modes(cfg, joints, theta2=0.9, axial=axial, element="plane", rotation=rz)
    assert np.allclose(rot2.frequencies_hz[-5:], ref2.frequencies_hz[-5:], rtol=1e-9)
    with pytest.raises(ValueError, match="about Z"):
        assemble_arm(cfg, element="plane", rotation=q)


def test_table5_arm_is_a_2m_cantilever() -> None:
    cfg = load_config(CONFIGS / "paper_table5.yaml")
    f1 = arm_modes(cfg, "locked", elements_per_link=1).frequencies_hz[:2]
    # One element a link (two Hermite elements on 2 m): 1.9794 Hz and 12.504 Hz, the paper's
    # "2 Hz and 12 Hz" to the one or two figures it quotes (within 5%), and within the
    # (beta h)^4/1440 discretisation error of the exact cantilever (0.05% and 0.9%).
    assert f1 == pytest.approx([2.0, 12.0], rel=0.05)
    assert f1 == pytest.approx([1.9785, 12.3988], rel=0.01)
    for n in (4, 8):
        f = arm_modes(cfg, "locked", elements_per_link=n).frequencies_hz[:2]
        assert f == pytest.approx([1.9785, 12.3988], rel=1e-3)


def test_table3_arm_has_equal_bending_pairs() -> None:
    cfg = load_config(CONFIGS / "paper_table3.yaml")
    for n in (1, 5):
        res = arm_modes(cfg, "locked", elements_per_link=n)
        bending = [i for i, lab in enumerate(res.labels) if lab.endswith("bending")]
        f = res.frequencies_hz[bending]
        kinds = np.array(res.labels)[bending]
        # EIy = EIz and mu equal in both planes: the straight arm's two bending planes are
        # decoupled copies, so each in-plane frequency has an out-of-plane twin to round-off.
        assert len(f) % 2 == 0
        assert np.allclose(f[0::2], f[1::2], rtol=1e-9)
        assert all(
            {a, b} == {"inplane bending", "outplane bending"}
            for a, b in zip(kinds[0::2], kinds[1::2], strict=True)
        )
