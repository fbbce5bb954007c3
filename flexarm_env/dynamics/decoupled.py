"""The paper's approximate "decoupled" load model (Sec. 4.2-4.3, eq. 13-15).

The paper, unable to integrate its coupled equations, drops the rigid-flexible coupling: the
joint angles follow the rigid two-link arm under the joint torques, and the links vibrate as a
structure frozen at the current joint angles, loaded by

* equivalent tip forces (eq. 13): ``tau1 / L1`` normal to OA at A, and at B the sum of
  ``tau2 / L2`` normal to AB and ``tau1 / |OB|`` normal to OB;
* a twisting torque at link 1's tip (eq. 14): the in-plane force link 2 passes to link 1 at the
  joint, normal to link 1, times the offset between the two links' axes;
* gyroscopic couples at the tips (eq. 15): ``Jm1 phi1' (theta1' + gamma1')`` about link 1's
  local y axis and ``Jm2 (phi2' + phi1' cos theta2) (theta1' + gamma1' + theta2' + gamma2')``
  about link 2's, with ``phi'`` the tip twist rates, ``gamma'`` the tip slope rates and ``Jm``
  the link's mass moment of inertia about its axis, ``rho Ip L``;
* the links' weight as consistent distributed loads (the paper's eq. 11i).

The OCR of eq. 14 and 15b is garbled; the readings above are ours (see
``docs/paper_reproduction.md``). This is a model of the paper's approximation, kept to show how
far it is from the coupled model of :mod:`flexarm_env.dynamics.model`; it is not a physics model
to rely on (it has no energy balance: the equivalent forces are not work-conjugate to the joint
motion).

Numerics: the structure (:func:`~flexarm_env.fem.assembly.assemble_arm`, base clamped, joint 2
rigid, rotated by theta1) is re-assembled at every output sample; in between, the elastic
coordinates advance with the average-acceleration Newmark scheme (unconditionally stable, so the
kHz torsion modes cost nothing) in ``substeps`` steps, the joint angles with RK4 on the rigid
arm. The retained FE DOFs are link-local, so they carry over from one frozen structure to the
next.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
import scipy.linalg

from flexarm_env.config import ArmConfig
from flexarm_env.dynamics.model import FlexArmModel
from flexarm_env.dynamics.rotations import rot_z
from flexarm_env.fem import elements as el
from flexarm_env.fem.assembly import ArmAssembly, assemble_arm

__all__ = ["DecoupledModel", "DecoupledRun"]


@dataclass
class DecoupledRun:
    """Samples of a decoupled run: ``t (T,)``, joint ``theta, dtheta (T, 2)``, tip B position,
    velocity and angular velocity ``(T, 3)`` (world axes) and the rigid tip ``(T, 3)``."""

    t: np.ndarray
    theta: np.ndarray
    dtheta: np.ndarray
    tip: np.ndarray
    tip_rigid: np.ndarray
    tip_velocity: np.ndarray
    tip_angular_velocity: np.ndarray
    wall_time: float

    def columns(self) -> dict[str, np.ndarray]:
        """Named columns, as in :data:`flexarm_env.analysis.run.COLUMNS`."""
        out = {"t": self.t, "theta1": self.theta[:, 0], "theta2": self.theta[:, 1],
               "dtheta1": self.dtheta[:, 0], "dtheta2": self.dtheta[:, 1]}
        for i, a in enumerate("xyz"):
            out[f"tipB_{a}"] = self.tip[:, i]
            out[f"tipB_rigid_{a}"] = self.tip_rigid[:, i]
            out[f"tipB_v{a}"] = self.tip_velocity[:, i]
            out[f"tipB_w{a}"] = self.tip_angular_velocity[:, i]
        out["ob_flex"] = np.linalg.norm(self.tip, axis=1)
        out["ob_rigid"] = np.linalg.norm(self.tip_rigid, axis=1)
        return out


class DecoupledModel:
    """The decoupled load model of one config (see the module docstring).

    Parameters
    ----------
    cfg : ArmConfig
    elements_per_link : optional override of the config's mesh.
    axis_offset : distance [m] between the axes of link 1 and link 2 at the joint (the lever of
        the eq. 14 twisting torque); default half the sum of the links' thicknesses
        ``sqrt(12 min(Iy, Iz) / A)`` (stacked strips).
    """

    def __init__(self, cfg: ArmConfig, elements_per_link: int | None = None,
                 axis_offset: float | None = None):
        self.config = cfg
        self.n = int(elements_per_link or cfg.discretization.elements_per_link)
        self.element = cfg.discretization.element
        self.space = self.element == "space"
        self.dpn = 6 if self.space else 3
        self.nt = 3 if self.space else 2
        # The rigid arm: the coupled model's M(q) at zero deformation, joint rows only.
        self._rigid = FlexArmModel(cfg, elements_per_link=1, modes=None)
        if axis_offset is None:
            h = [np.sqrt(12.0 * min(link.section.Iy, link.section.Iz) / link.section.area)
                 for link in cfg.links]
            axis_offset = 0.5 * (h[0] + h[1])
        self.axis_offset = float(axis_offset)
        self.lengths = tuple(float(link.length) for link in cfg.links)
        self.jm = tuple(link.rho_Ip * link.length for link in cfg.links)
        self.gravity = np.asarray(cfg.gravity, dtype=float)
        d = cfg.damping
        self._kv = d.kelvin_voigt + d.rayleigh_beta
        self._alpha = d.rayleigh_alpha

    # ---------------------------------------------------------------- pieces
    def structure(self, theta: np.ndarray) -> ArmAssembly:
        """The FE arm frozen at joint angles ``theta``: base clamped, joint 2 rigid."""
        rot = rot_z(np.array([float(theta[0])]))[0]
        return assemble_arm(self.config, float(theta[1]), "clamped", "rigid",
                            elements_per_link=self.n, rotation=rot)

    def rigid_accelerations(self, theta: np.ndarray, dtheta: np.ndarray,
                            tau: np.ndarray) -> np.ndarray:
        """Joint accelerations of the rigid two-link arm (gravity, centrifugal, Coriolis)."""
        m = self._rigid
        q = np.zeros((1, m.nq))
        qd = np.zeros((1, m.nq))
        q[0, :2], qd[0, :2] = theta, dtheta
        M, f = m.terms(q, qd)
        return np.linalg.solve(M[0, :2, :2], f[0, :2] + tau)

    def _node(self, node: int, kind: str) -> slice:
        start = node * self.dpn
        return slice(start, start + self.nt) if kind == "t" else slice(start + self.nt,
                                                                        start + self.dpn)

    def loads(self, asm: ArmAssembly, theta: np.ndarray, dtheta: np.ndarray, tau: np.ndarray,
              ydot: np.ndarray) -> np.ndarray:
        """Reduced load vector ``T^T F`` (eq. 11i, 13, 14, 15) on the frozen structure."""
        n, nt = self.n, self.nt
        full = np.zeros(asm.constraint.shape[0])
        # Distributed weight, consistent loads element by element.
        for e in range(asm.element_dofs.shape[0]):
            link = self.config.links[int(asm.element_link[e]) - 1]
            h = link.length / n
            t = asm.element_transforms[e]
            if self.space:
                lam = t[:3, :3]
                f_loc = el.space_frame_load(lam @ (link.mass_per_length * self.gravity), h)
            else:
                lam = t[:2, :2]
                f_loc = el.plane_frame_load(lam @ (link.mass_per_length * self.gravity[:2]), h)
            full[asm.element_dofs[e]] += t.T @ f_loc
        th1, th12 = theta[0], theta[0] + theta[1]
        x1 = np.array([np.cos(th1), np.sin(th1), 0.0])
        x2 = np.array([np.cos(th12), np.sin(th12), 0.0])
        ez = np.array([0.0, 0.0, 1.0])
        y1, y2 = np.cross(ez, x1), np.cross(ez, x2)
        L1, L2 = self.lengths
        A = L1 * x1
        B = A + L2 * x2
        ob = np.linalg.norm(B)
        f_a = tau[0] / L1 * y1                                        # eq. 13a
        f_b = tau[1] / L2 * y2 + tau[0] / ob * np.cross(ez, B / ob)  # eq. 13b-13e
        a_node, b_node = n, 2 * n + 1
        full[self._node(a_node, "t")] += f_a[:nt]
        full[self._node(b_node, "t")] += f_b[:nt]
        if self.space:
            # eq. 14: the joint force normal to link 1 times the offset of the link axes.
            t1 = self.axis_offset * float(f_b @ y1)
            full[self._node(a_node, "r")] += t1 * x1
            # eq. 15: gyroscopic couples from the tip twist and slope rates.
            rates = asm.expand(ydot)
            wa, wb = rates[self._node(a_node, "r")], rates[self._node(b_node, "r")]
            phi1, gam1 = float(wa @ x1), float(wa @ ez)
            phi2, gam2 = float(wb @ x2), float(wb @ ez)
            gc1 = self.jm[0] * phi1 * (dtheta[0] + gam1)
            gc2 = (self.jm[1] * (phi2 + phi1 * np.cos(theta[1]))
                   * (dtheta[0] + gam1 + dtheta[1] + gam2))
            full[self._node(a_node, "r")] += gc1 * y1
            full[self._node(b_node, "r")] += gc2 * y2
        return asm.constraint.T @ full

    # ---------------------------------------------------------------- run
    def simulate(self, duration: float, dt_out: float = 1e-3, substeps: int = 10,
                 x0: np.ndarray | None = None) -> DecoupledRun:
        """Run the config's torque profiles from its initial joint state (links at rest)."""
        if not (np.isfinite(duration) and duration > 0):
            raise ValueError(f"duration must be a positive number of seconds, got {duration!r}")
        start = time.perf_counter()
        prof = self.config.torques

        def torque(t: float) -> np.ndarray:
            return np.array([float(prof[0](t)), float(prof[1](t))])

        n_out = int(round(duration / dt_out)) + 1
        t_out = dt_out * np.arange(n_out)
        init = self.config.initial
        th = np.array(init.theta, dtype=float) if x0 is None else np.asarray(x0[:2], float)
        dth = np.array(init.dtheta, dtype=float) if x0 is None else np.asarray(x0[2:4], float)
        asm = self.structure(th)
        ndof = asm.ndof
        y, v = np.zeros(ndof), np.zeros(ndof)
        acc = np.zeros(ndof)
        h = dt_out / substeps
        thetas, dthetas = np.zeros((n_out, 2)), np.zeros((n_out, 2))
        tips, rigid = np.zeros((n_out, 3)), np.zeros((n_out, 3))
        vels, omegas = np.zeros((n_out, 3)), np.zeros((n_out, 3))
        L1, L2 = self.lengths
        nt = self.nt
        b_node = 2 * self.n + 1
        for k in range(n_out):
            t = t_out[k]
            asm = self.structure(th)
            K, M = asm.stiffness, asm.mass
            D = self._kv * K + self._alpha * M
            if k == 0:
                acc = np.linalg.solve(M, self.loads(asm, th, dth, torque(t), v) - K @ y)
            # Record.
            a1, a12 = th[0], th[0] + th[1]
            w1, w12 = dth[0], dth[0] + dth[1]
            r = np.array([L1 * np.cos(a1) + L2 * np.cos(a12),
                          L1 * np.sin(a1) + L2 * np.sin(a12), 0.0])
            vr = np.array([-L1 * np.sin(a1) * w1 - L2 * np.sin(a12) * w12,
                           L1 * np.cos(a1) * w1 + L2 * np.cos(a12) * w12, 0.0])
            disp, rate = asm.expand(y), asm.expand(v)
            db = np.zeros(3)
            db[:nt] = disp[self._node(b_node, "t")]
            vb = np.zeros(3)
            vb[:nt] = rate[self._node(b_node, "t")]
            wb = np.zeros(3)
            wr = rate[self._node(b_node, "r")]
            wb[3 - wr.size:] = wr
            thetas[k], dthetas[k] = th, dth
            rigid[k], tips[k] = r, r + db
            vels[k] = vr + vb
            omegas[k] = np.array([0.0, 0.0, w12]) + wb
            if k == n_out - 1:
                break
            # Elastic coordinates: Newmark (average acceleration) on the frozen structure.
            lu = scipy.linalg.lu_factor(K + (2.0 / h) * D + (4.0 / h**2) * M)
            for j in range(substeps):
                tj = t + (j + 1) * h
                f = self.loads(asm, th, dth, torque(tj), v)
                rhs = (f + M @ ((4.0 / h**2) * y + (4.0 / h) * v + acc)
                       + D @ ((2.0 / h) * y + v))
                y_new = scipy.linalg.lu_solve(lu, rhs)
                v_new = (2.0 / h) * (y_new - y) - v
                acc = (4.0 / h**2) * (y_new - y) - (4.0 / h) * v - acc
                y, v = y_new, v_new
            # Joint angles: RK4 on the rigid arm.
            def f_r(s: float, th_: np.ndarray, dth_: np.ndarray):
                return dth_, self.rigid_accelerations(th_, dth_, torque(s))

            k1 = f_r(t, th, dth)
            k2 = f_r(t + dt_out / 2, th + dt_out / 2 * k1[0], dth + dt_out / 2 * k1[1])
            k3 = f_r(t + dt_out / 2, th + dt_out / 2 * k2[0], dth + dt_out / 2 * k2[1])
            k4 = f_r(t + dt_out, th + dt_out * k3[0], dth + dt_out * k3[1])
            th = th + dt_out / 6 * (k1[0] + 2 * k2[0] + 2 * k3[0] + k4[0])
            dth = dth + dt_out / 6 * (k1[1] + 2 * k2[1] + 2 * k3[1] + k4[1])
        return DecoupledRun(t_out, thetas, dthetas, tips, rigid, vels, omegas,
                            time.perf_counter() - start)
