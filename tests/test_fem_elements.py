"""Element matrices: symmetry, definiteness, rigid-body null space, and the shape functions."""

from __future__ import annotations

import numpy as np
import pytest

from flexarm_env.fem import elements as el

# Steel-ish numbers with very different magnitudes in each block, so sign or index slips show.
E, G, RHO = 2.1e11, 8.08e10, 7850.0
A, IY, IZ, J, IP = 4e-4, 3e-9, 5e-8, 1e-9, 5.3e-8
L = 0.37

# Relative tolerance for identities that hold exactly in exact arithmetic (Gauss quadrature of
# polynomials, matrix products): a few hundred ulps of the largest entry.
EXACT = 1e-12


def _kl() -> tuple[np.ndarray, np.ndarray]:
    return el.space_frame_stiffness(E, G, A, IY, IZ, J, L), el.space_frame_mass(RHO, A, IP, L)


def _gauss(n: int = 4) -> tuple[np.ndarray, np.ndarray]:
    x, w = np.polynomial.legendre.leggauss(n)
    return (x + 1) / 2, w / 2


def _rigid_modes_space(nodes: np.ndarray) -> np.ndarray:
    """Six rigid-body DOF vectors (translations, small rotations) for 3-D nodes."""
    modes = []
    for k in range(3):
        d = np.zeros((len(nodes), 6))
        d[:, k] = 1.0
        modes.append(d.ravel())
    for k in range(3):
        omega = np.eye(3)[k]
        d = np.zeros((len(nodes), 6))
        d[:, :3] = np.cross(omega, nodes)
        d[:, 3:] = omega
        modes.append(d.ravel())
    return np.array(modes).T


def _null_count(k: np.ndarray) -> int:
    ev = np.linalg.eigvalsh(k)
    # Eigenvalues below 1e-10 of the largest are round-off: the smallest nonzero here is
    # ~GJ/L ~ 2e2 against ~EA/L ~ 5e8 for the largest, far above the cut.
    return int(np.sum(np.abs(ev) < 1e-10 * ev.max()))


@pytest.mark.parametrize("which", ["space", "plane"])
def test_symmetric_and_definite(which: str) -> None:
    if which == "space":
        k, m = _kl()
        expected_null = 6
    else:
        k, m = el.plane_frame_stiffness(E, A, IZ, L), el.plane_frame_mass(RHO, A, L)
        expected_null = 3
    assert np.allclose(k, k.T, rtol=0, atol=EXACT * abs(k).max())
    assert np.allclose(m, m.T, rtol=0, atol=EXACT * abs(m).max())
    assert np.linalg.eigvalsh(k).min() > -1e-10 * abs(k).max()
    assert np.linalg.eigvalsh(m).min() > 0.0
    assert _null_count(k) == expected_null


def test_space_rigid_body_null_space() -> None:
    k, _ = _kl()
    nodes = np.array([[0.0, 0, 0], [L, 0, 0]])
    r = _rigid_modes_space(nodes)
    assert np.abs(k @ r).max() < EXACT * abs(k).max()
    # ... and the null space is exactly those six: rank 6 of the 12x12.
    assert np.linalg.matrix_rank(k, tol=1e-10 * abs(k).max()) == 6


def test_space_rigid_body_null_space_rotated() -> None:
    rng = np.random.default_rng(3)
    q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    a, b = rng.normal(size=3), rng.normal(size=3)
    b = a + L * (b - a) / np.linalg.norm(b - a)
    lam = el.direction_cosines(a, b, z_ref=q[2])
    assert np.allclose(lam @ lam.T, np.eye(3), atol=1e-14)
    t = el.transformation_matrix(lam)
    k, m = _kl()
    kg, mg = t.T @ k @ t, t.T @ m @ t
    r = _rigid_modes_space(np.array([a, b]))
    assert np.abs(kg @ r).max() < 1e-10 * abs(kg).max()
    assert _null_count(kg) == 6
    # Kinetic energy of a unit rigid translation is the element mass in any direction.
    d = r[:, 1]
    assert d @ mg @ d == pytest.approx(RHO * A * L, rel=EXACT)


def test_plane_rigid_body_null_space() -> None:
    k = el.plane_frame_stiffness(E, A, IZ, L)
    lam = el.plane_direction_cosines((0.1, 0.2), (0.1 + L * 0.6, 0.2 + L * 0.8))
    t = el.plane_transformation_matrix(lam)
    kg = t.T @ k @ t
    nodes = np.array([[0.1, 0.2], [0.1 + L * 0.6, 0.2 + L * 0.8]])
    rig = [np.tile([1.0, 0, 0], 2), np.tile([0, 1.0, 0], 2)]
    rot = np.zeros((2, 3))
    rot[:, 0], rot[:, 1], rot[:, 2] = -nodes[:, 1], nodes[:, 0], 1.0
    rig.append(rot.ravel())
    assert np.abs(kg @ np.array(rig).T).max() < EXACT * abs(kg).max()
    assert np.linalg.matrix_rank(kg, tol=1e-10 * abs(kg).max()) == 3


