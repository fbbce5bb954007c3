"""Compiled (numba) right-hand side and RK4 control-period stepper of the coupled model.

The same equations as :class:`~flexarm_env.dynamics.model.FlexArmModel` (which stays the
reference implementation: vectorised numpy, complex-step capable), written as scalar loops for
one arm at a time so that a whole control period of a batch of arms is a single compiled call.
``tests/test_kernel.py`` checks the two agree to round-off. When numba is not importable, or
``FLEXARM_NO_NUMBA=1`` is set, :func:`available` is False and callers fall back to numpy.
"""

from __future__ import annotations

import os

import numpy as np

try:  # pragma: no cover - exercised by whichever branch the machine has
    if os.environ.get("FLEXARM_NO_NUMBA", "") not in ("", "0"):
        raise ImportError("disabled by FLEXARM_NO_NUMBA")
    from numba import njit
    _NUMBA = True
except ImportError:  # pragma: no cover
    _NUMBA = False

    def njit(*args, **kwargs):
        def wrap(fn):
            return fn
        return wrap(args[0]) if args and callable(args[0]) else wrap


def available() -> bool:
    """Whether the compiled kernel can be used."""
    return _NUMBA


@njit(cache=True)
def _cross(a, b, out):
    out[0] = a[1] * b[2] - a[2] * b[1]
    out[1] = a[2] * b[0] - a[0] * b[2]
    out[2] = a[0] * b[1] - a[1] * b[0]


@njit(cache=True)
def _body(mass, c0, C1, E0, D, Sab, I_rot, P, M_uu, q, u, V, Om, g, M_b, r_b):
    """Fill ``M_b`` (6+n, 6+n) and ``r_b = f_grav - h_vp`` (6+n); return ``s = int r dm``."""
    n = q.shape[0]
    Z = np.zeros((3, 3, n))
    Zu = np.zeros((3, 3, n))
    for a in range(3):
        for b in range(3):
            for k in range(n):
                zq = 0.0
                zu = 0.0
                for m in range(n):
                    w = Sab[a, b, k, m]
                    zq += w * q[m]
                    zu += w * u[m]
                Z[a, b, k] = zq
                Zu[a, b, k] = zu
    Y = np.empty((3, 3, n))
    for a in range(3):
        for b in range(3):
            for k in range(n):
                Y[a, b, k] = D[a, b, k] + Z[b, a, k]
    s = np.empty(3)
    Su = np.empty(3)
    for a in range(3):
        acc = c0[a]
        acc_u = 0.0
        for k in range(n):
            acc += C1[a, k] * q[k]
            acc_u += C1[a, k] * u[k]
        s[a] = acc
        Su[a] = acc_u
    R2 = np.empty((3, 3))
    W = np.empty((3, 3))
    for a in range(3):
        for c in range(3):
            acc = E0[a, c]
            acc_w = 0.0
            for k in range(n):
                acc += (D[c, a, k] + Y[a, c, k]) * q[k]
                acc_w += Y[a, c, k] * u[k]
            R2[a, c] = acc
            W[a, c] = acc_w
    tr = R2[0, 0] + R2[1, 1] + R2[2, 2]
    J = -R2
    for a in range(3):
        J[a, a] += tr

    # Mass matrix over (V, Omega, u).
    M_b[:, :] = 0.0
    for a in range(3):
        M_b[a, a] = mass
    M_b[0, 4] = s[2]
    M_b[0, 5] = -s[1]
    M_b[1, 3] = -s[2]
    M_b[1, 5] = s[0]
    M_b[2, 3] = s[1]
    M_b[2, 4] = -s[0]
    for a in range(3):
        for b in range(3):
            M_b[3 + a, b] = M_b[b, 3 + a]
            M_b[3 + a, 3 + b] = J[a, b] + I_rot[a, b]
    for k in range(n):
        for a in range(3):
            M_b[a, 6 + k] = C1[a, k]
            M_b[6 + k, a] = C1[a, k]
        m0 = Y[1, 2, k] - Y[2, 1, k] + P[0, k]
        m1 = Y[2, 0, k] - Y[0, 2, k] + P[1, k]
        m2 = Y[0, 1, k] - Y[1, 0, k] + P[2, k]
        M_b[3, 6 + k] = m0
        M_b[4, 6 + k] = m1
        M_b[5, 6 + k] = m2
        M_b[6 + k, 3] = m0
        M_b[6 + k, 4] = m1
        M_b[6 + k, 5] = m2
        for m in range(n):
            M_b[6 + k, 6 + m] = M_uu[k, m]

    # Velocity products (Kane) and gravity.
    OxV = np.empty(3)
    _cross(Om, V, OxV)
    Oxs = np.empty(3)
    _cross(Om, s, Oxs)
    OxOxs = np.empty(3)
    _cross(Om, Oxs, OxOxs)
    OxSu = np.empty(3)
    _cross(Om, Su, OxSu)
    JOm = np.empty(3)
    for a in range(3):
        acc = 0.0
        for b in range(3):
            acc += J[a, b] * Om[b] + I_rot[a, b] * Om[b]
        for k in range(n):
            acc += P[a, k] * u[k]
        JOm[a] = acc
    OxJOm = np.empty(3)
    _cross(Om, JOm, OxJOm)
    sxOxV = np.empty(3)
    _cross(s, OxV, sxOxV)
    sxg = np.empty(3)
    _cross(s, g, sxg)
    trW = W[0, 0] + W[1, 1] + W[2, 2]
    for a in range(3):
        WtOm = W[0, a] * Om[0] + W[1, a] * Om[1] + W[2, a] * Om[2]
        r_b[a] = mass * g[a] - (mass * OxV[a] + OxOxs[a] + 2.0 * OxSu[a])
        r_b[3 + a] = sxg[a] - (sxOxV[a] + OxJOm[a] + 2.0 * (Om[a] * trW - WtOm))
    om2 = Om[0] * Om[0] + Om[1] * Om[1] + Om[2] * Om[2]
    A = np.empty((3, 3))
    for a in range(3):
        for b in range(3):
            A[a, b] = Om[a] * Om[b]
        A[a, a] -= om2
    Sk = np.zeros((3, 3))
    Sk[0, 1] = -Om[2]
    Sk[0, 2] = Om[1]
    Sk[1, 0] = Om[2]
    Sk[1, 2] = -Om[0]
    Sk[2, 0] = -Om[1]
    Sk[2, 1] = Om[0]
    for k in range(n):
        acc = 0.0
        grav = 0.0
        for a in range(3):
            acc += OxV[a] * C1[a, k]
            grav += g[a] * C1[a, k]
            for b in range(3):
                acc += A[a, b] * Y[b, a, k] + 2.0 * Sk[a, b] * Zu[a, b, k]
        r_b[6 + k] = grav - acc
    return s


