"""Coupled rigid-flexible Lagrangian model of the two-link flexible arm (paper eq. 7a, in full).

Generalised coordinates ``q = [theta1, theta2, q1, q2]``: the joint angles and the elastic
coordinates of link 1 and link 2 (clamped FE nodal values, or modal amplitudes). Each link is
clamped to its joint hub (a floating frame of reference). Link 1's frame is ``Rz(theta1)`` at the
origin. Link 2's frame sits on link 1's deformed tip: its origin is link 1's tip point and its
orientation is ``Rz(theta1) Rt(psi) Rz(theta2)``, with ``psi`` link 1's tip rotation
(twist, theta_y, theta_z) and ``Rt = Rz(psi_z) Ry(psi_y) Rx(psi_x)`` (paper eq. 2: slope about Z,
then twist about X1). That is how link 1's twist lifts link 2 out of the plane.

The kinetic energy is that of :mod:`flexarm_env.dynamics.body` summed over both links; the
equations of motion are Kane's equations with each link's frame velocities as quasi-velocities,

    M(q) qdd = sum_b J_b^T (f_grav,b - M_b kappa_b - h_vp,b) + [tau1, tau2, 0...] - K q - D qd,

with ``nu_b = J_b(q) qd`` the link's ``(V, Omega, u)`` and ``kappa_b = dJ_b/dt qd``. This is
exactly Lagrange's equation for ``T = 1/2 qd^T M(q) qd`` and ``V = 1/2 q^T K q + V_grav``: no
coupling term is scaled or dropped, and with no damping or input ``T + V`` is conserved.
Every routine is vectorised over a leading batch axis and accepts complex input, so
:meth:`FlexArmModel.linearize` differentiates by complex step (exact to round-off).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from flexarm_env.config import ArmConfig
from flexarm_env.dynamics.body import BodyInvariants, LumpedBody, body_terms, cross
from flexarm_env.dynamics.reduction import (
    BASES,
    coupled_basis,
    link_mode_counts,
    loaded_link1_mass,
    modal_basis,
)
from flexarm_env.dynamics.rotations import rot_x, rot_y, rot_z
from flexarm_env.fem.link import DEFORMATION_KINDS, mesh_link

_E3 = np.array([0.0, 0.0, 1.0])



def _mv(M: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Batched matrix-vector product ``(B, m, n) @ (B, n) -> (B, m)``."""
    return np.einsum("Bij,Bj->Bi", M, v)


