"""Lane-blocked variant of :func:`flexarm_env.dynamics.kernel.rk4_period`: SIMD across arms.

:func:`~flexarm_env.dynamics.kernel.rk4_period` integrates a batch one arm at a time in scalar
code. :func:`rk4_period_lanes` integrates it in blocks of ``lanes`` arms: every per-arm scalar
of kernel.py becomes a length-``lanes`` vector stored as the innermost, contiguous axis of the
work arrays (a ``(3, 3)`` plane becomes ``(3, 3, lanes)``, the state ``(nx,)`` a block
``(nx, lanes)``), and every statement a loop over that axis, so that LLVM's loop vectoriser can
run the arithmetic of several arms in one SIMD instruction. The model's constant arrays (the
``params`` tuple of :func:`kernel.pack`) are shared by all lanes. The last block is padded by
repeating the batch's last row; the padding is discarded.

The arithmetic is kernel.py's, operation for operation and in the same order (no fastmath, so
no reassociation or FMA contraction; trigonometric functions stay scalar libm calls), so the
two agree bit for bit (``tests/test_kernel_lanes.py``). The Cholesky's ``d <= 0`` exit is
taken per lane: a failing lane gets NaN accelerations, as in kernel.py, without stopping the
others. ``lanes`` is a run-time value (one compilation serves every lane count); the
lane loops are compiled with ``error_model="numpy"`` so that a division carries no zero test
that would block vectorisation. Unlike kernel.py's ``_assemble``, the gravity potential is not
computed (the stepper does not need it).

Speed: LLVM vectorises the lane loops 4 doubles wide (256-bit registers) with run-time
trip-count checks before each loop. The measured speed-ups by lane count are
:data:`~flexarm_env.dynamics.integrate.LANE_SPEEDUP` (``benchmarks/kernel_lanes_speed.py``
measures them), from which :func:`~flexarm_env.dynamics.integrate.lanes_for` picks the lanes
of a batch for :class:`~flexarm_env.dynamics.integrate.FixedStepper`. Cold compilation takes
about 40 s (``cache=True`` makes it a one-time cost), on the first batch that uses it.
"""

from __future__ import annotations

import numpy as np

from flexarm_env.dynamics.kernel import available, njit

__all__ = ["available", "rk4_period_lanes", "workspace_lanes", "LANES"]

LANES = 16
"""Default number of arms a block (the smallest that fills the interleaved vector loops)."""

_OPTS = dict(cache=True, error_model="numpy")

# Planes of the (7, 3, 3, L) workspace ``mat`` (as in kernel.py).
_R2, _W, _J, _A, _SK, _RT, _Q = 0, 1, 2, 3, 4, 5, 6

# 3-vector slots of the (NVEC, 3, L) workspace ``vec``.
(_VB, _OMB, _GB, _S, _SU, _OXV, _OXS, _OXOXS, _OXSU, _JOM, _OXJOM, _SXOXV,
 _SXG, _KV, _KO, _AV, _ADV, _PV, _PDV) = range(19)
_NVEC = 19

# Scalar slots of the (NSC, L) workspace ``sc``.
(_TR, _TRW, _OMSQ, _ACC, _GRAV, _C1, _S1, _CX, _SX, _CY, _SY, _CZ, _SZ, _C2, _S2,
 _D) = range(16)
_NSC = 16


@njit(**_OPTS)
def workspace_lanes(n1, n2, L):
    """Scratch arrays for one block of ``L`` arms."""
    nq = 2 + n1 + n2
    nmax = max(n1, n2, 1)
    return (np.empty((3, 3, nmax, L)), np.empty((3, 3, nmax, L)), np.empty((3, 3, nmax, L)),
            np.empty((7, 3, 3, L)),
            np.empty((6 + n1, 6 + n1, L)), np.empty((6 + n1, L)),
            np.empty((6 + n2, 6 + n2, L)), np.empty((6 + n2, L)),
            np.empty((nq, nq, L)), np.empty((nq, L)), np.empty((6, 2 + n1, L)),
            np.empty((6 + n2, nq, L)),
            np.empty((_NVEC, 3, L)), np.empty((_NSC, L)), np.empty(L, dtype=np.bool_))