@njit(cache=True)
def _mm(A, B):
    """Small dense product ``A @ B`` by loops (no BLAS call overhead)."""
    m, k = A.shape
    n = B.shape[1]
    out = np.zeros((m, n))
    for i in range(m):
        for r in range(k):
            a = A[i, r]
            if a != 0.0:
                for j in range(n):
                    out[i, j] += a * B[r, j]
    return out


@njit(cache=True)
def _mtm(A, B):
    """Small dense product ``A.T @ B`` by loops."""
    k, m = A.shape
    n = B.shape[1]
    out = np.zeros((m, n))
    for r in range(k):
        for i in range(m):
            a = A[r, i]
            if a != 0.0:
                for j in range(n):
                    out[i, j] += a * B[r, j]
    return out


@njit(cache=True)
def _mv(A, x):
    m, n = A.shape
    out = np.zeros(m)
    for i in range(m):
        acc = 0.0
        for j in range(n):
            acc += A[i, j] * x[j]
        out[i] = acc
    return out


@njit(cache=True)
def _mtv(A, x):
    m, n = A.shape
    out = np.zeros(n)
    for i in range(m):
        xi = x[i]
        for j in range(n):
            out[j] += A[i, j] * xi
    return out


@njit(cache=True)
def _rot_z(a, R):
    c, s = np.cos(a), np.sin(a)
    R[:, :] = 0.0
    R[0, 0] = c
    R[0, 1] = -s
    R[1, 0] = s
    R[1, 1] = c
    R[2, 2] = 1.0


