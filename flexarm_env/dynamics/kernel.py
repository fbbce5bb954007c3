"""Compiled (numba) right-hand side and RK4 control-period stepper of the coupled model.

The same equations as :class:`~flexarm_env.dynamics.model.FlexArmModel` (which stays the
reference implementation: vectorised numpy, complex-step capable), written as scalar loops for
one arm at a time so that a whole control period of a batch of arms is a single compiled call.
``tests/test_dynamics.py`` checks the two agree to round-off. When numba is not importable, or
``FLEXARM_NO_NUMBA=1`` is set, :func:`available` is False and callers fall back to numpy.

Speed notes: every array a compiled function binds (argument, tuple item, view) costs an
atomic reference-count increment and decrement, so the per-arm hot path keeps 3-vectors in
float tuples, indexes the workspace instead of slicing it, and skips the structural zeros of
``Sab`` (stored row-compressed by :func:`pack`) and of the link-2 Jacobian. The per-arm
helpers are inlined into :func:`_rhs`, the one compiled call made per right-hand side.
"""

from __future__ import annotations

import os
import weakref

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


# Planes of the (7, 3, 3) workspace ``mat``.
_R2, _W, _J, _A, _SK, _RT, _Q = 0, 1, 2, 3, 4, 5, 6


@njit(cache=True)
def _cross(a, b):
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


@njit(cache=True)
def _set(t, i, v):
    """The 3-tuple ``t`` with item ``i`` replaced by ``v``."""
    return (v if i == 0 else t[0], v if i == 1 else t[1], v if i == 2 else t[2])


@njit(cache=True, inline="always")
def _body(body, q, u, V, Om, g, M_b, r_b, Z, Zu, Y, mat):
    """Fill ``M_b`` (6+n, 6+n), ``r_b = f_grav - h_vp`` (6+n); return ``s = int r dm``.

    ``V, Om, g`` are 3-tuples; ``Z, Zu, Y`` (3, 3, >= n) and ``mat`` (>= 5, 3, 3) are workspace.
    """
    mass, c0, C1, E0, D, S_ptr, S_idx, S_val, I_rot, P, M_uu = body
    n = q.shape[0]
    for a in range(3):
        for b in range(3):
            for k in range(n):
                row = (3 * a + b) * n + k
                zq = 0.0
                zu = 0.0
                for p in range(S_ptr[row], S_ptr[row + 1]):
                    w = S_val[p]
                    zq += w * q[S_idx[p]]
                    zu += w * u[S_idx[p]]
                Z[a, b, k] = zq
                Zu[a, b, k] = zu
    for a in range(3):
        for b in range(3):
            for k in range(n):
                Y[a, b, k] = D[a, b, k] + Z[b, a, k]
    s = (0.0, 0.0, 0.0)
    Su = (0.0, 0.0, 0.0)
    for a in range(3):
        acc = c0[a]
        acc_u = 0.0
        for k in range(n):
            acc += C1[a, k] * q[k]
            acc_u += C1[a, k] * u[k]
        s = _set(s, a, acc)
        Su = _set(Su, a, acc_u)
    for a in range(3):
        for c in range(3):
            acc = E0[a, c]
            acc_w = 0.0
            for k in range(n):
                acc += (D[c, a, k] + Y[a, c, k]) * q[k]
                acc_w += Y[a, c, k] * u[k]
            mat[_R2, a, c] = acc
            mat[_W, a, c] = acc_w
    tr = mat[_R2, 0, 0] + mat[_R2, 1, 1] + mat[_R2, 2, 2]
    for a in range(3):
        for b in range(3):
            mat[_J, a, b] = -mat[_R2, a, b]
        mat[_J, a, a] += tr

    # Mass matrix over (V, Omega, u).
    nb = 6 + n
    for i in range(nb):
        for j in range(nb):
            M_b[i, j] = 0.0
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
            M_b[3 + a, 3 + b] = mat[_J, a, b] + I_rot[a, b]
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
    OxV = _cross(Om, V)
    Oxs = _cross(Om, s)
    OxOxs = _cross(Om, Oxs)
    OxSu = _cross(Om, Su)
    JOm = (0.0, 0.0, 0.0)
    for a in range(3):
        acc = 0.0
        for b in range(3):
            acc += (mat[_J, a, b] + I_rot[a, b]) * Om[b]
        for k in range(n):
            acc += P[a, k] * u[k]
        JOm = _set(JOm, a, acc)
    OxJOm = _cross(Om, JOm)
    sxOxV = _cross(s, OxV)
    sxg = _cross(s, g)
    trW = mat[_W, 0, 0] + mat[_W, 1, 1] + mat[_W, 2, 2]
    for a in range(3):
        WtOm = mat[_W, 0, a] * Om[0] + mat[_W, 1, a] * Om[1] + mat[_W, 2, a] * Om[2]
        r_b[a] = mass * g[a] - (mass * OxV[a] + OxOxs[a] + 2.0 * OxSu[a])
        r_b[3 + a] = sxg[a] - (sxOxV[a] + OxJOm[a] + 2.0 * (Om[a] * trW - WtOm))
    om2 = Om[0] * Om[0] + Om[1] * Om[1] + Om[2] * Om[2]
    for a in range(3):
        for b in range(3):
            mat[_A, a, b] = Om[a] * Om[b]
        mat[_A, a, a] -= om2
    mat[_SK, 0, 0] = mat[_SK, 1, 1] = mat[_SK, 2, 2] = 0.0
    mat[_SK, 0, 1] = -Om[2]
    mat[_SK, 0, 2] = Om[1]
    mat[_SK, 1, 0] = Om[2]
    mat[_SK, 1, 2] = -Om[0]
    mat[_SK, 2, 0] = -Om[1]
    mat[_SK, 2, 1] = Om[0]
    for k in range(n):
        acc = 0.0
        grav = 0.0
        for a in range(3):
            acc += OxV[a] * C1[a, k]
            grav += g[a] * C1[a, k]
            for b in range(3):
                acc += mat[_A, a, b] * Y[b, a, k] + 2.0 * mat[_SK, a, b] * Zu[a, b, k]
        r_b[6 + k] = grav - acc
    return s