@njit(inline="always", **_OPTS)
def _cross(vec, a, b, o):
    """``vec[o] = vec[a] x vec[b]`` lane by lane (``o`` distinct from ``a`` and ``b``)."""
    L = vec.shape[2]
    for l in range(L):
        a0, a1, a2 = vec[a, 0, l], vec[a, 1, l], vec[a, 2, l]
        b0, b1, b2 = vec[b, 0, l], vec[b, 1, l], vec[b, 2, l]
        vec[o, 0, l] = a1 * b2 - a2 * b1
        vec[o, 1, l] = a2 * b0 - a0 * b2
        vec[o, 2, l] = a0 * b1 - a1 * b0


@njit(**_OPTS)
def _body(body, q, u, M_b, r_b, Z, Zu, Y, mat, vec, sc):
    """kernel._body for ``L`` lanes: ``q, u (n, L)``; ``V, Om, g`` are read from the ``vec``
    slots ``_VB, _OMB, _GB``; ``s`` is left in ``vec[_S]``."""
    mass, c0, C1, E0, D, S_ptr, S_idx, S_val, I_rot, P, M_uu = body
    n = q.shape[0]
    L = q.shape[1]
    for a in range(3):
        for b in range(3):
            for k in range(n):
                row = (3 * a + b) * n + k
                for l in range(L):
                    Z[a, b, k, l] = 0.0
                    Zu[a, b, k, l] = 0.0
                for p in range(S_ptr[row], S_ptr[row + 1]):
                    w = S_val[p]
                    i = S_idx[p]
                    for l in range(L):
                        Z[a, b, k, l] += w * q[i, l]
                        Zu[a, b, k, l] += w * u[i, l]
    for a in range(3):
        for b in range(3):
            for k in range(n):
                d = D[a, b, k]
                for l in range(L):
                    Y[a, b, k, l] = d + Z[b, a, k, l]
    for a in range(3):
        c = c0[a]
        for l in range(L):
            vec[_S, a, l] = c
            vec[_SU, a, l] = 0.0
        for k in range(n):
            c = C1[a, k]
            for l in range(L):
                vec[_S, a, l] += c * q[k, l]
                vec[_SU, a, l] += c * u[k, l]
    for a in range(3):
        for c in range(3):
            e = E0[a, c]
            for l in range(L):
                mat[_R2, a, c, l] = e
                mat[_W, a, c, l] = 0.0
            for k in range(n):
                d = D[c, a, k]
                for l in range(L):
                    mat[_R2, a, c, l] += (d + Y[a, c, k, l]) * q[k, l]
                    mat[_W, a, c, l] += Y[a, c, k, l] * u[k, l]
    for l in range(L):
        sc[_TR, l] = mat[_R2, 0, 0, l] + mat[_R2, 1, 1, l] + mat[_R2, 2, 2, l]
    for a in range(3):
        for b in range(3):
            for l in range(L):
                mat[_J, a, b, l] = -mat[_R2, a, b, l]
        for l in range(L):
            mat[_J, a, a, l] += sc[_TR, l]

    # Mass matrix over (V, Omega, u).
    nb = 6 + n
    for i in range(nb):
        for j in range(nb):
            for l in range(L):
                M_b[i, j, l] = 0.0
    for a in range(3):
        for l in range(L):
            M_b[a, a, l] = mass
    for l in range(L):
        s0, s1, s2 = vec[_S, 0, l], vec[_S, 1, l], vec[_S, 2, l]
        M_b[0, 4, l] = s2
        M_b[0, 5, l] = -s1
        M_b[1, 3, l] = -s2
        M_b[1, 5, l] = s0
        M_b[2, 3, l] = s1
        M_b[2, 4, l] = -s0
    for a in range(3):
        for b in range(3):
            ir = I_rot[a, b]
            for l in range(L):
                M_b[3 + a, b, l] = M_b[b, 3 + a, l]
                M_b[3 + a, 3 + b, l] = mat[_J, a, b, l] + ir
    for k in range(n):
        for a in range(3):
            c = C1[a, k]
            for l in range(L):
                M_b[a, 6 + k, l] = c
                M_b[6 + k, a, l] = c
        p0, p1, p2 = P[0, k], P[1, k], P[2, k]
        for l in range(L):
            m0 = Y[1, 2, k, l] - Y[2, 1, k, l] + p0
            m1 = Y[2, 0, k, l] - Y[0, 2, k, l] + p1
            m2 = Y[0, 1, k, l] - Y[1, 0, k, l] + p2
            M_b[3, 6 + k, l] = m0
            M_b[4, 6 + k, l] = m1
            M_b[5, 6 + k, l] = m2
            M_b[6 + k, 3, l] = m0
            M_b[6 + k, 4, l] = m1
            M_b[6 + k, 5, l] = m2
        for m in range(n):
            c = M_uu[k, m]
            for l in range(L):
                M_b[6 + k, 6 + m, l] = c

    # Velocity products (Kane) and gravity.
    _cross(vec, _OMB, _VB, _OXV)
    _cross(vec, _OMB, _S, _OXS)
    _cross(vec, _OMB, _OXS, _OXOXS)
    _cross(vec, _OMB, _SU, _OXSU)
    for a in range(3):
        for l in range(L):
            vec[_JOM, a, l] = 0.0
        for b in range(3):
            ir = I_rot[a, b]
            for l in range(L):
                vec[_JOM, a, l] += (mat[_J, a, b, l] + ir) * vec[_OMB, b, l]
        for k in range(n):
            c = P[a, k]
            for l in range(L):
                vec[_JOM, a, l] += c * u[k, l]
    _cross(vec, _OMB, _JOM, _OXJOM)
    _cross(vec, _S, _OXV, _SXOXV)
    _cross(vec, _S, _GB, _SXG)
    for l in range(L):
        sc[_TRW, l] = mat[_W, 0, 0, l] + mat[_W, 1, 1, l] + mat[_W, 2, 2, l]
    for a in range(3):
        for l in range(L):
            om0, om1, om2 = vec[_OMB, 0, l], vec[_OMB, 1, l], vec[_OMB, 2, l]
            WtOm = mat[_W, 0, a, l] * om0 + mat[_W, 1, a, l] * om1 + mat[_W, 2, a, l] * om2
            r_b[a, l] = mass * vec[_GB, a, l] - (mass * vec[_OXV, a, l] + vec[_OXOXS, a, l]
                                                + 2.0 * vec[_OXSU, a, l])
            r_b[3 + a, l] = vec[_SXG, a, l] - (vec[_SXOXV, a, l] + vec[_OXJOM, a, l]
                                               + 2.0 * (vec[_OMB, a, l] * sc[_TRW, l] - WtOm))
    for l in range(L):
        om0, om1, om2 = vec[_OMB, 0, l], vec[_OMB, 1, l], vec[_OMB, 2, l]
        sc[_OMSQ, l] = om0 * om0 + om1 * om1 + om2 * om2
    for a in range(3):
        for b in range(3):
            for l in range(L):
                mat[_A, a, b, l] = vec[_OMB, a, l] * vec[_OMB, b, l]
        for l in range(L):
            mat[_A, a, a, l] -= sc[_OMSQ, l]
    for l in range(L):
        om0, om1, om2 = vec[_OMB, 0, l], vec[_OMB, 1, l], vec[_OMB, 2, l]
        mat[_SK, 0, 0, l] = 0.0
        mat[_SK, 1, 1, l] = 0.0
        mat[_SK, 2, 2, l] = 0.0
        mat[_SK, 0, 1, l] = -om2
        mat[_SK, 0, 2, l] = om1
        mat[_SK, 1, 0, l] = om2
        mat[_SK, 1, 2, l] = -om0
        mat[_SK, 2, 0, l] = -om1
        mat[_SK, 2, 1, l] = om0
    for k in range(n):
        for l in range(L):
            sc[_ACC, l] = 0.0
            sc[_GRAV, l] = 0.0
        for a in range(3):
            c = C1[a, k]
            for l in range(L):
                sc[_ACC, l] += vec[_OXV, a, l] * c
                sc[_GRAV, l] += vec[_GB, a, l] * c
            for b in range(3):
                for l in range(L):
                    sc[_ACC, l] += (mat[_A, a, b, l] * Y[b, a, k, l]
                                    + 2.0 * mat[_SK, a, b, l] * Zu[a, b, k, l])
        for l in range(L):
            r_b[6 + k, l] = sc[_GRAV, l] - sc[_ACC, l]


