"""Inertia invariants of one flexible link in its floating frame, and its body-level terms.

A link is a body with a frame (origin at its joint hub, x along the undeformed axis) in which a
material point at axial coordinate ``x`` sits at ``r = x0 + S(x) q``, with ``x0 = (x, 0, 0)`` and
``S`` the FE (or modal) shape functions of the clamped link. Its kinetic energy, in terms of the
frame's body-fixed linear velocity ``V``, angular velocity ``Omega`` and the elastic rates ``u``, is

    T = 1/2 int |V + Omega x r + S u|^2 dm  +  1/2 sum_k (Omega + Psi_k u)^T I_k (Omega + Psi_k u)

where the second sum runs over rotational inertias: the sections' torsional inertia
``rho Ip`` (about the local x axis, rotating with the twist) and lumped bodies (hubs, payload),
each rotating with the small rotation ``Psi_k u`` of the point it sits on. Everything the
equations of motion need then follows from a few shape integrals computed once (the
"inertia invariants" of the floating-frame formulation, Shabana, *Dynamics of Multibody Systems*,
ch. 5): ``m``, ``int x0 dm``, ``int S dm``, ``int x0 x0^T dm``, ``int x0_a S_b dm`` and
``int S_a^T S_b dm``. A modal basis ``q = Phi eta`` maps them linearly (:meth:`project`).

:func:`body_terms` evaluates, for a batch of states, the body mass matrix over ``(V, Omega, u)``
and the velocity-product (centrifugal, Coriolis, gyroscopic) part of the generalised inertia force
from Kane's equations with those quasi-velocities, which are exactly Lagrange's equations of the
``T`` above.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

#: Levi-Civita symbol, eps[c, a, b].
_EPS = np.zeros((3, 3, 3))
_EPS[0, 1, 2] = _EPS[1, 2, 0] = _EPS[2, 0, 1] = 1.0
_EPS[0, 2, 1] = _EPS[2, 1, 0] = _EPS[1, 0, 2] = -1.0


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise cross products of two batches of vectors ``(B, 3)`` (faster than ``np.cross``
    for small batches)."""
    return np.einsum("cab,Ba,Bb->Bc", _EPS, a, b)


def skew(v: np.ndarray) -> np.ndarray:
    """Cross-product matrices of a batch of vectors ``(..., 3) -> (..., 3, 3)``."""
    out = np.zeros(v.shape[:-1] + (3, 3), dtype=v.dtype)
    out[..., 0, 1] = -v[..., 2]
    out[..., 0, 2] = v[..., 1]
    out[..., 1, 0] = v[..., 2]
    out[..., 1, 2] = -v[..., 0]
    out[..., 2, 0] = -v[..., 1]
    out[..., 2, 1] = v[..., 0]
    return out


@dataclass(frozen=True, eq=False)
class LumpedBody:
    """A rigid body lumped at a point of a link (a hub or a payload).

    ``position`` is its undeformed position in the link frame; ``displacement_map`` (3, n) and
    ``rotation_map`` (3, n) give its elastic displacement and small rotation as linear maps of
    the link's elastic coordinates (zero at a clamped hub). ``inertia`` is the diagonal of its
    inertia tensor about its centre, in the link frame axes (x, y, z).
    """

    mass: float
    inertia: tuple[float, float, float]
    position: np.ndarray
    displacement_map: np.ndarray
    rotation_map: np.ndarray