def test_total_mass_and_torsional_inertia_exact() -> None:
    _, m = _kl()
    for k in range(3):  # unit translation along each local axis
        d = np.zeros(12)
        d[[k, k + 6]] = 1.0
        assert d @ m @ d == pytest.approx(RHO * A * L, rel=EXACT)
    d = np.zeros(12)
    d[[3, 9]] = 1.0  # unit rigid twist: rho Ip L
    assert d @ m @ d == pytest.approx(RHO * IP * L, rel=EXACT)
    mp = el.plane_frame_mass(RHO, A, L)
    for k in range(2):
        d = np.zeros(6)
        d[[k, k + 3]] = 1.0
        assert d @ mp @ d == pytest.approx(RHO * A * L, rel=EXACT)


@pytest.mark.parametrize("element", ["space", "plane"])
def test_shape_functions_integrate_to_mass_and_stiffness(element: str) -> None:
    """Tie shape_matrix to the closed forms: int N^T mu N = m and int B^T D B = k."""
    s, w = _gauss(4)  # 4-point Gauss is exact for degree 7 >= 6 (cubic x cubic)
    n = el.shape_matrix(element, s, L)
    b = el.strain_matrix(element, s, L)
    mu = np.diag([RHO * A, RHO * A, RHO * A, RHO * IP])
    stiff = np.diag([E * A, E * IZ, E * IY, G * J])
    m_q = L * np.einsum("p,pri,rs,psj->ij", w, n, mu, n)
    k_q = L * np.einsum("p,pri,rs,psj->ij", w, b, stiff, b)
    if element == "space":
        k_ref, m_ref = _kl()
    else:
        k_ref, m_ref = el.plane_frame_stiffness(E, A, IZ, L), el.plane_frame_mass(RHO, A, L)
    assert np.allclose(m_q, m_ref, rtol=0, atol=EXACT * abs(m_ref).max())
    assert np.allclose(k_q, k_ref, rtol=0, atol=EXACT * abs(k_ref).max())


@pytest.mark.parametrize("element", ["space", "plane"])
def test_load_vectors_are_consistent(element: str) -> None:
    s, w = _gauss(4)
    n = el.shape_matrix(element, s, L)
    p3 = np.array([1.5, -2.0, 0.7])
    p4 = np.append(p3, 0.0) if element == "space" else np.array([p3[0], p3[1], 0.0, 0.0])
    f_q = L * np.einsum("p,pri,r->i", w, n, p4)
    f = el.space_frame_load(p3, L) if element == "space" else el.plane_frame_load(p3[:2], L)
    assert np.allclose(f, f_q, rtol=0, atol=EXACT)


def test_shape_matrix_interpolates_nodal_values_and_slopes() -> None:
    n0 = el.shape_matrix("space", [0.0, 1.0], L)
    n1 = el.shape_matrix("space", [0.0, 1.0], L, derivative=1)
    for node in (0, 1):
        base = 6 * node
        assert n0[node, 0, base + 0] == 1.0  # u
        assert n0[node, 1, base + 1] == 1.0  # v
        assert n0[node, 2, base + 2] == 1.0  # w
        assert n0[node, 3, base + 3] == 1.0  # phi = theta_x
        assert n1[node, 1, base + 5] == pytest.approx(1.0)  # v' = theta_z
        assert n1[node, 2, base + 4] == pytest.approx(-1.0)  # w' = -theta_y
    # The in-plane and out-of-plane blocks are mirror images under theta_y = -theta_z.
    k, _ = _kl()
    iso = el.space_frame_stiffness(E, G, A, IZ, IZ, J, L)
    perm = np.arange(12)
    for base in (0, 6):
        perm[[base + 1, base + 2, base + 4, base + 5]] = [base + 2, base + 1, base + 5, base + 4]
    sign = np.ones(12)
    sign[[4, 10]] = -1.0
    sign[[5, 11]] = -1.0
    mirrored = (sign[:, None] * iso * sign)[np.ix_(perm, perm)]
    assert np.allclose(mirrored, iso, atol=EXACT * abs(iso).max())
    assert k.shape == (12, 12)


def test_bad_element_name() -> None:
    with pytest.raises(ValueError, match="plane"):
        el.shape_matrix("beam", 0.5, L)
    with pytest.raises(ValueError, match="parallel"):
        el.direction_cosines((0, 0, 0), (0, 0, 1.0))