@njit(inline="always", **_OPTS)
def _assemble(x, tau, params, ws):
    """kernel._assemble for ``L`` lanes: ``x (nx, L)``, ``tau (2, L)``; fills ``ws``'s ``M``
    and ``f``."""
    (n1, n2, b1, b2, Ta, Tpsi, a0, grav, Kmat, Dmat) = params
    (Z, Zu, Y, mat, Mb1, rb1, Mb2, rb2, M, f, J2, MJ, vec, sc, bad) = ws
    nq = 2 + n1 + n2
    nf = 2 + n1
    L = x.shape[1]
    q = x[:nq]
    qd = x[nq:]
    q1 = q[2:nf]
    q2 = q[nf:]
    qd1 = qd[2:nf]
    qd2 = qd[nf:]
    for i in range(nq):
        for l in range(L):
            f[i, l] = 0.0
        for j in range(nq):
            kij = Kmat[i, j]
            dij = Dmat[i, j]
            for l in range(L):
                f[i, l] -= kij * q[j, l] + dij * qd[j, l]
                M[i, j, l] = 0.0
    for l in range(L):
        f[0, l] += tau[0, l]
        f[1, l] += tau[1, l]

    for l in range(L):
        sc[_C1, l] = np.cos(q[0, l])
        sc[_S1, l] = np.sin(q[0, l])
    gr0, gr1, gr2 = grav[0], grav[1], grav[2]
    for l in range(L):
        c1 = sc[_C1, l]
        s1 = sc[_S1, l]
        vec[_GB, 0, l] = c1 * gr0 + s1 * gr1
        vec[_GB, 1, l] = -s1 * gr0 + c1 * gr1
        vec[_GB, 2, l] = gr2
        vec[_VB, 0, l] = 0.0
        vec[_VB, 1, l] = 0.0
        vec[_VB, 2, l] = 0.0
        vec[_OMB, 0, l] = 0.0
        vec[_OMB, 1, l] = 0.0
        vec[_OMB, 2, l] = qd[0, l]

    # Link 1: V = 0, Omega = dtheta1 e3; quasi-velocity rows 5 and 6.. map to q rows 0 and 2..
    _body(b1, q1, qd1, Mb1, rb1, Z, Zu, Y, mat, vec, sc)
    for l in range(L):
        f[0, l] += rb1[5, l]
        M[0, 0, l] += Mb1[5, 5, l]
    for k in range(n1):
        for l in range(L):
            f[2 + k, l] += rb1[6 + k, l]
            M[0, 2 + k, l] += Mb1[5, 6 + k, l]
            M[2 + k, 0, l] += Mb1[6 + k, 5, l]
        for m in range(n1):
            for l in range(L):
                M[2 + k, 2 + m, l] += Mb1[6 + k, 6 + m, l]

    # Link 2 on link 1's deformed tip; its V2, Om2, g2 go to _body's input slots.
    for r in range(3):
        ar = a0[r]
        for l in range(L):
            vec[_AV, r, l] = ar
            vec[_ADV, r, l] = 0.0
            vec[_PV, r, l] = 0.0
            vec[_PDV, r, l] = 0.0
    for k in range(n1):
        for r in range(3):
            t = Ta[r, k]
            p = Tpsi[r, k]
            for l in range(L):
                vec[_AV, r, l] += t * q1[k, l]
                vec[_ADV, r, l] += t * qd1[k, l]
                vec[_PV, r, l] += p * q1[k, l]
                vec[_PDV, r, l] += p * qd1[k, l]
    for l in range(L):
        sc[_CX, l] = np.cos(vec[_PV, 0, l])
        sc[_SX, l] = np.sin(vec[_PV, 0, l])
        sc[_CY, l] = np.cos(vec[_PV, 1, l])
        sc[_SY, l] = np.sin(vec[_PV, 1, l])
        sc[_CZ, l] = np.cos(vec[_PV, 2, l])
        sc[_SZ, l] = np.sin(vec[_PV, 2, l])
        sc[_C2, l] = np.cos(q[1, l])
        sc[_S2, l] = np.sin(q[1, l])
    for l in range(L):
        cx, sx = sc[_CX, l], sc[_SX, l]
        cy, sy = sc[_CY, l], sc[_SY, l]
        cz, sz = sc[_CZ, l], sc[_SZ, l]
        c2, s2 = sc[_C2, l], sc[_S2, l]
        pdx, pdy, pdz = vec[_PDV, 0, l], vec[_PDV, 1, l], vec[_PDV, 2, l]
        ax, ay = vec[_AV, 0, l], vec[_AV, 1, l]
        adx, ady, adz = vec[_ADV, 0, l], vec[_ADV, 1, l], vec[_ADV, 2, l]
        dth1 = qd[0, l]
        dth2 = qd[1, l]
        # Body angular velocity of Rt = Rz Ry Rx and its velocity-product rate.
        wtx = pdx - sy * pdz
        wty = cx * pdy + sx * cy * pdz
        wtz = -sx * pdy + cx * cy * pdz
        ktx = -cy * pdz * pdy
        kty = (-sx * pdy + cx * cy * pdz) * pdx - sx * sy * pdz * pdy
        ktz = (-cx * pdy - sx * cy * pdz) * pdx - cx * sy * pdz * pdy
        # Q = Rt Rz(theta2).
        rt00 = cz * cy
        rt01 = cz * sy * sx - sz * cx
        rt02 = cz * sy * cx + sz * sx
        rt10 = sz * cy
        rt11 = sz * sy * sx + cz * cx
        rt12 = sz * sy * cx - cz * sx
        rt20 = -sy
        rt21 = cy * sx
        rt22 = cy * cx
        q00 = rt00 * c2 + rt01 * s2
        q01 = -rt00 * s2 + rt01 * c2
        q02 = rt02
        q10 = rt10 * c2 + rt11 * s2
        q11 = -rt10 * s2 + rt11 * c2
        q12 = rt12
        q20 = rt20 * c2 + rt21 * s2
        q21 = -rt20 * s2 + rt21 * c2
        q22 = rt22
        mat[_Q, 0, 0, l] = q00
        mat[_Q, 0, 1, l] = q01
        mat[_Q, 0, 2, l] = q02
        mat[_Q, 1, 0, l] = q10
        mat[_Q, 1, 1, l] = q11
        mat[_Q, 1, 2, l] = q12
        mat[_Q, 2, 0, l] = q20
        mat[_Q, 2, 1, l] = q21
        mat[_Q, 2, 2, l] = q22
        # v_A1 = (dtheta1 e3) x a + ad; V2 = Q^T v_A1.
        vx = -dth1 * ay + adx
        vy = dth1 * ax + ady
        vz = adz
        # g1, read before link 2's g2 replaces it in the slot (as V2 and Om2 replace V, Om).
        g10, g11, g12 = vec[_GB, 0, l], vec[_GB, 1, l], vec[_GB, 2, l]
        v20 = q00 * vx + q10 * vy + q20 * vz
        v21 = q01 * vx + q11 * vy + q21 * vz
        v22 = q02 * vx + q12 * vy + q22 * vz
        vec[_VB, 0, l] = v20
        vec[_VB, 1, l] = v21
        vec[_VB, 2, l] = v22
        vec[_GB, 0, l] = q00 * g10 + q10 * g11 + q20 * g12
        vec[_GB, 1, l] = q01 * g10 + q11 * g11 + q21 * g12
        vec[_GB, 2, l] = q02 * g10 + q12 * g11 + q22 * g12
        # omega_t2 = Rz2^T omega_t; omega_Q = omega_t2 + dtheta2 e3; Om2 = Q^T e3 dth1 + omega_Q.
        w2x = c2 * wtx + s2 * wty
        w2y = -s2 * wtx + c2 * wty
        w2z = wtz
        oqx, oqy, oqz = w2x, w2y, w2z + dth2
        e3x, e3y, e3z = q20 * dth1, q21 * dth1, q22 * dth1
        vec[_OMB, 0, l] = e3x + oqx
        vec[_OMB, 1, l] = e3y + oqy
        vec[_OMB, 2, l] = e3z + oqz
        # kappa_V = -omega_Q x V2 + Q^T ((dtheta1 e3) x ad)
        ux, uy, uz = -dth1 * ady, dth1 * adx, 0.0
        vec[_KV, 0, l] = -(oqy * v22 - oqz * v21) + q00 * ux + q10 * uy + q20 * uz
        vec[_KV, 1, l] = -(oqz * v20 - oqx * v22) + q01 * ux + q11 * uy + q21 * uz
        vec[_KV, 2, l] = -(oqx * v21 - oqy * v20) + q02 * ux + q12 * uy + q22 * uz
        # kappa_O = -omega_Q x (Q^T e3 dtheta1) - (dtheta2 e3) x omega_t2 + Rz2^T kappa_t
        vec[_KO, 0, l] = -(oqy * e3z - oqz * e3y) + dth2 * w2y + c2 * ktx + s2 * kty
        vec[_KO, 1, l] = -(oqz * e3x - oqx * e3z) - dth2 * w2x - s2 * ktx + c2 * kty
        vec[_KO, 2, l] = -(oqx * e3y - oqy * e3x) + ktz

    # Jacobian of (V2, Omega2) with respect to the frame rates qd[:nf].
    for k in range(n1):
        t0, t1, t2 = Ta[0, k], Ta[1, k], Ta[2, k]
        p0, p1, p2 = Tpsi[0, k], Tpsi[1, k], Tpsi[2, k]
        for l in range(L):
            cx, sx = sc[_CX, l], sc[_SX, l]
            cy, sy = sc[_CY, l], sc[_SY, l]
            c2, s2 = sc[_C2, l], sc[_S2, l]
            e0 = p0 - sy * p2
            e1 = cx * p1 + sx * cy * p2
            e2 = -sx * p1 + cx * cy * p2
            for r in range(3):
                J2[r, 2 + k, l] = (mat[_Q, 0, r, l] * t0 + mat[_Q, 1, r, l] * t1
                                   + mat[_Q, 2, r, l] * t2)
            J2[3, 2 + k, l] = c2 * e0 + s2 * e1
            J2[4, 2 + k, l] = -s2 * e0 + c2 * e1
            J2[5, 2 + k, l] = e2
    for r in range(3):
        for l in range(L):
            J2[r, 0, l] = -mat[_Q, 0, r, l] * vec[_AV, 1, l] + mat[_Q, 1, r, l] * vec[_AV, 0, l]
            J2[3 + r, 0, l] = mat[_Q, 2, r, l]
            J2[r, 1, l] = 0.0
            J2[3 + r, 1, l] = 0.0
    for l in range(L):
        J2[5, 1, l] = 1.0
    _body(b2, q2, qd2, Mb2, rb2, Z, Zu, Y, mat, vec, sc)
    nb = 6 + n2
    for i in range(nb):
        for l in range(L):
            sc[_ACC, l] = 0.0
        for j in range(3):
            for l in range(L):
                sc[_ACC, l] += Mb2[i, j, l] * vec[_KV, j, l]
        for j in range(3):
            for l in range(L):
                sc[_ACC, l] += Mb2[i, 3 + j, l] * vec[_KO, j, l]
        for l in range(L):
            rb2[i, l] -= sc[_ACC, l]
    # M += J2^T Mb2 J2 and f += J2^T rb2 with J2 = [[J2_frame, 0], [0, I]].
    for i in range(nb):
        for j in range(nf):
            for l in range(L):
                MJ[i, j, l] = 0.0
            for r in range(6):
                for l in range(L):
                    MJ[i, j, l] += Mb2[i, r, l] * J2[r, j, l]
        for k in range(n2):
            for l in range(L):
                MJ[i, nf + k, l] = Mb2[i, 6 + k, l]
    for i in range(nf):
        for l in range(L):
            sc[_ACC, l] = 0.0
        for r in range(6):
            for l in range(L):
                sc[_ACC, l] += J2[r, i, l] * rb2[r, l]
        for l in range(L):
            f[i, l] += sc[_ACC, l]
        for j in range(nq):
            for l in range(L):
                sc[_ACC, l] = 0.0
            for r in range(6):
                for l in range(L):
                    sc[_ACC, l] += J2[r, i, l] * MJ[r, j, l]
            for l in range(L):
                M[i, j, l] += sc[_ACC, l]
    for k in range(n2):
        for l in range(L):
            f[nf + k, l] += rb2[6 + k, l]
        for j in range(nq):
            for l in range(L):
                M[nf + k, j, l] += MJ[6 + k, j, l]


