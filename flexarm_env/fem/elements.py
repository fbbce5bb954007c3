"""Two-node Euler-Bernoulli frame elements: stiffness, consistent mass, loads, shape functions.

Every function here is a small closed form for one uniform element of length ``L`` in its local
frame (x along the element, y in the plane of joint motion, z out of it).

Node DOF order (per node, node 1 first, then node 2):

* space frame: ``(u, v, w, theta_x, theta_y, theta_z)``, 12 DOFs an element;
* plane frame: ``(u, v, theta_z)``, 6 DOFs an element.

In-plane bending is ``v`` with ``theta_z = v'`` (stiffness ``E*Iz``); out-of-plane bending is ``w``
with ``theta_y = -w'`` (``E*Iy``); torsion is ``phi = theta_x`` (``G*J``, inertia ``rho*Ip``).
The ``theta_y`` sign convention flips the sign of the ``w``-``theta_y`` coupling terms relative
to the ``v``-``theta_z`` ones; everything else is the same Hermite-cubic beam.

Global matrices are ``T.T @ k @ T`` with ``T`` from :func:`transformation_matrix` (space) or
:func:`plane_transformation_matrix` (plane).

References
----------
.. [1] J. S. Przemieniecki, *Theory of Matrix Structural Analysis*, McGraw-Hill, 1968:
   beam and space-frame stiffness (ch. 5) and consistent mass (ch. 11).
.. [2] W. McGuire, R. H. Gallagher, R. D. Ziemian, *Matrix Structural Analysis*, 2nd ed., 2000:
   the 12x12 space-frame stiffness and its direction-cosine transformation.
.. [3] "Dynamic analysis of two-link flexible manipulator using FEM undergoing
   bending-torsional vibrations" (the paper this project implements), eqs. 8c-8m.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = [
    "ELEMENTS",
    "SHAPE_ROWS",
    "ndof_element",
    "bending_stiffness",
    "bending_mass",
    "plane_frame_stiffness",
    "plane_frame_mass",
    "plane_frame_load",
    "space_frame_stiffness",
    "space_frame_mass",
    "space_frame_load",
    "direction_cosines",
    "transformation_matrix",
    "plane_direction_cosines",
    "plane_transformation_matrix",
    "hermite",
    "shape_matrix",
    "strain_matrix",
]

#: Element kinds and their DOFs a node.
ELEMENTS: dict[str, tuple[str, ...]] = {
    "plane": ("u", "v", "tz"),
    "space": ("u", "v", "w", "tx", "ty", "tz"),
}

#: Rows of :func:`shape_matrix`: axial, in-plane, out-of-plane displacement and twist.
SHAPE_ROWS = ("u", "v", "w", "phi")

# Local DOF indices of each deformation kind inside one element.
_SPACE_AXIAL = [0, 6]
_SPACE_TORSION = [3, 9]
_SPACE_INPLANE = [1, 5, 7, 11]  # v1, tz1, v2, tz2
_SPACE_OUTPLANE = [2, 4, 8, 10]  # w1, ty1, w2, ty2
_PLANE_AXIAL = [0, 3]
_PLANE_INPLANE = [1, 2, 4, 5]
# theta_y = -w': the out-of-plane block is the in-plane one seen through diag(1, -1, 1, -1).
_FLIP = np.array([1.0, -1.0, 1.0, -1.0])


def ndof_element(element: str) -> int:
    """Number of DOFs of one two-node element of kind ``"plane"`` (6) or ``"space"`` (12)."""
    return 2 * len(_dofs_per_node(element))


def _dofs_per_node(element: str) -> tuple[str, ...]:
    try:
        return ELEMENTS[element]
    except KeyError:
        raise ValueError(f"element must be 'plane' or 'space', got {element!r}") from None


def _bar(c: float) -> NDArray[np.float64]:
    return c * np.array([[1.0, -1.0], [-1.0, 1.0]])


def _bar_mass(c: float) -> NDArray[np.float64]:
    return c / 6.0 * np.array([[2.0, 1.0], [1.0, 2.0]])


def bending_stiffness(EI: float, L: float) -> NDArray[np.float64]:
    """Hermite-cubic bending stiffness for DOFs ``(v1, v1', v2, v2')``.

    ``EI/L**3 * [[12, 6L, -12, 6L], [6L, 4L^2, -6L, 2L^2], [-12, -6L, 12, -6L],
    [6L, 2L^2, -6L, 4L^2]]`` ([1]; the paper's eq. 8c).
    """
    l2 = L * L
    return (
        EI
        / L**3
        * np.array(
            [
                [12.0, 6 * L, -12.0, 6 * L],
                [6 * L, 4 * l2, -6 * L, 2 * l2],
                [-12.0, -6 * L, 12.0, -6 * L],
                [6 * L, 2 * l2, -6 * L, 4 * l2],
            ]
        )
    )


def bending_mass(rhoA: float, L: float) -> NDArray[np.float64]:
    """Consistent bending mass for DOFs ``(v1, v1', v2, v2')``.

    ``rho*A*L/420 * [[156, 22L, 54, -13L], [22L, 4L^2, 13L, -3L^2], [54, 13L, 156, -22L],
    [-13L, -3L^2, -22L, 4L^2]]`` ([1]; the paper's eq. 8e).
    """
    l2 = L * L
    return (
        rhoA
        * L
        / 420.0
        * np.array(
            [
                [156.0, 22 * L, 54.0, -13 * L],
                [22 * L, 4 * l2, 13 * L, -3 * l2],
                [54.0, 13 * L, 156.0, -22 * L],
                [-13 * L, -3 * l2, -22 * L, 4 * l2],
            ]
        )
    )


def _place(out: NDArray[np.float64], idx: list[int], block: NDArray[np.float64]) -> None:
    out[np.ix_(idx, idx)] += block


def plane_frame_stiffness(E: float, A: float, Iz: float, L: float) -> NDArray[np.float64]:
    """Local 6x6 stiffness of a plane-frame element, DOFs ``(u, v, theta_z)`` a node.

    Axial ``EA/L [[1, -1], [-1, 1]]`` on ``(u1, u2)`` plus :func:`bending_stiffness` with
    ``E*Iz`` on ``(v1, tz1, v2, tz2)``.
    """
    k = np.zeros((6, 6))
    _place(k, _PLANE_AXIAL, _bar(E * A / L))
    _place(k, _PLANE_INPLANE, bending_stiffness(E * Iz, L))
    return k


def plane_frame_mass(rho: float, A: float, L: float) -> NDArray[np.float64]:
    """Local 6x6 consistent mass of a plane-frame element (axial and in-plane bending).

    Axial ``rho*A*L/6 [[2, 1], [1, 2]]`` plus :func:`bending_mass`; rotary inertia of the section
    is neglected (Euler-Bernoulli), as in the paper's eq. 8e.
    """
    m = np.zeros((6, 6))
    _place(m, _PLANE_AXIAL, _bar_mass(rho * A * L))
    _place(m, _PLANE_INPLANE, bending_mass(rho * A, L))
    return m


def space_frame_stiffness(
    E: float, G: float, A: float, Iy: float, Iz: float, J: float, L: float
) -> NDArray[np.float64]:
    """Local 12x12 stiffness of a space-frame element ([2]; the paper's eq. 8c/8d).

    Axial ``EA/L`` on ``(u1, u2)``, torsion ``GJ/L`` on ``(tx1, tx2)``, in-plane bending
    ``E*Iz`` on ``(v1, tz1, v2, tz2)`` and out-of-plane bending ``E*Iy`` on
    ``(w1, ty1, w2, ty2)``; the latter has the signs of its ``6EI/L^2`` terms reversed because
    ``theta_y = -w'``.
    """
    k = np.zeros((12, 12))
    _place(k, _SPACE_AXIAL, _bar(E * A / L))
    _place(k, _SPACE_TORSION, _bar(G * J / L))
    _place(k, _SPACE_INPLANE, bending_stiffness(E * Iz, L))
    _place(k, _SPACE_OUTPLANE, _FLIP[:, None] * bending_stiffness(E * Iy, L) * _FLIP)
    return k


def space_frame_mass(rho: float, A: float, Ip: float, L: float) -> NDArray[np.float64]:
    """Local 12x12 consistent mass of a space-frame element ([1]; the paper's eq. 8e/8f).

    Axial ``rho*A*L/6 [[2, 1], [1, 2]]``, torsion ``rho*Ip*L/6 [[2, 1], [1, 2]]`` (``Ip`` the
    polar second moment of the section), and :func:`bending_mass` in both bending planes (with
    the ``theta_y = -w'`` sign flip). Rotary inertia of bending is neglected (Euler-Bernoulli).
    """
    m = np.zeros((12, 12))
    _place(m, _SPACE_AXIAL, _bar_mass(rho * A * L))
    _place(m, _SPACE_TORSION, _bar_mass(rho * Ip * L))
    mb = bending_mass(rho * A, L)
    _place(m, _SPACE_INPLANE, mb)
    _place(m, _SPACE_OUTPLANE, _FLIP[:, None] * mb * _FLIP)
    return m


def plane_frame_load(p: ArrayLike, L: float) -> NDArray[np.float64]:
    """Consistent nodal loads (6,) of a uniform load ``p = (p_x, p_y)`` per unit length (local).

    ``p_x L/2`` on each ``u``; ``p_y L/2`` on each ``v``; ``+p_y L^2/12`` on ``tz1`` and
    ``-p_y L^2/12`` on ``tz2`` (the paper's eq. 8g), i.e. ``integral of N^T p dx``.
    """
    px, py = np.asarray(p, dtype=float).reshape(2)
    h = L / 2.0
    m = L * L / 12.0
    return np.array([px * h, py * h, py * m, px * h, py * h, -py * m])


def space_frame_load(p_local: ArrayLike, L: float) -> NDArray[np.float64]:
    """Consistent nodal loads (12,) of a uniform load ``p_local = (p_x, p_y, p_z)`` (local frame).

    As :func:`plane_frame_load` in each plane; for ``p_z`` the end moments act on ``theta_y``
    with reversed sign (``-p_z L^2/12`` at node 1, ``+p_z L^2/12`` at node 2) since
    ``theta_y = -w'``. No distributed torque.
    """
    px, py, pz = np.asarray(p_local, dtype=float).reshape(3)
    h = L / 2.0
    m = L * L / 12.0
    return np.array(
        [px * h, py * h, pz * h, 0.0, -pz * m, py * m, px * h, py * h, pz * h, 0.0, pz * m, -py * m]
    )


def direction_cosines(
    start: ArrayLike, end: ArrayLike, z_ref: ArrayLike = (0.0, 0.0, 1.0)
) -> NDArray[np.float64]:
    """Direction-cosine matrix ``lam`` (3x3) of an element from ``start`` to ``end``.

    Rows are the local axes in global components: ``x`` along the element, ``y = z_ref x x``
    normalised, ``z = x x y``; so ``v_local = lam @ v_global`` (the paper's eq. 8k-8m).
    ``z_ref`` is the out-of-plane direction (global Z for the arm at rest) and must not be
    parallel to the element.
    """
    a = np.asarray(start, dtype=float)
    b = np.asarray(end, dtype=float)
    x = b - a
    length = np.linalg.norm(x)
    if length == 0.0:
        raise ValueError("element has zero length")
    x = x / length
    y = np.cross(np.asarray(z_ref, dtype=float), x)
    ny = np.linalg.norm(y)
    if ny < 1e-12:
        raise ValueError("z_ref is parallel to the element axis")
    y = y / ny
    z = np.cross(x, y)
    return np.vstack([x, y, z])


def transformation_matrix(lam: ArrayLike) -> NDArray[np.float64]:
    """Space-frame transformation ``T = blockdiag(lam, lam, lam, lam)`` (12x12).

    ``d_local = T @ d_global``; ``k_global = T.T @ k_local @ T`` (the paper's eq. 8h-8j).
    """
    lam = np.asarray(lam, dtype=float).reshape(3, 3)
    return np.kron(np.eye(4), lam)


def plane_direction_cosines(start: ArrayLike, end: ArrayLike) -> NDArray[np.float64]:
    """2x2 direction cosines ``[[c, s], [-s, c]]`` of a plane element from ``start`` to ``end``."""
    d = np.asarray(end, dtype=float).reshape(2) - np.asarray(start, dtype=float).reshape(2)
    length = np.hypot(d[0], d[1])
    if length == 0.0:
        raise ValueError("element has zero length")
    c, s = d / length
    return np.array([[c, s], [-s, c]])


def plane_transformation_matrix(lam: ArrayLike) -> NDArray[np.float64]:
    """Plane-frame transformation (6x6): ``blockdiag(R, R)`` with ``R = [[lam, 0], [0, 1]]``."""
    r = np.eye(3)
    r[:2, :2] = np.asarray(lam, dtype=float).reshape(2, 2)
    return np.kron(np.eye(2), r)


def hermite(xi: ArrayLike, L: float, derivative: int = 0) -> NDArray[np.float64]:
    """Hermite cubics (npts, 4) for ``(v1, v1', v2, v2')`` at ``xi = x/L`` in [0, 1].

    ``N1 = 1 - 3xi^2 + 2xi^3``, ``N2 = L(xi - 2xi^2 + xi^3)``, ``N3 = 3xi^2 - 2xi^3``,
    ``N4 = L(xi^3 - xi^2)``; ``derivative`` (0-3) differentiates with respect to ``x``.
    """
    s = np.atleast_1d(np.asarray(xi, dtype=float))
    one, zero = np.ones_like(s), np.zeros_like(s)
    if derivative == 0:
        cols = [
            1 - 3 * s**2 + 2 * s**3,
            L * (s - 2 * s**2 + s**3),
            3 * s**2 - 2 * s**3,
            L * (s**3 - s**2),
        ]
    elif derivative == 1:
        cols = [
            (-6 * s + 6 * s**2) / L,
            1 - 4 * s + 3 * s**2,
            (6 * s - 6 * s**2) / L,
            3 * s**2 - 2 * s,
        ]
    elif derivative == 2:
        cols = [(-6 + 12 * s) / L**2, (-4 + 6 * s) / L, (6 - 12 * s) / L**2, (6 * s - 2) / L]
    elif derivative == 3:
        cols = [12 * one / L**3, 6 * one / L**2, -12 * one / L**3, 6 * one / L**2]
    else:
        raise ValueError(f"derivative must be 0..3, got {derivative}")
    cols = [c + zero for c in cols]
    return np.stack(cols, axis=-1)


def _linear(xi: NDArray[np.float64], L: float, derivative: int) -> NDArray[np.float64]:
    if derivative == 0:
        return np.stack([1 - xi, xi], axis=-1)
    if derivative == 1:
        return np.stack([-np.ones_like(xi), np.ones_like(xi)], axis=-1) / L
    return np.zeros(xi.shape + (2,))


def shape_matrix(element: str, xi: ArrayLike, L: float, derivative: int = 0) -> NDArray[np.float64]:
    """Interpolation ``N`` (npts, 4, ndof_e): rows ``(u, v, w, phi)`` at ``xi`` from element DOFs.

    ``u`` and ``phi = theta_x`` are linear; ``v`` is Hermite in ``(v, theta_z)``; ``w`` is
    Hermite in ``(w, -theta_y)``. For ``"plane"`` (``ndof_e = 6``) the ``w`` and ``phi`` rows
    are zero. ``derivative`` gives the ``x``-derivative of every row (e.g. ``1``: slopes
    ``v' = theta_z``, ``w' = -theta_y``, twist rate ``phi'``).

    Integrating ``N^T diag(rho A, rho A, rho A, rho Ip) N`` over the element gives the consistent
    mass matrix; see :func:`strain_matrix` for the stiffness.
    """
    s = np.atleast_1d(np.asarray(xi, dtype=float)).ravel()
    lin = _linear(s, L, derivative)
    her = hermite(s, L, derivative)
    if element == "plane":
        n = np.zeros((s.size, 4, 6))
        n[:, 0, _PLANE_AXIAL] = lin
        n[:, 1, _PLANE_INPLANE] = her
        return n
    if element == "space":
        n = np.zeros((s.size, 4, 12))
        n[:, 0, _SPACE_AXIAL] = lin
        n[:, 1, _SPACE_INPLANE] = her
        n[:, 2, _SPACE_OUTPLANE] = her * _FLIP
        n[:, 3, _SPACE_TORSION] = lin
        return n
    _dofs_per_node(element)  # raises
    raise AssertionError  # pragma: no cover


def strain_matrix(element: str, xi: ArrayLike, L: float) -> NDArray[np.float64]:
    """Generalised strains ``B`` (npts, 4, ndof_e): rows ``(u', v'', w'', phi')`` at ``xi``.

    Strain energy density is ``1/2 e^T diag(EA, EIz, EIy, GJ) e`` with ``e = B d``; its
    integral over the element is the element stiffness.
    """
    b1 = shape_matrix(element, xi, L, derivative=1)
    b2 = shape_matrix(element, xi, L, derivative=2)
    b = b1.copy()
    b[:, 1:3] = b2[:, 1:3]
    return b