@njit(cache=True)
def workspace(n1, n2):
    """Scratch arrays for :func:`accelerations` (allocated once a batch, not a call)."""
    nq = 2 + n1 + n2
    nmax = max(n1, n2, 1)
    return (np.empty((3, 3, nmax)), np.empty((3, 3, nmax)), np.empty((3, 3, nmax)),
            np.empty((7, 3, 3)),
            np.empty((6 + n1, 6 + n1)), np.empty(6 + n1),
            np.empty((6 + n2, 6 + n2)), np.empty(6 + n2),
            np.empty((nq, nq)), np.empty(nq), np.empty((6, 2 + n1)), np.empty((6 + n2, nq)))


@njit(cache=True, inline="always")
def _assemble(x, tau, params, ws):
    """Fill ``ws``'s ``M`` (nq, nq) and ``f`` (nq) so that ``M qdd = f`` for one arm; return
    the gravity potential energy."""
    (n1, n2, b1, b2, Ta, Tpsi, a0, grav, Kmat, Dmat) = params
    (Z, Zu, Y, mat, Mb1, rb1, Mb2, rb2, M, f, J2, MJ) = ws
    nq = 2 + n1 + n2
    nf = 2 + n1  # coordinates that move link 2's frame: theta1, theta2, link 1's
    q = x[:nq]
    qd = x[nq:]
    q1 = q[2:nf]
    q2 = q[nf:]
    qd1 = qd[2:nf]
    qd2 = qd[nf:]
    dth1 = qd[0]
    dth2 = qd[1]
    for i in range(nq):
        acc = 0.0
        for j in range(nq):
            acc -= Kmat[i, j] * q[j] + Dmat[i, j] * qd[j]
            M[i, j] = 0.0
        f[i] = acc
    f[0] += tau[0]
    f[1] += tau[1]

    c1, s1 = np.cos(q[0]), np.sin(q[0])
    g1 = (c1 * grav[0] + s1 * grav[1], -s1 * grav[0] + c1 * grav[1], grav[2])

    # Link 1: V = 0, Omega = dtheta1 e3; quasi-velocity rows 5 and 6.. map to q rows 0 and 2..
    s_b = _body(b1, q1, qd1, (0.0, 0.0, 0.0), (0.0, 0.0, dth1), g1, Mb1, rb1, Z, Zu, Y, mat)
    v_grav = -(g1[0] * s_b[0] + g1[1] * s_b[1] + g1[2] * s_b[2])
    f[0] += rb1[5]
    M[0, 0] += Mb1[5, 5]
    for k in range(n1):
        f[2 + k] += rb1[6 + k]
        M[0, 2 + k] += Mb1[5, 6 + k]
        M[2 + k, 0] += Mb1[6 + k, 5]
        for m in range(n1):
            M[2 + k, 2 + m] += Mb1[6 + k, 6 + m]

    # Link 2 on link 1's deformed tip (all small vectors as scalars).
    ax, ay, az = a0[0], a0[1], a0[2]
    adx = ady = adz = 0.0
    px = py = pz = 0.0
    pdx = pdy = pdz = 0.0
    for k in range(n1):
        ax += Ta[0, k] * q1[k]
        ay += Ta[1, k] * q1[k]
        az += Ta[2, k] * q1[k]
        adx += Ta[0, k] * qd1[k]
        ady += Ta[1, k] * qd1[k]
        adz += Ta[2, k] * qd1[k]
        px += Tpsi[0, k] * q1[k]
        py += Tpsi[1, k] * q1[k]
        pz += Tpsi[2, k] * q1[k]
        pdx += Tpsi[0, k] * qd1[k]
        pdy += Tpsi[1, k] * qd1[k]
        pdz += Tpsi[2, k] * qd1[k]
    cx, sx = np.cos(px), np.sin(px)
    cy, sy = np.cos(py), np.sin(py)
    cz, sz = np.cos(pz), np.sin(pz)
    # Body angular velocity of Rt = Rz Ry Rx and its velocity-product rate.
    wtx = pdx - sy * pdz
    wty = cx * pdy + sx * cy * pdz
    wtz = -sx * pdy + cx * cy * pdz
    ktx = -cy * pdz * pdy
    kty = (-sx * pdy + cx * cy * pdz) * pdx - sx * sy * pdz * pdy
    ktz = (-cx * pdy - sx * cy * pdz) * pdx - cx * sy * pdz * pdy
    # Q = Rt Rz(theta2).
    Rt = mat[_RT]
    Q = mat[_Q]
    Rt[0, 0] = cz * cy
    Rt[0, 1] = cz * sy * sx - sz * cx
    Rt[0, 2] = cz * sy * cx + sz * sx
    Rt[1, 0] = sz * cy
    Rt[1, 1] = sz * sy * sx + cz * cx
    Rt[1, 2] = sz * sy * cx - cz * sx
    Rt[2, 0] = -sy
    Rt[2, 1] = cy * sx
    Rt[2, 2] = cy * cx
    c2, s2 = np.cos(q[1]), np.sin(q[1])
    for r in range(3):
        Q[r, 0] = Rt[r, 0] * c2 + Rt[r, 1] * s2
        Q[r, 1] = -Rt[r, 0] * s2 + Rt[r, 1] * c2
        Q[r, 2] = Rt[r, 2]
    # v_A1 = (dtheta1 e3) x a + ad; V2 = Q^T v_A1.
    vx = -dth1 * ay + adx
    vy = dth1 * ax + ady
    vz = adz
    V2 = (0.0, 0.0, 0.0)
    g2 = (0.0, 0.0, 0.0)
    for r in range(3):
        V2 = _set(V2, r, Q[0, r] * vx + Q[1, r] * vy + Q[2, r] * vz)
        g2 = _set(g2, r, Q[0, r] * g1[0] + Q[1, r] * g1[1] + Q[2, r] * g1[2])
    # omega_t2 = Rz2^T omega_t; omega_Q = omega_t2 + dtheta2 e3; Om2 = Q^T e3 dtheta1 + omega_Q.
    w2x = c2 * wtx + s2 * wty
    w2y = -s2 * wtx + c2 * wty
    w2z = wtz
    oqx, oqy, oqz = w2x, w2y, w2z + dth2
    e3x, e3y, e3z = Q[2, 0] * dth1, Q[2, 1] * dth1, Q[2, 2] * dth1
    Om2 = (e3x + oqx, e3y + oqy, e3z + oqz)
    # kappa_V = -omega_Q x V2 + Q^T ((dtheta1 e3) x ad)
    ux, uy, uz = -dth1 * ady, dth1 * adx, 0.0
    kappa = (
        -(oqy * V2[2] - oqz * V2[1]) + Q[0, 0] * ux + Q[1, 0] * uy + Q[2, 0] * uz,
        -(oqz * V2[0] - oqx * V2[2]) + Q[0, 1] * ux + Q[1, 1] * uy + Q[2, 1] * uz,
        -(oqx * V2[1] - oqy * V2[0]) + Q[0, 2] * ux + Q[1, 2] * uy + Q[2, 2] * uz,
        # kappa_O = -omega_Q x (Q^T e3 dtheta1) - (dtheta2 e3) x omega_t2 + Rz2^T kappa_t
        -(oqy * e3z - oqz * e3y) + dth2 * w2y + c2 * ktx + s2 * kty,
        -(oqz * e3x - oqx * e3z) - dth2 * w2x - s2 * ktx + c2 * kty,
        -(oqx * e3y - oqy * e3x) + ktz)

    # Jacobian of (V2, Omega2) with respect to the frame rates qd[:nf]; that of u2 is the
    # identity on qd[nf:] and is applied implicitly below.
    for k in range(n1):
        t0, t1, t2 = Ta[0, k], Ta[1, k], Ta[2, k]
        e0 = Tpsi[0, k] - sy * Tpsi[2, k]
        e1 = cx * Tpsi[1, k] + sx * cy * Tpsi[2, k]
        e2 = -sx * Tpsi[1, k] + cx * cy * Tpsi[2, k]
        for r in range(3):
            J2[r, 2 + k] = Q[0, r] * t0 + Q[1, r] * t1 + Q[2, r] * t2
        J2[3, 2 + k] = c2 * e0 + s2 * e1
        J2[4, 2 + k] = -s2 * e0 + c2 * e1
        J2[5, 2 + k] = e2
    for r in range(3):
        J2[r, 0] = -Q[0, r] * ay + Q[1, r] * ax
        J2[3 + r, 0] = Q[2, r]
        J2[r, 1] = 0.0
        J2[3 + r, 1] = 0.0
    J2[5, 1] = 1.0
    s_b = _body(b2, q2, qd2, V2, Om2, g2, Mb2, rb2, Z, Zu, Y, mat)
    v_grav -= (g2[0] * s_b[0] + g2[1] * s_b[1] + g2[2] * s_b[2]
               + b2[0] * (g1[0] * ax + g1[1] * ay + g1[2] * az))
    nb = 6 + n2
    for i in range(nb):
        acc = 0.0
        for j in range(6):
            acc += Mb2[i, j] * kappa[j]
        rb2[i] -= acc
    # M += J2^T Mb2 J2 and f += J2^T rb2 with J2 = [[J2_frame, 0], [0, I]].
    for i in range(nb):
        for j in range(nf):
            acc = 0.0
            for r in range(6):
                acc += Mb2[i, r] * J2[r, j]
            MJ[i, j] = acc
        for k in range(n2):
            MJ[i, nf + k] = Mb2[i, 6 + k]
    for i in range(nf):
        acc = 0.0
        for r in range(6):
            acc += J2[r, i] * rb2[r]
        f[i] += acc
        for j in range(nq):
            acc = 0.0
            for r in range(6):
                acc += J2[r, i] * MJ[r, j]
            M[i, j] += acc
    for k in range(n2):
        f[nf + k] += rb2[6 + k]
        for j in range(nq):
            M[nf + k, j] += MJ[6 + k, j]

    return v_grav