@dataclass(frozen=True, eq=False)
class BodyInvariants:
    """Shape integrals of one link (distributed mass plus lumped bodies) and its elastic matrices.

    Attributes (``n`` elastic coordinates)
    --------------------------------------
    mass : total mass [kg]
    c0 : (3,) ``int x0 dm``
    C1 : (3, n) ``int S dm``
    E0 : (3, 3) ``int x0 x0^T dm``
    D : (3, 3, n) ``D[a, b] = int x0_a S_b dm``
    Sab : (3, 3, n, n) ``Sab[a, b] = int S_a^T S_b dm``
    I_rot : (3, 3) sum of the rotational inertias (section torsion and lumped bodies)
    P : (3, n) ``sum_k I_k Psi_k``
    M_uu : (n, n) elastic mass matrix, ``sum_a Sab[a, a] + sum_k Psi_k^T I_k Psi_k``
    K : (n, n) elastic stiffness
    tip_displacement : (3, n) elastic displacement of the tip (x = length)
    tip_rotation : (3, n) small rotation (twist, theta_y, theta_z) of the tip section
    length : undeformed length [m]
    """

    mass: float
    c0: np.ndarray
    C1: np.ndarray
    E0: np.ndarray
    D: np.ndarray
    Sab: np.ndarray
    I_rot: np.ndarray
    P: np.ndarray
    M_uu: np.ndarray
    K: np.ndarray
    tip_displacement: np.ndarray
    tip_rotation: np.ndarray
    length: float
    dof_kinds: tuple[str, ...] = field(default=())

    @property
    def n(self) -> int:
        """Number of elastic coordinates."""
        return self.K.shape[0]

    @classmethod
    def from_mesh(cls, mesh, mass_per_length: float, rho_Ip: float,
                  lumped: tuple[LumpedBody, ...] = (), points_per_element: int = 4
                  ) -> BodyInvariants:
        """Integrate the invariants of a clamped :class:`~flexarm_env.fem.link.LinkMesh`.

        Gauss quadrature with 4 points an element integrates the products of Hermite cubics
        (degree 6) exactly.
        """
        x, w = mesh.gauss_points(points_per_element)
        shapes = mesh.shape(x)  # (npts, 4, n): u, v, w, phi
        S = shapes[:, :3, :]
        phi = shapes[:, 3, :]
        dm = mass_per_length * w
        x0 = np.zeros((x.size, 3))
        x0[:, 0] = x
        n = S.shape[2]

        mass = float(dm.sum())
        c0 = dm @ x0
        C1 = np.einsum("p,pak->ak", dm, S)
        E0 = np.einsum("p,pa,pb->ab", dm, x0, x0)
        D = np.einsum("p,pa,pbk->abk", dm, x0, S)
        Sab = np.einsum("p,pak,pbl->abkl", dm, S, S)
        I_rot = np.zeros((3, 3))
        I_rot[0, 0] = rho_Ip * float(w.sum())
        P = np.zeros((3, n))
        P[0] = rho_Ip * (w @ phi)
        M_rot = rho_Ip * np.einsum("p,pk,pl->kl", w, phi, phi)

        for body in lumped:
            if body.mass == 0.0 and not any(body.inertia):
                continue
            mb = float(body.mass)
            pos = np.asarray(body.position, dtype=float)
            Sk = np.asarray(body.displacement_map, dtype=float)
            Psi = np.asarray(body.rotation_map, dtype=float)
            Ik = np.diag(np.asarray(body.inertia, dtype=float))
            mass += mb
            c0 = c0 + mb * pos
            C1 = C1 + mb * Sk
            E0 = E0 + mb * np.outer(pos, pos)
            D = D + mb * np.einsum("a,bk->abk", pos, Sk)
            Sab = Sab + mb * np.einsum("ak,bl->abkl", Sk, Sk)
            I_rot = I_rot + Ik
            P = P + Ik @ Psi
            M_rot = M_rot + Psi.T @ Ik @ Psi

        M_uu = np.einsum("aakl->kl", Sab) + M_rot
        return cls(mass=mass, c0=c0, C1=C1, E0=E0, D=D, Sab=Sab, I_rot=I_rot, P=P,
                   M_uu=0.5 * (M_uu + M_uu.T), K=np.asarray(mesh.stiffness, dtype=float),
                   tip_displacement=np.asarray(mesh.tip_displacement_map, dtype=float),
                   tip_rotation=np.asarray(mesh.tip_rotation_map, dtype=float),
                   length=float(mesh.nodes[-1]), dof_kinds=tuple(mesh.dof_kinds))

    def project(self, basis: np.ndarray, dof_kinds: tuple[str, ...] = ()) -> BodyInvariants:
        """Invariants in reduced coordinates ``eta`` with ``q = basis @ eta`` (exact map)."""
        B = np.asarray(basis, dtype=float)
        return BodyInvariants(
            mass=self.mass, c0=self.c0, C1=self.C1 @ B, E0=self.E0, D=self.D @ B,
            Sab=np.einsum("ki,abkl,lj->abij", B, self.Sab, B), I_rot=self.I_rot,
            P=self.P @ B, M_uu=B.T @ self.M_uu @ B, K=B.T @ self.K @ B,
            tip_displacement=self.tip_displacement @ B, tip_rotation=self.tip_rotation @ B,
            length=self.length, dof_kinds=dof_kinds)