@njit(inline="always", **_OPTS)
def _accelerations(x, tau, params, qdd, ws):
    """kernel.accelerations for ``L`` lanes; ``qdd (nq, L)``."""
    _assemble(x, tau, params, ws)
    M, f, sc, bad = ws[8], ws[9], ws[13], ws[14]
    nq = f.shape[0]
    L = f.shape[1]
    for l in range(L):
        bad[l] = False
    # Cholesky solve M qdd = f in place, every lane; a lane whose pivot is not positive gets
    # NaN accelerations (kernel.py returns early; here the lane's later values are discarded).
    for j in range(nq):
        for l in range(L):
            sc[_D, l] = M[j, j, l]
        for k in range(j):
            for l in range(L):
                sc[_D, l] -= M[j, k, l] * M[j, k, l]
        for l in range(L):
            d = sc[_D, l]
            bad[l] |= d <= 0.0
            d = np.sqrt(d)
            sc[_D, l] = d
            M[j, j, l] = d
        for i in range(j + 1, nq):
            for k in range(j):
                for l in range(L):
                    M[i, j, l] -= M[i, k, l] * M[j, k, l]
            for l in range(L):
                M[i, j, l] = M[i, j, l] / sc[_D, l]
    for i in range(nq):
        for k in range(i):
            for l in range(L):
                f[i, l] -= M[i, k, l] * f[k, l]
        for l in range(L):
            f[i, l] = f[i, l] / M[i, i, l]
    for i in range(nq - 1, -1, -1):
        for l in range(L):
            qdd[i, l] = f[i, l]
        for k in range(i + 1, nq):
            for l in range(L):
                qdd[i, l] -= M[k, i, l] * qdd[k, l]
        for l in range(L):
            qdd[i, l] = qdd[i, l] / M[i, i, l]
    for l in range(L):
        if bad[l]:
            for i in range(nq):
                qdd[i, l] = np.nan