@njit(cache=True, inline="always")
def accelerations(x, tau, params, qdd, ws):
    """``qdd`` of one arm (state ``x``, torques ``tau``) into ``qdd``; ``params`` from
    :func:`pack`, ``ws`` from :func:`workspace`."""
    _assemble(x, tau, params, ws)
    M, f = ws[8], ws[9]
    nq = f.shape[0]
    # Cholesky solve M qdd = f in place (M is symmetric positive definite).
    for j in range(nq):
        d = M[j, j]
        for k in range(j):
            d -= M[j, k] * M[j, k]
        if d <= 0.0:
            for i in range(nq):
                qdd[i] = np.nan
            return
        d = np.sqrt(d)
        M[j, j] = d
        for i in range(j + 1, nq):
            acc = M[i, j]
            for k in range(j):
                acc -= M[i, k] * M[j, k]
            M[i, j] = acc / d
    for i in range(nq):
        acc = f[i]
        for k in range(i):
            acc -= M[i, k] * f[k]
        f[i] = acc / M[i, i]
    for i in range(nq - 1, -1, -1):
        acc = f[i]
        for k in range(i + 1, nq):
            acc -= M[k, i] * qdd[k]
        qdd[i] = acc / M[i, i]


@njit(cache=True)
def _rhs(x, tau, params, out, ws):
    nq = x.shape[0] // 2
    out[:nq] = x[nq:]
    accelerations(x, tau, params, out[nq:], ws)