def body_terms(inv: BodyInvariants, q: np.ndarray, u: np.ndarray, V: np.ndarray,
               Om: np.ndarray, g_body: np.ndarray):
    """Body mass matrix, velocity-product and gravity forces for a batch of states.

    Parameters
    ----------
    inv : the link's invariants (``n`` elastic coordinates)
    q, u : (B, n) elastic coordinates and rates
    V, Om : (B, 3) frame velocity and angular velocity, in frame axes
    g_body : (B, 3) gravity acceleration in frame axes

    Returns
    -------
    M_b : (B, 6+n, 6+n) mass matrix over the quasi-velocities ``(V, Omega, u)``
    h_vp : (B, 6+n) velocity-product part of the generalised inertia force (Kane)
    f_grav : (B, 6+n) generalised gravity force
    s : (B, 3) first mass moment ``int r dm`` (for the potential energy)
    """
    batch = q.shape[0]
    n = inv.n
    dtype = np.result_type(q, u, V, Om, g_body)
    Z = np.einsum("abkl,Bl->Babk", inv.Sab, q)             # int S_a^T (S_b q) dm
    Y = inv.D[None] + Z.transpose(0, 2, 1, 3)              # Y[a, b] = int r_a S_b dm
    s = inv.c0 + q @ inv.C1.T                              # int r dm
    R2 = (inv.E0 + np.einsum("cak,Bk->Bac", inv.D, q)     # int r_a r_c dm
          + np.einsum("Back,Bk->Bac", Y, q))
    J = np.trace(R2, axis1=1, axis2=2)[:, None, None] * np.eye(3) - R2
    M_Ou = np.einsum("cab,Babk->Bck", _EPS, Y) + inv.P      # int r x S dm + sum I_k Psi_k
    s_x = skew(s)

    M_b = np.empty((batch, 6 + n, 6 + n), dtype=dtype)
    M_b[:, 0:3, 0:3] = inv.mass * np.eye(3)
    M_b[:, 0:3, 3:6] = -s_x
    M_b[:, 3:6, 0:3] = s_x
    M_b[:, 0:3, 6:] = inv.C1
    M_b[:, 6:, 0:3] = inv.C1.T
    M_b[:, 3:6, 3:6] = J + inv.I_rot
    M_b[:, 3:6, 6:] = M_Ou
    M_b[:, 6:, 3:6] = M_Ou.transpose(0, 2, 1)
    M_b[:, 6:, 6:] = inv.M_uu

    W = np.einsum("Babk,Bk->Bab", Y, u)                    # int r_a (S u)_b dm
    Zu = np.einsum("abkl,Bl->Babk", inv.Sab, u)            # int S_a^T (S_b u) dm
    OxV = cross(Om, V)
    Su = u @ inv.C1.T
    F_vp = inv.mass * OxV + cross(Om, cross(Om, s)) + 2.0 * cross(Om, Su)
    JOm = np.einsum("Bab,Bb->Ba", J, Om)
    rot_momentum = Om @ inv.I_rot.T + u @ inv.P.T
    N_vp = (cross(s, OxV) + cross(Om, JOm + rot_momentum)
            + 2.0 * (Om * np.trace(W, axis1=1, axis2=2)[:, None]
                     - np.einsum("Bab,Ba->Bb", W, Om)))
    A = Om[:, :, None] * Om[:, None, :] - np.einsum("Ba,Ba->B", Om, Om)[:, None, None] * np.eye(3)
    Q_vp = (OxV @ inv.C1 + np.einsum("Bbc,Bcbk->Bk", A, Y)
            + 2.0 * np.einsum("Bbc,Bbck->Bk", skew(Om), Zu))
    h_vp = np.concatenate([F_vp, N_vp, Q_vp], axis=1)
    f_grav = np.concatenate([inv.mass * g_body, cross(s, g_body), g_body @ inv.C1], axis=1)
    return M_b, h_vp, f_grav, s