@njit(cache=True)
def accelerations(x, tau, params, qdd):
    """``qdd`` of one arm (state ``x``, torques ``tau``) into ``qdd``; ``params`` from
    :func:`pack`."""
    (n1, n2, b1, b2, Ta, Tpsi, a0, grav, Kmat, Dmat) = params
    nq = 2 + n1 + n2
    q = x[:nq]
    qd = x[nq:]
    q1 = q[2:2 + n1]
    q2 = q[2 + n1:]
    qd1 = qd[2:2 + n1]
    qd2 = qd[2 + n1:]
    dth1 = qd[0]
    dth2 = qd[1]
    M = np.zeros((nq, nq))
    f = np.zeros(nq)
    for i in range(nq):
        acc = 0.0
        for j in range(nq):
            acc -= Kmat[i, j] * q[j] + Dmat[i, j] * qd[j]
        f[i] = acc
    f[0] += tau[0]
    f[1] += tau[1]

    c1, s1 = np.cos(q[0]), np.sin(q[0])
    g1 = np.empty(3)
    g1[0] = c1 * grav[0] + s1 * grav[1]
    g1[1] = -s1 * grav[0] + c1 * grav[1]
    g1[2] = grav[2]

    # Link 1: V = 0, Omega = dtheta1 e3; quasi-velocity rows 5 and 6.. map to q rows 0 and 2..
    Om1 = np.zeros(3)
    Om1[2] = dth1
    V1 = np.zeros(3)
    Mb1 = np.empty((6 + n1, 6 + n1))
    rb1 = np.empty(6 + n1)
    _body(b1[0], b1[1], b1[2], b1[3], b1[4], b1[5], b1[6], b1[7], b1[8], q1, qd1, V1, Om1,
          g1, Mb1, rb1)
    rows = np.empty(1 + n1, dtype=np.int64)
    glob = np.empty(1 + n1, dtype=np.int64)
    rows[0] = 5
    glob[0] = 0
    for k in range(n1):
        rows[1 + k] = 6 + k
        glob[1 + k] = 2 + k
    for i in range(1 + n1):
        f[glob[i]] += rb1[rows[i]]
        for j in range(1 + n1):
            M[glob[i], glob[j]] += Mb1[rows[i], rows[j]]

    # Link 2 on link 1's deformed tip.
    a = a0.copy()
    ad = np.zeros(3)
    psi = np.zeros(3)
    psid = np.zeros(3)
    for r in range(3):
        for k in range(n1):
            a[r] += Ta[r, k] * q1[k]
            ad[r] += Ta[r, k] * qd1[k]
            psi[r] += Tpsi[r, k] * q1[k]
            psid[r] += Tpsi[r, k] * qd1[k]
    cx, sx = np.cos(psi[0]), np.sin(psi[0])
    cy, sy = np.cos(psi[1]), np.sin(psi[1])
    cz, sz = np.cos(psi[2]), np.sin(psi[2])
    E = np.zeros((3, 3))
    E[0, 0] = 1.0
    E[0, 2] = -sy
    E[1, 1] = cx
    E[1, 2] = sx * cy
    E[2, 1] = -sx
    E[2, 2] = cx * cy
    omega_t = _mv(E, psid)
    kappa_t = np.empty(3)
    kappa_t[0] = -cy * psid[2] * psid[1]
    kappa_t[1] = ((-sx * psid[1] + cx * cy * psid[2]) * psid[0]
                  - sx * sy * psid[2] * psid[1])
    kappa_t[2] = ((-cx * psid[1] - sx * cy * psid[2]) * psid[0]
                  - cx * sy * psid[2] * psid[1])
    # Rt = Rz(psi_z) Ry(psi_y) Rx(psi_x), written out.
    Rt = np.empty((3, 3))
    Rt[0, 0] = cz * cy
    Rt[0, 1] = cz * sy * sx - sz * cx
    Rt[0, 2] = cz * sy * cx + sz * sx
    Rt[1, 0] = sz * cy
    Rt[1, 1] = sz * sy * sx + cz * cx
    Rt[1, 2] = sz * sy * cx - cz * sx
    Rt[2, 0] = -sy
    Rt[2, 1] = cy * sx
    Rt[2, 2] = cy * cx
    Rz2 = np.empty((3, 3))
    _rot_z(q[1], Rz2)
    Q = _mm(Rt, Rz2)
    v_A1 = np.empty(3)
    _cross(Om1, a, v_A1)
    v_A1 += ad
    V2 = _mtv(Q, v_A1)
    omega_t2 = _mtv(Rz2, omega_t)
    omega_Q = omega_t2.copy()
    omega_Q[2] += dth2
    Qt_e3 = Q[2, :].copy()
    Om2 = Qt_e3 * dth1 + omega_Q
    tmp = np.empty(3)
    tmp2 = np.empty(3)
    kappa = np.zeros(6 + n2)
    _cross(omega_Q, V2, tmp)
    _cross(Om1, ad, tmp2)
    kV = _mtv(Q, tmp2) - tmp
    _cross(omega_Q, Qt_e3 * dth1, tmp)
    e3d = np.zeros(3)
    e3d[2] = dth2
    _cross(e3d, omega_t2, tmp2)
    kO = _mtv(Rz2, kappa_t) - tmp - tmp2
    for r in range(3):
        kappa[r] = kV[r]
        kappa[3 + r] = kO[r]
    J2 = np.zeros((6 + n2, nq))
    e3_x_a = np.zeros(3)
    e3_x_a[0] = -a[1]
    e3_x_a[1] = a[0]
    col0 = _mtv(Q, e3_x_a)
    QtTa = _mtm(Q, Ta)
    RET = _mtm(Rz2, _mm(E, Tpsi))
    for r in range(3):
        J2[r, 0] = col0[r]
        J2[3 + r, 0] = Qt_e3[r]
        for k in range(n1):
            J2[r, 2 + k] = QtTa[r, k]
            J2[3 + r, 2 + k] = RET[r, k]
    J2[5, 1] = 1.0
    for k in range(n2):
        J2[6 + k, 2 + n1 + k] = 1.0
    g2 = _mtv(Q, g1)
    Mb2 = np.empty((6 + n2, 6 + n2))
    rb2 = np.empty(6 + n2)
    _body(b2[0], b2[1], b2[2], b2[3], b2[4], b2[5], b2[6], b2[7], b2[8], q2, qd2, V2, Om2,
          g2, Mb2, rb2)
    rb2 -= _mv(Mb2, kappa)
    M += _mtm(J2, _mm(Mb2, J2))
    f += _mtv(J2, rb2)

    # Cholesky solve M qdd = f (M is symmetric positive definite).
    L = np.zeros((nq, nq))
    for j in range(nq):
        d = M[j, j]
        for k in range(j):
            d -= L[j, k] * L[j, k]
        if d <= 0.0:
            qdd[:] = np.nan
            return
        L[j, j] = np.sqrt(d)
        for i in range(j + 1, nq):
            acc = M[i, j]
            for k in range(j):
                acc -= L[i, k] * L[j, k]
            L[i, j] = acc / L[j, j]
    y = np.empty(nq)
    for i in range(nq):
        acc = f[i]
        for k in range(i):
            acc -= L[i, k] * y[k]
        y[i] = acc / L[i, i]
    for i in range(nq - 1, -1, -1):
        acc = y[i]
        for k in range(i + 1, nq):
            acc -= L[k, i] * qdd[k]
        qdd[i] = acc / L[i, i]