@njit(cache=True)
def _rk4_arm(x, tau, dt, substeps, params, ws, k1, k2, k3, k4, xs):
    """Advance one arm's state ``x`` in place by ``dt`` in ``substeps`` RK4 steps."""
    nx = x.shape[0]
    h = dt / substeps
    for _ in range(substeps):
        _rhs(x, tau, params, k1, ws)
        for i in range(nx):
            xs[i] = x[i] + 0.5 * h * k1[i]
        _rhs(xs, tau, params, k2, ws)
        for i in range(nx):
            xs[i] = x[i] + 0.5 * h * k2[i]
        _rhs(xs, tau, params, k3, ws)
        for i in range(nx):
            xs[i] = x[i] + h * k3[i]
        _rhs(xs, tau, params, k4, ws)
        for i in range(nx):
            x[i] += (h / 6.0) * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])


@njit(cache=True, nogil=True)
def rk4_period(states, torques, dt, substeps, params):
    """Advance every row of ``states (B, nx)`` by ``dt`` with ``torques (B, 2)`` held."""
    batch, nx = states.shape
    out = states.copy()
    ws = workspace(params[0], params[1])
    k1, k2, k3, k4, xs = (np.empty(nx), np.empty(nx), np.empty(nx), np.empty(nx),
                          np.empty(nx))
    for b in range(batch):
        _rk4_arm(out[b], torques[b], dt, substeps, params, ws, k1, k2, k3, k4, xs)
    return out