@njit(**_OPTS)
def _rhs(x, tau, params, out, ws):
    nq = x.shape[0] // 2
    L = x.shape[1]
    for i in range(nq):
        for l in range(L):
            out[i, l] = x[nq + i, l]
    _accelerations(x, tau, params, out[nq:], ws)


@njit(**_OPTS)
def _rk4_block(x, tau, dt, substeps, params, ws, k1, k2, k3, k4, xs):
    """Advance a block ``x (nx, L)`` in place by ``dt`` in ``substeps`` RK4 steps."""
    nx = x.shape[0]
    L = x.shape[1]
    h = dt / substeps
    for _ in range(substeps):
        _rhs(x, tau, params, k1, ws)
        for i in range(nx):
            for l in range(L):
                xs[i, l] = x[i, l] + 0.5 * h * k1[i, l]
        _rhs(xs, tau, params, k2, ws)
        for i in range(nx):
            for l in range(L):
                xs[i, l] = x[i, l] + 0.5 * h * k2[i, l]
        _rhs(xs, tau, params, k3, ws)
        for i in range(nx):
            for l in range(L):
                xs[i, l] = x[i, l] + h * k3[i, l]
        _rhs(xs, tau, params, k4, ws)
        for i in range(nx):
            for l in range(L):
                x[i, l] += (h / 6.0) * (k1[i, l] + 2.0 * k2[i, l] + 2.0 * k3[i, l] + k4[i, l])