def _mtv(M: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Batched transposed product ``M^T v``."""
    return np.einsum("Bji,Bj->Bi", M, v)


@dataclass(frozen=True)
class StateLayout:
    """Index layout of the generalised coordinates and of the state ``[q, qd]``.

    ``q = [theta1, theta2, q1 (n1), q2 (n2)]``; the state is ``x = [q, qd]`` of length ``2 nq``.
    """

    n1: int
    n2: int

    @property
    def nq(self) -> int:
        return 2 + self.n1 + self.n2

    @property
    def nx(self) -> int:
        return 2 * self.nq

    @property
    def theta(self) -> slice:
        return slice(0, 2)

    @property
    def link1(self) -> slice:
        return slice(2, 2 + self.n1)

    @property
    def link2(self) -> slice:
        return slice(2 + self.n1, self.nq)

    @property
    def elastic(self) -> slice:
        return slice(2, self.nq)

    def split(self, state: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(q, qd)`` views of a state (any leading batch shape)."""
        return state[..., : self.nq], state[..., self.nq:]


@dataclass(frozen=True)
class Energies:
    """Energies of a state (arrays over the batch) [J]."""

    kinetic: np.ndarray
    elastic: np.ndarray
    gravity: np.ndarray

    @property
    def potential(self) -> np.ndarray:
        return self.elastic + self.gravity

    @property
    def total(self) -> np.ndarray:
        return self.kinetic + self.elastic + self.gravity


class FlexArmModel:
    """The coupled dynamics of one arm configuration, built once from an :class:`ArmConfig`.

    Parameters
    ----------
    cfg : ArmConfig
        Links, hubs, payload, gravity, damping and discretisation.
    elements_per_link, element, axial : optional
        Override the config's discretisation.
    modes : "config", None, dict or pair of dicts
        Modal reduction: ``"config"`` uses ``cfg.discretization.modes`` (None there means the
        full FE model), ``None`` forces the full model, a dict ``{"inplane": 2, ...}`` sets the
        modes kept per link and kind, a pair of dicts sets them for link 1 and link 2.
    basis : "config", "clamped" or "coupled"
        The reduced basis (with ``modes``); ``"config"`` uses ``cfg.discretization.basis``.
        ``"clamped"``: each link's lowest clamped modes
        of each kind, link 1's with everything outboard lumped rigidly at its tip, the arm
        straight. ``"coupled"``: each link's share of the arm's lowest modes at rest over elbow
        angles, with joint 2 held and free (:func:`coupled_basis`), so that the reduced arm's
        modes follow the full model's away from the straight arm too.

    Notes
    -----
    Damping acts on the elastic coordinates only: ``D_i = (eta + beta) K_i + alpha M_uu,i`` for
    each link (Kelvin-Voigt ``eta``, Rayleigh ``alpha``, ``beta``); joint friction is not
    modelled. Link modes are clamped at the hub: they converge slowly to the modes of the arm
    with its joints free (torque-driven), so the default
    :class:`~flexarm_env.config.ModalReduction` keeps 5 bending modes of each kind, the fewest
    that track the full model within 1 % on Table 5 over 5 s (measured errors and the cost in
    frequency and RK4 substeps in ``docs/model_reduction.md``, the check in
    ``tests/test_dynamics.py``). The links are linear-elastic in their floating frames; with
    ``geometric_stiffening`` (the config's, default True) their second-order axial
    foreshortening is kept (:mod:`flexarm_env.dynamics.body`), link 1's tip included, so that
    link 2's centrifugal pull stiffens link 1 too.
    """

    def __init__(self, cfg: ArmConfig, *, elements_per_link: int | None = None,
                 element: str | None = None, axial: bool | None = None,
                 modes: str | dict | tuple[dict, dict] | None = "config",
                 basis: str = "config", geometric_stiffening: bool | None = None):
        disc = cfg.discretization
        self.config = cfg
        self.geometric_stiffening = (cfg.geometric_stiffening if geometric_stiffening is None
                                     else bool(geometric_stiffening))
        self.element = element or disc.element
        self.elements_per_link = int(elements_per_link or disc.elements_per_link)
        self.axial = disc.axial if axial is None else bool(axial)
        if basis == "config":
            basis = disc.basis
        if basis not in BASES:
            raise ValueError(f"basis must be one of {BASES}, got {basis!r}")
        self.basis = basis
        if modes == "config":
            modes = None if disc.link_modes is None else tuple(
                {kind: getattr(m, kind) for kind in DEFORMATION_KINDS} for m in disc.link_modes)
        if isinstance(modes, (tuple, list)):
            if len(modes) != 2:
                raise ValueError(f"modes must be a dict or a pair of dicts (link 1, link 2), "
                                 f"got {len(modes)} entries")
            self.modes = tuple(self._kept(m) for m in modes)
        else:
            self.modes = None if modes is None else self._kept(modes)
        self.gravity = np.asarray(cfg.gravity, dtype=float)

        meshes = [mesh_link(link, self.elements_per_link, self.element, self.axial)
                  for link in cfg.links]
        self.meshes = tuple(meshes)
        zero = [np.zeros((3, m.stiffness.shape[0])) for m in meshes]
        hub1, hub2 = cfg.hubs
        lumped1 = (LumpedBody(hub1.mass, tuple(hub1.inertia), np.zeros(3), zero[0], zero[0]),)
        lumped2 = (
            LumpedBody(hub2.mass, tuple(hub2.inertia), np.zeros(3), zero[1], zero[1]),
            LumpedBody(cfg.payload.mass, tuple(cfg.payload.inertia),
                       np.array([cfg.links[1].length, 0.0, 0.0]),
                       meshes[1].tip_displacement_map, meshes[1].tip_rotation_map),
        )
        full = [BodyInvariants.from_mesh(m, link.mass_per_length, link.rho_Ip, lumped,
                                         stiffening=self.geometric_stiffening)
                for m, link, lumped in zip(meshes, cfg.links, (lumped1, lumped2), strict=True)]
        self.full_bodies = tuple(full)
        if self.modes is None:
            self.bodies = self.full_bodies
            self.mode_frequencies_hz = (None, None)
            self.mode_kinds = (tuple(full[0].dof_kinds), tuple(full[1].dof_kinds))
            self.bases = (None, None)
        else:
            (self.bodies, self.mode_kinds, self.mode_frequencies_hz,
             self.bases) = self._reduce(full)
        self.layout = StateLayout(self.bodies[0].n, self.bodies[1].n)

        lay = self.layout
        self.K = np.zeros((lay.nq, lay.nq))
        self.D = np.zeros((lay.nq, lay.nq))
        d = cfg.damping
        for body, sl in zip(self.bodies, (lay.link1, lay.link2), strict=True):
            self.K[sl, sl] = body.K
            stiffness_prop = d.kelvin_voigt + d.rayleigh_beta
            self.D[sl, sl] = stiffness_prop * body.K + d.rayleigh_alpha * body.M_uu
        self._a0 = np.array([cfg.links[0].length, 0.0, 0.0])

    # ------------------------------------------------------------------ construction
    def _kept(self, counts) -> dict[str, int]:
        """Mode counts of one link, with the kinds this element or mesh lacks set to 0."""
        kept = dict(counts)
        if self.element == "plane":
            kept = {k: (v if k in ("inplane", "axial") else 0) for k, v in kept.items()}
        if not self.axial:
            kept["axial"] = 0
        return kept

    def _reduce(self, full):
        """Project both links onto the reduced basis ``self.basis`` (the ``basis`` parameter)."""
        counts = (link_mode_counts(self.modes, 0), link_mode_counts(self.modes, 1))
        if self.basis == "coupled":
            bases, kinds, freqs = coupled_basis(full, counts)
        else:
            # Link 1 with everything outboard (straight, rigid) lumped at its tip.
            masses = (loaded_link1_mass(full), full[1].M_uu)
            bases, kinds, freqs = zip(*(modal_basis(body.K, M, body.dof_kinds, c)
                                        for body, M, c in zip(full, masses, counts,
                                                              strict=True)), strict=True)
        bodies = tuple(body.project(b, k) for body, b, k in zip(full, bases, kinds, strict=True))
        return bodies, tuple(kinds), tuple(freqs), tuple(bases)

    @property
    def nq(self) -> int:
        return self.layout.nq

    @property
    def nx(self) -> int:
        return self.layout.nx

    # ------------------------------------------------------------------ kinematics
    def frames(self, q: np.ndarray):
        """Link frames for a batch of coordinates ``q (B, nq)``.

        Returns ``(R1, R2, A, Q)``: the world orientations of both link frames (B, 3, 3), the
        position of link 2's origin (link 1's deformed tip) in world axes (B, 3), and link 2's
        orientation relative to link 1 (B, 3, 3).
        """
        lay, b1 = self.layout, self.bodies[0]
        q1 = q[:, lay.link1]
        psi = q1 @ b1.tip_rotation.T
        Rt = rot_z(psi[:, 2]) @ rot_y(psi[:, 1]) @ rot_x(psi[:, 0])
        Q = Rt @ rot_z(q[:, 1])
        R1 = rot_z(q[:, 0])
        a = self._a0 + q1 @ b1.tip_displacement.T
        a[:, 0] -= 0.5 * np.einsum("Bk,kl,Bl->B", q1, b1.H_tip, q1)
        return R1, R1 @ Q, _mv(R1, a), Q

    def _chain(self, q: np.ndarray, qd: np.ndarray):
        """Quasi-velocities, their Jacobians and velocity-product rates for both links."""
        lay = self.layout
        b1 = self.bodies[0]
        batch = q.shape[0]
        dtype = np.result_type(q, qd)
        q1, qd1 = q[:, lay.link1], qd[:, lay.link1]
        th2, dth1, dth2 = q[:, 1], qd[:, 0], qd[:, 1]
        R1 = rot_z(q[:, 0])

        # Link 1: V = 0, Omega = dtheta1 e3, u = qd1.
        J1 = np.zeros((batch, 6 + lay.n1, lay.nq), dtype=dtype)
        J1[:, 5, 0] = 1.0
        J1[:, 6:, lay.link1] = np.eye(lay.n1)
        Om1 = np.zeros((batch, 3), dtype=dtype)
        Om1[:, 2] = dth1
        V1 = np.zeros((batch, 3), dtype=dtype)

        # Link 2: frame on link 1's deformed tip, foreshortened by -1/2 q1^T H_tip q1 along x.
        Tpsi = b1.tip_rotation
        Hq1 = q1 @ b1.H_tip
        Ta = np.broadcast_to(b1.tip_displacement, (batch, 3, lay.n1)).astype(dtype)
        Ta[:, 0, :] -= Hq1                                   # d a / d q1
        a = self._a0 + np.einsum("Bak,Bk->Ba", Ta, q1)
        a[:, 0] += 0.5 * np.einsum("Bk,Bk->B", Hq1, q1)
        ad = np.einsum("Bak,Bk->Ba", Ta, qd1)
        psi = q1 @ Tpsi.T
        psid = qd1 @ Tpsi.T
        cx, sx = np.cos(psi[:, 0]), np.sin(psi[:, 0])
        cy, sy = np.cos(psi[:, 1]), np.sin(psi[:, 1])
        zeros, ones = np.zeros_like(cx), np.ones_like(cx)
        # Body angular velocity of Rz Ry Rx: omega_t = E(psi) psid, and dE/dt psid.
        E = np.stack([np.stack([ones, zeros, -sy], -1), np.stack([zeros, cx, sx * cy], -1),
                      np.stack([zeros, -sx, cx * cy], -1)], -2)
        dE_dx = np.stack([np.stack([zeros, zeros, zeros], -1),
                          np.stack([zeros, -sx, cx * cy], -1),
                          np.stack([zeros, -cx, -sx * cy], -1)], -2)
        dE_dy = np.stack([np.stack([zeros, zeros, -cy], -1),
                          np.stack([zeros, zeros, -sx * sy], -1),
                          np.stack([zeros, zeros, -cx * sy], -1)], -2)
        omega_t = _mv(E, psid)
        kappa_t = _mv(dE_dx, psid) * psid[:, 0:1] + _mv(dE_dy, psid) * psid[:, 1:2]
        Rt = rot_z(psi[:, 2]) @ rot_y(psi[:, 1]) @ rot_x(psi[:, 0])
        Rz2 = rot_z(th2)
        Q = Rt @ Rz2
        Qt = Q.transpose(0, 2, 1)
        Rz2t = Rz2.transpose(0, 2, 1)

        v_A1 = cross(Om1, a) + ad
        V2 = _mv(Qt, v_A1)
        omega_t2 = _mv(Rz2t, omega_t)
        omega_Q = omega_t2.copy()
        omega_Q[:, 2] += dth2
        Qt_e3 = Q[:, 2, :]
        Om2 = Qt_e3 * dth1[:, None] + omega_Q
        kappa_V = (-cross(omega_Q, V2) + _mv(Qt, cross(Om1, ad))
                   - Q[:, 0, :] * np.einsum("Bk,kl,Bl->B", qd1, b1.H_tip, qd1)[:, None])
        e3_dth2 = np.zeros((batch, 3), dtype=dtype)
        e3_dth2[:, 2] = dth2
        kappa_O = (-cross(omega_Q, Qt_e3 * dth1[:, None]) - cross(e3_dth2, omega_t2)
                   + _mv(Rz2t, kappa_t))

        J2 = np.zeros((batch, 6 + lay.n2, lay.nq), dtype=dtype)
        e3_x_a = np.zeros_like(a)
        e3_x_a[:, 0] = -a[:, 1]
        e3_x_a[:, 1] = a[:, 0]
        J2[:, 0:3, 0] = _mv(Qt, e3_x_a)
        J2[:, 0:3, lay.link1] = Qt @ Ta
        J2[:, 3:6, 0] = Qt_e3
        J2[:, 5, 1] = 1.0
        J2[:, 3:6, lay.link1] = Rz2t @ E @ Tpsi
        J2[:, 6:, lay.link2] = np.eye(lay.n2)
        kappa2 = np.zeros((batch, 6 + lay.n2), dtype=dtype)
        kappa2[:, 0:3] = kappa_V
        kappa2[:, 3:6] = kappa_O

        g1 = np.einsum("Bji,j->Bi", R1, self.gravity)
        g2 = _mtv(Q, g1)
        return ((J1, V1, Om1, qd1, g1, None), (J2, V2, Om2, qd[:, lay.link2], g2, kappa2), a)

    # ------------------------------------------------------------------ dynamics
    def terms(self, q: np.ndarray, qd: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Mass matrix ``M (B, nq, nq)`` and generalised force without joint torques ``f (B, nq)``
        (gravity, velocity products, stiffness and damping), so that ``M qdd = f + tau``."""
        M, f, _ = self._terms(q, qd)
        return M, f

    def _terms(self, q, qd):
        """``(M, f, V_grav)`` for a batch; see :meth:`terms`."""
        lay = self.layout
        body_states, body_states2, a = self._chain(q, qd)
        dtype = np.result_type(q, qd)
        batch = q.shape[0]
        M = np.zeros((batch, lay.nq, lay.nq), dtype=dtype)
        f = -(q @ self.K.T) - (qd @ self.D.T)
        v_grav = np.zeros(batch, dtype=dtype)
        sl = (lay.link1, lay.link2)
        for i, (J, V, Om, u, g_b, kappa) in enumerate((body_states, body_states2)):
            body = self.bodies[i]
            M_b, h_vp, f_grav, s = body_terms(body, q[:, sl[i]], u, V, Om, g_b)
            rhs_b = f_grav - h_vp
            if kappa is not None:
                rhs_b = rhs_b - _mv(M_b, kappa)
            M = M + J.transpose(0, 2, 1) @ M_b @ J
            f = f + _mtv(J, rhs_b)
            v_grav = v_grav - np.einsum("Ba,Ba->B", g_b, s)
            if i == 1:
                v_grav = v_grav - body.mass * np.einsum("Ba,Ba->B", body_states[4], a)
        return M, f, v_grav

    def mass_matrix(self, q: np.ndarray) -> np.ndarray:
        """``M(q)``: (nq, nq) for one configuration, (B, nq, nq) for a batch."""
        q2 = np.atleast_2d(q)
        M, _, _ = self._terms(q2, np.zeros_like(q2))
        return M[0] if np.ndim(q) == 1 else M

    def accelerations(self, q: np.ndarray, qd: np.ndarray, torque: np.ndarray,
                      locked_joints: bool = False,
                      joint_accelerations: np.ndarray | None = None) -> np.ndarray:
        """``qdd`` for a batch ``q, qd (B, nq)``, ``torque (B, 2)``.

        With ``locked_joints`` both joint angles are held (``theta_dd = 0``); with
        ``joint_accelerations (B, 2)`` the joints follow a prescribed motion (an ideal servo).
        Either way the torque is ignored: the joints supply whatever reaction that takes.
        """
        M, f, _ = self._terms(q, qd)
        if locked_joints or joint_accelerations is not None:
            e = self.layout.elastic
            qdd = np.zeros_like(f)
            fe = f[:, e]
            if joint_accelerations is not None:
                qdd[:, :2] = joint_accelerations
                fe = fe - _mv(M[:, e, :2], qdd[:, :2])
            qdd[:, e] = np.linalg.solve(M[:, e, e], fe[..., None])[..., 0]
            return qdd
        f = f.copy()
        f[:, :2] = f[:, :2] + torque
        return np.linalg.solve(M, f[..., None])[..., 0]

    def rhs(self, state: np.ndarray, torque: np.ndarray, locked_joints: bool = False
            ) -> np.ndarray:
        """State derivative ``[qd, qdd]`` for one state (nx,) or a batch (B, nx)."""
        x = np.atleast_2d(state)
        tau = np.broadcast_to(np.asarray(torque), (x.shape[0], 2))
        q, qd = self.layout.split(x)
        qdd = self.accelerations(q, qd, tau, locked_joints)
        out = np.concatenate([qd, qdd], axis=1)
        return out[0] if np.ndim(state) == 1 else out

    def static_equilibrium(self, theta: np.ndarray, tol: float = 1e-12, max_iter: int = 20
                           ) -> np.ndarray:
        """Coordinates ``q`` at rest under gravity with the joints held at ``theta``.

        ``theta`` is (2,) or (B, 2); returns (nq,) or (B, nq). Newton's method on the elastic
        force balance ``f_e(q, 0) = 0`` (geometrically nonlinear: the full model, not its
        linearisation), with the exact complex-step Jacobian.
        """
        th = np.atleast_2d(np.asarray(theta, dtype=float))
        lay = self.layout
        e = lay.elastic
        ne = lay.nq - 2
        chunk = max(1, 4096 // (ne + 1))  # bounds the complex-step batch's memory
        if th.shape[0] > chunk:
            q = np.concatenate([self.static_equilibrium(th[i:i + chunk], tol, max_iter)
                                for i in range(0, th.shape[0], chunk)])
            return q[0] if np.ndim(theta) == 1 else q
        q = np.zeros((th.shape[0], lay.nq))
        q[:, :2] = th
        h = 1e-30
        for _ in range(max_iter):
            Qc = np.repeat(q.astype(complex), ne + 1, axis=0)
            Qc = Qc.reshape(th.shape[0], ne + 1, lay.nq)
            Qc[:, 1:, e] += 1j * h * np.eye(ne)
            Qc = Qc.reshape(-1, lay.nq)
            _, f, _ = self._terms(Qc, np.zeros_like(Qc))
            f = f[:, e].reshape(th.shape[0], ne + 1, ne)
            residual = f[:, 0].real
            jac = (f[:, 1:].imag / h).transpose(0, 2, 1)
            dq = np.linalg.solve(jac, -residual[..., None])[..., 0]
            q[:, e] += dq
            scale = np.maximum(1.0, np.abs(q[:, e]).max(axis=1))
            if np.all(np.abs(dq).max(axis=1) <= tol * scale):
                break
        else:
            raise RuntimeError("static equilibrium did not converge")
        return q[0] if np.ndim(theta) == 1 else q

    # ------------------------------------------------------------------ energy
    def energies(self, state: np.ndarray) -> Energies:
        """Kinetic, elastic and gravitational energy of a state or a batch of states (numpy;
        :func:`flexarm_env.dynamics.kernel.energies` is the compiled one)."""
        x = np.atleast_2d(state)
        q, qd = self.layout.split(x)
        M, _, v_grav = self._terms(q, qd)
        kinetic = 0.5 * np.einsum("Bi,Bij,Bj->B", qd, M, qd)
        elastic = 0.5 * np.einsum("Bi,ij,Bj->B", q, self.K, q)
        if np.ndim(state) == 1:
            return Energies(float(kinetic[0]), float(elastic[0]), float(v_grav[0]))
        return Energies(kinetic, elastic, v_grav)

    def input_power(self, state: np.ndarray, torque: np.ndarray) -> np.ndarray:
        """Power of the joint torques ``tau . theta_dot`` [W]."""
        qd = self.layout.split(np.asarray(state))[1]
        return np.sum(np.asarray(torque) * qd[..., :2], axis=-1)

    def damping_power(self, state: np.ndarray) -> np.ndarray:
        """Power dissipated by structural damping ``qd^T D qd`` [W]."""
        qd = self.layout.split(np.asarray(state))[1]
        return np.einsum("...i,ij,...j->...", qd, self.D, qd)

    # ------------------------------------------------------------------ linearisation
    def linearize(self, state: np.ndarray, torque: np.ndarray, *, method: str = "complex",
                  locked_joints: bool = False, eps: float | None = None
                  ) -> tuple[np.ndarray, np.ndarray]:
        """Jacobians ``A = d rhs / d state`` (nx, nx) and ``B = d rhs / d torque`` (nx, 2).

        ``method="complex"`` differentiates by complex step (exact to round-off, one batched
        evaluation); ``"central"`` by central differences with step ``eps`` (default
        ``1e-6`` relative) in the state and a unit step in the torque (exact: the right-hand
        side is affine in it). With ``locked_joints`` the joint rows and columns are dropped:
        ``A`` is then over the elastic state ``[q_e, qd_e]`` and ``B`` is empty.
        """
        x0 = np.asarray(state, dtype=float)
        tau0 = np.asarray(torque, dtype=float)
        nx = x0.size
        lay = self.layout
        n_in = 0 if locked_joints else 2
        dirs = np.eye(nx + n_in)
        if method == "complex":
            h = 1e-30 if eps is None else eps
            X = x0 + 1j * h * dirs[:, :nx]
            T = tau0 + 1j * h * dirs[:, nx:] if n_in else np.broadcast_to(tau0, (nx, 2))
            F = self.rhs(X, T, locked_joints)
            Jac = (F.imag / h).T
        elif method == "central":
            h = 1e-6 if eps is None else eps
            scale = np.maximum(1.0, np.abs(np.concatenate([x0, tau0[:n_in]])))
            # The right-hand side is affine in the torque: a unit step there is exact and
            # avoids round-off on the large elastic accelerations.
            steps = np.concatenate([h * scale[:nx], scale[nx:]])
            X = x0 + steps[:, None] * dirs[:, :nx]
            T = (tau0 + steps[:, None] * dirs[:, nx:]) if n_in else np.broadcast_to(tau0, (nx, 2))
            Fp = self.rhs(X, T, locked_joints)
            X = x0 - steps[:, None] * dirs[:, :nx]
            T = (tau0 - steps[:, None] * dirs[:, nx:]) if n_in else T
            Fm = self.rhs(X, T, locked_joints)
            Jac = ((Fp - Fm) / (2 * steps[:, None])).T
        else:
            raise ValueError(f"method must be 'complex' or 'central', got {method!r}")
        A, B = Jac[:, :nx], Jac[:, nx:]
        if locked_joints:
            keep = np.r_[np.arange(2, lay.nq), lay.nq + np.arange(2, lay.nq)]
            return A[np.ix_(keep, keep)], B[keep]
        return A, B