@njit(cache=True)
def rhs_batch(states, torques, params):
    """State derivatives of every row of ``states (B, nx)``."""
    out = np.empty_like(states)
    ws = workspace(params[0], params[1])
    for b in range(states.shape[0]):
        _rhs(states[b], torques[b], params, out[b], ws)
    return out


@njit(cache=True)
def energies_batch(states, params):
    """Kinetic, elastic and gravity energy of every row of ``states (B, nx)``: ``(B, 3)``."""
    batch, nx = states.shape
    nq = nx // 2
    Kmat = params[8]
    out = np.empty((batch, 3))
    ws = workspace(params[0], params[1])
    tau = np.zeros(2)
    for b in range(batch):
        x = states[b]
        v_grav = _assemble(x, tau, params, ws)
        M = ws[8]
        kinetic = 0.0
        elastic = 0.0
        for i in range(nq):
            for j in range(nq):
                kinetic += x[nq + i] * M[i, j] * x[nq + j]
                elastic += x[i] * Kmat[i, j] * x[j]
        out[b, 0] = 0.5 * kinetic
        out[b, 1] = 0.5 * elastic
        out[b, 2] = v_grav
    return out


_PARAMS: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def params(model) -> tuple:
    """:func:`pack` of `model`, built once per model."""
    packed = _PARAMS.get(model)
    if packed is None:
        packed = _PARAMS[model] = pack(model)
    return packed


def energies(model, states):
    """:meth:`FlexArmModel.energies` of real states, compiled when the kernel is available."""
    x = np.atleast_2d(states)
    if not (_NUMBA and np.isrealobj(x)):
        return model.energies(states)
    from flexarm_env.dynamics.model import Energies

    e = energies_batch(np.ascontiguousarray(x, dtype=float), params(model))
    if np.ndim(states) == 1:
        return Energies(float(e[0, 0]), float(e[0, 1]), float(e[0, 2]))
    return Energies(e[:, 0], e[:, 1], e[:, 2])


def pack(model) -> tuple:
    """The model's arrays in the layout :func:`accelerations` expects: contiguous float64,
    except ``Sab``, stored as the nonzeros of its ``(9 n, n)`` reshape in compressed-row form
    (int64 row pointers and column indices, float64 values)."""
    def body(inv):
        c = np.ascontiguousarray
        n = int(inv.n)
        S = np.asarray(inv.Sab, float).reshape(9 * n, n)
        nonzero = S != 0.0
        S_ptr = np.concatenate(([0], np.cumsum(nonzero.sum(axis=1)))).astype(np.int64)
        S_idx = c(np.nonzero(nonzero)[1], np.int64)
        return (float(inv.mass), c(inv.c0, float), c(inv.C1, float), c(inv.E0, float),
                c(inv.D, float), S_ptr, S_idx, c(S[nonzero]), c(inv.I_rot, float),
                c(inv.P, float), c(inv.M_uu, float))
    b1, b2 = model.bodies
    return (int(b1.n), int(b2.n), body(b1), body(b2),
            np.ascontiguousarray(b1.tip_displacement, float),
            np.ascontiguousarray(b1.tip_rotation, float),
            np.array([model.config.links[0].length, 0.0, 0.0]),
            np.ascontiguousarray(model.gravity, float),
            np.ascontiguousarray(model.K, float), np.ascontiguousarray(model.D, float))