@njit(nogil=True, **_OPTS)
def rk4_period_lanes(states, torques, dt, substeps, params, lanes=LANES):
    """Advance every row of ``states (B, nx)`` by ``dt`` with ``torques (B, 2)`` held, in
    blocks of ``lanes`` arms; the same result as :func:`kernel.rk4_period`, bit for bit."""
    if lanes < 1:
        raise ValueError("lanes must be >= 1")
    batch, nx = states.shape
    L = lanes
    out = states.copy()
    if batch == 0:
        return out
    ws = workspace_lanes(params[0], params[1], L)
    x = np.empty((nx, L))
    tau = np.empty((2, L))
    k1, k2, k3, k4, xs = (np.empty((nx, L)), np.empty((nx, L)), np.empty((nx, L)),
                          np.empty((nx, L)), np.empty((nx, L)))
    for b0 in range(0, batch, L):
        for l in range(L):
            row = min(b0 + l, batch - 1)  # pad the last block by repeating the last row
            for i in range(nx):
                x[i, l] = states[row, i]
            tau[0, l] = torques[row, 0]
            tau[1, l] = torques[row, 1]
        _rk4_block(x, tau, dt, substeps, params, ws, k1, k2, k3, k4, xs)
        for l in range(min(L, batch - b0)):
            for i in range(nx):
                out[b0 + l, i] = x[i, l]
    return out