@njit(cache=True)
def _rhs(x, tau, params, out):
    nq = x.shape[0] // 2
    out[:nq] = x[nq:]
    accelerations(x, tau, params, out[nq:])


@njit(cache=True)
def rk4_period(states, torques, dt, substeps, params):
    """Advance every row of ``states (B, nx)`` by ``dt`` with ``torques (B, 2)`` held."""
    batch, nx = states.shape
    out = np.empty_like(states)
    h = dt / substeps
    k1 = np.empty(nx)
    k2 = np.empty(nx)
    k3 = np.empty(nx)
    k4 = np.empty(nx)
    xs = np.empty(nx)
    for b in range(batch):
        x = states[b].copy()
        tau = torques[b]
        for _ in range(substeps):
            _rhs(x, tau, params, k1)
            for i in range(nx):
                xs[i] = x[i] + 0.5 * h * k1[i]
            _rhs(xs, tau, params, k2)
            for i in range(nx):
                xs[i] = x[i] + 0.5 * h * k2[i]
            _rhs(xs, tau, params, k3)
            for i in range(nx):
                xs[i] = x[i] + h * k3[i]
            _rhs(xs, tau, params, k4)
            for i in range(nx):
                x[i] += (h / 6.0) * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
        out[b] = x
    return out


@njit(cache=True)
def rhs_batch(states, torques, params):
    """State derivatives of every row of ``states (B, nx)``."""
    out = np.empty_like(states)
    for b in range(states.shape[0]):
        _rhs(states[b], torques[b], params, out[b])
    return out


def pack(model) -> tuple:
    """The model's arrays in the layout :func:`accelerations` expects (contiguous float64)."""
    def body(inv):
        c = np.ascontiguousarray
        return (float(inv.mass), c(inv.c0, float), c(inv.C1, float), c(inv.E0, float),
                c(inv.D, float), c(inv.Sab, float), c(inv.I_rot, float), c(inv.P, float),
                c(inv.M_uu, float))
    b1, b2 = model.bodies
    return (int(b1.n), int(b2.n), body(b1), body(b2),
            np.ascontiguousarray(b1.tip_displacement, float),
            np.ascontiguousarray(b1.tip_rotation, float),
            np.array([model.config.links[0].length, 0.0, 0.0]),
            np.ascontiguousarray(model.gravity, float),
            np.ascontiguousarray(model.K, float), np.ascontiguousarray(model.D, float))
