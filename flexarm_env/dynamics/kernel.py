"""Compiled (numba) right-hand side, energies and fixed-step periods (explicit Runge-Kutta,
Rosenbrock-W) of the arm.

The one compiled source of the equations of
:class:`~flexarm_env.dynamics.model.FlexArmModel` (which stays the readable reference:
vectorised numpy, complex-step capable; ``tests/test_dynamics.py`` checks the two agree to
round-off). It serves the single env, the batched env and the analysis paths alike. When numba
is not importable, or ``FLEXARM_NO_NUMBA=1`` is set, :func:`available` is False and callers
fall back to numpy.

Arms are processed in blocks of ``L`` lanes: every per-arm scalar is a length-``L`` vector
stored as the innermost, contiguous axis of the work arrays (a ``(3, 3)`` plane is
``(3, 3, L)``, a state ``(nx, L)``) and every statement a loop over that axis, which LLVM's
loop vectoriser runs several arms to a SIMD instruction. ``L`` is ``len(tag)`` of the
``tag`` every function takes (:func:`lane_tag`), and numba compiles one specialisation per
tag type: the tuple ``(0.0,)`` makes ``L`` a compile-time 1, the lane loops vanish and the
code is scalar; the tuple of 8 zeros a compile-time 8 (its loops unrolled: 2.7x one lane,
where a run-time 8 gives 2.0x); an array a run-time ``L``, one specialisation for every other
block size. The last block of a batch is padded by repeating the batch's last row; the padding is
discarded. No fastmath (no reassociation or FMA contraction; trigonometric functions stay
scalar libm calls), so every ``L`` gives the same result bit for bit
(``tests/test_kernel_lanes.py``). The Cholesky's ``d <= 0`` failure is taken per lane: the
lane gets NaN accelerations without stopping the others. The lane loops are compiled with
``error_model="numpy"`` so that a division carries no zero test that would block
vectorisation.

One entry point, :func:`_run`, computes a period, the right-hand side, the energies or the
tip kinematics (a run-time ``mode``), so that each specialisation is one compilation, once
(``cache=True``). The linearly implicit period (:func:`rosenbrock_period`, ROS34PW2) is a
second entry point, :func:`_run_rosenbrock`, on the same :func:`_assemble` and Cholesky
code: only an env that asks for that integrator compiles it (about 20 s more from an empty
cache). What sets the compile time is measured (numba's per-function timers, a
profile of the compile): numba re-optimises the whole call tree below a compiled function
in LLVM at every level of separately compiled callees, and its ``inline="always"`` deep-copies
the callee's IR once per block (quadratic in the callee's size), and a constant argument is
typed as a literal, compiling its callee a second time. So the tree is kept three levels
deep (:func:`_run` with the Runge-Kutta stages and the workspace inlined; :func:`_assemble`
and :func:`_tip_motion`; :func:`_body` and its helpers), the large :func:`_assemble` is called,
not inlined, every evaluation goes through one call site, and ``mode`` is passed as a
run-time value; the callees carry no Python or C wrapper (:data:`_LEAF_OPTS`). From
``gym.make`` to the first step with an empty cache: 23.3-25.6 s for the scalar
specialisation and 28.3-29.4 s for the 8-lane one (``benchmarks/cold_start.py``, 2-core AMD
EPYC, three runs; 29.2-31.5 s in three more; 27.3-28.5 s and 33.4-36.1 s in alternating
runs before the wrappers were dropped and the tip kinematics split off; 46-47 s before the
tree was flattened). An env uses one: a single env
the scalar one, a batched env of 3-8 arms the 8-lane one, of more arms the run-time one
(:func:`lanes_for`). A call that takes no step (right-hand sides, energies, tips) reuses a
specialisation the process has already run rather than compile another for microseconds of
work (:func:`_evaluation_tag`: after a scalar simulation of a reduced Table 3 arm from an
empty cache, :func:`~flexarm_env.analysis.run.output_table` took 40.5 s, compiling, and
takes 0.002 s now).

Speed notes: every array a non-inlined compiled call binds costs an atomic reference-count
increment and decrement, so the solve is inlined into :func:`_evaluate`, the call tree
is shallow, and the callees that allocate nothing are compiled without reference counting
(:func:`_without_refcounts`; a profile of the scalar right-hand side had 19 % of its samples
in the reference counts, 6 % after; 10.6-12.3 against 9.3-9.9 us a right-hand side in
alternating runs on a 2-core AMD EPYC, bit for bit the same result); ``Sab`` is stored
row-compressed (:func:`pack`) and the link-2 Jacobian's structural zeros are skipped. The
geometric stiffening (the foreshortening's terms) was 58 % of a right-hand side of the env
arm (10.1 against 4.3 us with ``geometric_stiffening: false``, same host): a reduced link
now takes them from its mass points' moments (:func:`_foreshortening_moments`, the same
sums regrouped, equal to round-off) in about 1.1 us instead of 2.4 us a link, and a
single-env step's physics on FlexArm2BT-v0 takes 355 us instead of 466 us
(``benchmarks/step_throughput.py``, medians of 5, the code before and after in one
session); a full FE link keeps the point sums (:func:`_moments`). The
scalar specialisation runs at about 0.75 of the speed of
the hand-written scalar kernel it replaced (which kept 3-vectors in registers; the lane
layout keeps them in the work arrays); the lane one's speed-ups over it are
:data:`LANE_SPEEDUP` (``benchmarks/kernel_lanes_speed.py``).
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


#: Lane counts compiled as compile-time constants (a tuple tag); any other is a run-time one.
CONSTANT_LANES = (1, 8)


def lane_tag(lanes: int):
    """What sets the lanes a block, ``len(tag)``: a tuple of ``lanes`` zeros for the counts of
    :data:`CONSTANT_LANES` (a compile-time constant: 1 is the scalar specialisation), an array
    of ``lanes`` for any other (one specialisation for all of them)."""
    if lanes < 1:
        raise ValueError(f"lanes must be >= 1, got {lanes}")
    return (0.0,) * lanes if lanes in CONSTANT_LANES else np.zeros(int(lanes))


#: Arm-periods per second of the kernel by lanes a block, relative to one lane (the scalar
#: specialisation), measured on the FlexArm2BT-v0 arm (``benchmarks/kernel_lanes_speed.py``,
#: batches of 16-256 arms, one thread of an AVX-512 Xeon that LLVM vectorises 4 doubles wide).
LANE_SPEEDUP = {8: 2.7, 16: 3.4, 32: 4.1, 64: 4.6}


def lanes_for(batch: int) -> int:
    """Lanes a block for a batch of `batch` arms (1: the scalar specialisation), the least
    padded cost ``ceil(batch / L) * L / LANE_SPEEDUP[L]`` by :data:`LANE_SPEEDUP`."""
    best, cost = 1, float(batch)
    for lanes, speedup in LANE_SPEEDUP.items():
        padded = -(-batch // lanes) * lanes / speedup
        if padded < cost:
            best, cost = lanes, padded
    return best


_OPTS = dict(cache=True, error_model="numpy")


def _without_refcounts() -> dict:
    """``{"_nrt": False}`` where numba has that (private) switch, else ``{}``: a function
    compiled so allocates nothing and takes no reference counts, so that the arrays a call
    binds (the workspace and model tuples: about 60) cost no atomic increment and decrement.
    For the functions that allocate nothing; bit-identical results."""
    if not _NUMBA:
        return {}
    from numba.core.cpu import CPUTargetOptions

    return {"_nrt": False} if hasattr(CPUTargetOptions, "_nrt") else {}


#: Options of the separately compiled callees (:func:`_assemble`, :func:`_body`, ...): no
#: reference counts, and no Python or C wrapper (only compiled code calls them; numba's LLVM
#: timers put the wrappers at about 2 s of the 8-lane specialisation's cold compile).
_LEAF_OPTS = dict(_OPTS, no_cpython_wrapper=True, no_cfunc_wrapper=True,
                  **_without_refcounts())

# What _run computes per block.
_STEP, _RHS, _ENERGIES, _TIPS = 0, 1, 2, 3

# Planes of the (6, 3, 3, L) workspace ``mat``.
_R2, _W, _J, _A, _SK, _Q = 0, 1, 2, 3, 4, 5

# 3-vector slots of the (NVEC, 3, L) workspace ``vec``.
(_VB, _OMB, _GB, _S, _SU, _OXV, _OXS, _OXOXS, _OXSU, _JOM, _OXJOM, _SXOXV,
 _SXG, _KV, _KO, _AV, _ADV, _PV, _PDV, _G1, _RHO, _SPU, _DP, _NX) = range(24)
_NVEC = 24

# Scalar slots of the (NSC, L) workspace ``sc``.
(_TR, _TRW, _OMSQ, _C1, _S1, _CX, _SX, _CY, _SY, _CZ, _SZ, _C2, _S2, _D, _VG,
 _FA, _FUU, _FSU, _FF, _FW, _FC, _FACC) = range(22)
_NSC = 22


@njit(inline="always", **_OPTS)
def workspace(n1, n2, na, tag):
    """Scratch arrays for one block of ``len(tag)`` arms (allocated once a call); ``na``: the
    most coordinates a body's foreshortening moments span (:func:`_moments`)."""
    L = len(tag)
    nq = 2 + n1 + n2
    nmax = max(n1, n2, 1)
    na = max(na, 1)
    return (np.empty((3, 3, nmax, L)), np.empty((3, 3, nmax, L)), np.empty((3, 3, nmax, L)),
            np.empty((6, 3, 3, L)),
            np.empty((6 + n1, 6 + n1, L)), np.empty((6 + n1, L)),
            np.empty((6 + n2, 6 + n2, L)), np.empty((6 + n2, L)),
            np.empty((nq, nq, L)), np.empty((nq, L)), np.empty((6, 2 + n1, L)),
            np.empty((6 + n2, nq, L)),
            np.empty((_NVEC, 3, L)), np.empty((_NSC, L)), np.empty(L, dtype=np.bool_), tag,
            np.empty((3, nmax, L)), np.empty((9, na, na, L)), np.empty((20, na, L)))


@njit(inline="always", **_OPTS)
def _cross(vec, a, b, o, tag):
    """``vec[o] = vec[a] x vec[b]`` lane by lane (``o`` distinct from ``a`` and ``b``)."""
    L = len(tag)
    for l in range(L):
        a0, a1, a2 = vec[a, 0, l], vec[a, 1, l], vec[a, 2, l]
        b0, b1, b2 = vec[b, 0, l], vec[b, 1, l], vec[b, 2, l]
        vec[o, 0, l] = a1 * b2 - a2 * b1
        vec[o, 1, l] = a2 * b0 - a0 * b2
        vec[o, 2, l] = a0 * b1 - a1 * b0


@njit(**_LEAF_OPTS)
def _quadratic_forms(G, q, u, gq, sc, tag):
    """``gq[0, :n] = G q``, ``sc[_FA] = q G q / 2``, ``sc[_FUU] = u G u`` and ``sc[_FSU] = u G
    q`` for ``q, u (n, L)``: the foreshortening's forms of a body's ``G_m`` and of link 1's
    ``H_tip``. The slots are fixed, not arguments: a constant argument is typed as a literal
    and each distinct one would compile the function again."""
    n = q.shape[0]
    L = len(tag)
    for l in range(L):
        sc[_FA, l] = 0.0
        sc[_FUU, l] = 0.0
        sc[_FSU, l] = 0.0
    for k in range(n):
        for l in range(L):
            gq[0, k, l] = 0.0
        for m in range(n):
            g = G[k, m]
            for l in range(L):
                gq[0, k, l] += g * q[m, l]
                sc[_FUU, l] += u[k, l] * g * u[m, l]
        for l in range(L):
            sc[_FA, l] += 0.5 * q[k, l] * gq[0, k, l]
            sc[_FSU, l] += u[k, l] * gq[0, k, l]


@njit(inline="always", **_OPTS)
def _add_rigid_terms(M_b, mat, vec, l, jd, j01, j02, w00, w01, w02, w10, w20, nx1, nx2):
    """Add lane ``l``'s foreshortening increments to ``J`` (``mat[_J]``) and its copy in
    ``M_b``'s rotation block, ``W`` (``mat[_W]``) and the N rows (``vec[_NX]``):
    ``J[1, 1]`` and ``J[2, 2]`` gain ``jd``, ``J[0, 1]`` and ``J[0, 2]`` (both triangles) lose
    ``j01`` and ``j02``; ``W[0, :]`` gains ``w00, w01, w02``, ``W[1, 0]`` and ``W[2, 0]`` lose
    ``w10`` and ``w20``; ``N[1]`` loses ``nx1`` and ``N[2]`` gains ``nx2``. The one scatter of
    :func:`_foreshortening` (per point) and :func:`_foreshortening_moments`."""
    mat[_J, 1, 1, l] += jd
    mat[_J, 2, 2, l] += jd
    M_b[4, 4, l] += jd
    M_b[5, 5, l] += jd
    mat[_J, 0, 1, l] -= j01
    mat[_J, 1, 0, l] -= j01
    M_b[3, 4, l] -= j01
    M_b[4, 3, l] -= j01
    mat[_J, 0, 2, l] -= j02
    mat[_J, 2, 0, l] -= j02
    M_b[3, 5, l] -= j02
    M_b[5, 3, l] -= j02
    mat[_W, 0, 0, l] += w00
    mat[_W, 0, 1, l] += w01
    mat[_W, 0, 2, l] += w02
    mat[_W, 1, 0, l] -= w10
    mat[_W, 2, 0, l] -= w20
    vec[_NX, 1, l] -= nx1
    vec[_NX, 2, l] += nx2


@njit(**_LEAF_OPTS)
def _foreshortening(body, q, u, M_b, mat, vec, sc, gq, tag):
    """The foreshortening's corrections to one body's ``M_b``, ``J`` (``mat[_J]``), ``W``
    (``mat[_W]``), N rows (``vec[_NX]``) and elastic rows (``gq[1]``), summed over its mass
    points (:func:`flexarm_env.dynamics.body.body_terms`); ``mat[_A]`` and ``vec[_OXV]`` are
    read. Each point's sums run over its active coordinates only (``A_idx[A_ptr[p]:A_ptr[p +
    1]]``, :func:`pack`): a point of a full FE link moves with the slopes of the elements
    between it and the hub only. For a body without moments (a full FE link;
    :func:`_foreshortening_moments` otherwise). A separate compiled function: it keeps
    :func:`_body`'s compile time down."""
    m_pts, x_pts, S_pts, H_pts = body[12], body[13], body[14], body[15]
    A_ptr, A_idx = body[16], body[17]
    L = len(tag)
    for p in range(m_pts.shape[0]):
        mp = m_pts[p]
        xp = x_pts[p]
        a0, a1 = A_ptr[p], A_ptr[p + 1]
        for l in range(L):
            sc[_FC, l] = 0.0
            sc[_FF, l] = 0.0
            sc[_FW, l] = 0.0
            for a in range(3):
                vec[_RHO, a, l] = 0.0
                vec[_SPU, a, l] = 0.0
            vec[_RHO, 0, l] = xp
        for j in range(a0, a1):
            k = A_idx[j]
            for l in range(L):
                gq[2, k, l] = 0.0
            for i in range(a0, a1):
                m = A_idx[i]
                h = H_pts[p, k, m]
                for l in range(L):
                    gq[2, k, l] += h * q[m, l]
                    sc[_FC, l] += u[k, l] * h * u[m, l]
            for a in range(3):
                sa = S_pts[p, a, k]
                for l in range(L):
                    vec[_RHO, a, l] += sa * q[k, l]
                    vec[_SPU, a, l] += sa * u[k, l]
            for l in range(L):
                sc[_FF, l] -= 0.5 * gq[2, k, l] * q[k, l]
                sc[_FW, l] += gq[2, k, l] * u[k, l]
        for l in range(L):
            f = sc[_FF, l]
            w = sc[_FW, l]
            c = sc[_FC, l]
            om1, om2 = vec[_OMB, 1, l], vec[_OMB, 2, l]
            rh0, rh1, rh2 = vec[_RHO, 0, l], vec[_RHO, 1, l], vec[_RHO, 2, l]
            su0, su1, su2 = vec[_SPU, 0, l], vec[_SPU, 1, l], vec[_SPU, 2, l]
            r0 = rh0 + f
            rd0 = su0 - w
            # J, W and the N rows.
            _add_rigid_terms(M_b, mat, vec, l, mp * (2.0 * rh0 + f) * f, mp * f * rh1,
                             mp * f * rh2, mp * (r0 * rd0 - rh0 * su0), mp * f * su1,
                             mp * f * su2, mp * rh1 * w, mp * rh2 * w, mp * c * rh2,
                             mp * c * rh1)
            # The rate part of the point's acceleration, x row, and its change from the
            # linear model's (A rho + 2 Om x S u): A f e_x + 2 Om x (-w e_x) - c e_x.
            sc[_FACC, l] = (vec[_OXV, 0, l] + mat[_A, 0, 0, l] * r0 + mat[_A, 0, 1, l] * rh1
                            + mat[_A, 0, 2, l] * rh2 + 2.0 * (om1 * su2 - om2 * su1) - c)
            vec[_DP, 0, l] = mat[_A, 0, 0, l] * f - c
            vec[_DP, 1, l] = mat[_A, 1, 0, l] * f - 2.0 * w * om2
            vec[_DP, 2, l] = mat[_A, 2, 0, l] * f + 2.0 * w * om1
        for j in range(a0, a1):
            k = A_idx[j]
            sx, sy, sz = S_pts[p, 0, k], S_pts[p, 1, k], S_pts[p, 2, k]
            for l in range(L):
                f = sc[_FF, l]
                gk = gq[2, k, l]
                m1 = mp * (-f * sz - vec[_RHO, 2, l] * gk)
                m2 = mp * (f * sy + vec[_RHO, 1, l] * gk)
                M_b[4, 6 + k, l] += m1
                M_b[6 + k, 4, l] += m1
                M_b[5, 6 + k, l] += m2
                M_b[6 + k, 5, l] += m2
                gq[1, k, l] += mp * (sx * vec[_DP, 0, l] + sy * vec[_DP, 1, l]
                                     + sz * vec[_DP, 2, l] - gk * sc[_FACC, l])
            for i in range(a0, a1):
                m = A_idx[i]
                sxm = S_pts[p, 0, m]
                for l in range(L):
                    gk = gq[2, k, l]
                    gm = gq[2, m, l]
                    M_b[6 + k, 6 + m, l] += mp * (gk * gm - sx * gm - gk * sxm)



@njit(**_LEAF_OPTS)
def _foreshortening_moments(body, q, u, M_b, mat, vec, gq, fm, fv, tag):
    """What :func:`_foreshortening` adds, from the mass points' moments (:func:`_moments`)
    instead of a sum over the points: the same sums regrouped, equal to round-off
    (``tests/test_kernel_lanes.py``). With ``A`` the ``na`` coordinates the points' ``H_p``
    and ``S_p`` touch, ``G = sum m H``, ``Hx = sum m x H``, ``T[a, j] = sum m S[a, j] H`` and
    ``Q4[k, i, m, j] = sum m H[k, i] H[m, j]`` (:func:`_moments`): about ``3 na^4 + 6 na^3``
    products a lane against the points' ``P (5 na^2 + ...)``; a reduced link (``na = 3``,
    ``P = 20``) takes 1.1 us where its point sum took 2.4. Scratch: ``fm (9, na, na, L)``
    holds ``Xq = sum m H (q H q)``, ``Xu = sum m H (u H u)``, ``Yq = sum m (H q)(H q)^T``,
    ``V[a][j] = T[a, j] q`` and ``Wt[a][j] = T[a, j] u``; ``fv (20, >= na, L)`` the vectors
    contracted from them (rows: ``q T q``, ``u T q``, ``u T u``, ``R = sum_j q_j V[., j]``,
    ``U = sum_j u_j V[., j]`` for a = x, y, z, then ``Hx q``, ``Hx u``, ``G q``, and ``q``
    and ``u`` on ``A``)."""
    A, G, Hx, T, Q4 = body[18], body[19], body[20], body[21], body[22]
    L = len(tag)
    na = A.shape[0]
    qa, ua = fv[18], fv[19]  # q and u on A
    for k in range(na):
        for l in range(L):
            qa[k, l] = q[A[k], l]
            ua[k, l] = u[A[k], l]
    for r in range(9):
        for k in range(na):
            for i in range(na):
                for l in range(L):
                    fm[r, k, i, l] = 0.0
    for r in range(18):
        for k in range(na):
            for l in range(L):
                fv[r, k, l] = 0.0
    for k in range(na):
        for i in range(na):
            for m in range(na):
                for j in range(na):
                    c = Q4[k, i, m, j]
                    for l in range(L):
                        fm[0, k, i, l] += c * qa[m, l] * qa[j, l]
                        fm[1, k, i, l] += c * ua[m, l] * ua[j, l]
                        fm[2, k, m, l] += c * qa[i, l] * qa[j, l]
    for a in range(3):
        for j in range(na):
            for k in range(na):
                for i in range(na):
                    c = T[a, j, k, i]
                    for l in range(L):
                        fm[3 + a, j, k, l] += c * qa[i, l]
                        fm[6 + a, j, k, l] += c * ua[i, l]
                for l in range(L):
                    v = fm[3 + a, j, k, l]
                    fv[a, j, l] += qa[k, l] * v
                    fv[3 + a, j, l] += ua[k, l] * v
                    fv[6 + a, j, l] += ua[k, l] * fm[6 + a, j, k, l]
                    fv[9 + a, k, l] += qa[j, l] * v
                    fv[12 + a, k, l] += ua[j, l] * v
    for k in range(na):
        for i in range(na):
            h = Hx[k, i]
            g = G[k, i]
            for l in range(L):
                fv[15, k, l] += h * qa[i, l]
                fv[16, k, l] += h * ua[i, l]
                fv[17, k, l] += g * qa[i, l]
    # Lane by lane (scalar code).
    for l in range(L):
        om1, om2 = vec[_OMB, 1, l], vec[_OMB, 2, l]
        a00, a01, a02 = mat[_A, 0, 0, l], mat[_A, 0, 1, l], mat[_A, 0, 2, l]
        a10, a20 = mat[_A, 1, 0, l], mat[_A, 2, 0, l]
        oxv0 = vec[_OXV, 0, l]
        # sum m (2 rho_0 + f) f, sum m f rho_1, sum m f rho_2 (J), the W entries, the N rows.
        j1 = j2 = j3 = 0.0
        w00 = w01 = w02 = w10 = w20 = 0.0
        nx1 = nx2 = 0.0
        for j in range(na):
            qj = qa[j, l]
            uj = ua[j, l]
            j1 -= qj * (fv[15, j, l] + fv[0, j, l])
            j2 -= 0.5 * qj * fv[1, j, l]
            j3 -= 0.5 * qj * fv[2, j, l]
            w00 -= 0.5 * uj * fv[0, j, l] + qj * (fv[16, j, l] + fv[3, j, l])
            w01 -= 0.5 * uj * fv[1, j, l]
            w02 -= 0.5 * uj * fv[2, j, l]
            w10 += qj * fv[4, j, l]
            w20 += qj * fv[5, j, l]
            nx1 += qj * fv[8, j, l]
            nx2 += qj * fv[7, j, l]
            for i in range(na):
                xq = fm[0, j, i, l]
                j1 += 0.25 * qj * xq * qa[i, l]
                w00 += 0.5 * qj * xq * ua[i, l]
        _add_rigid_terms(M_b, mat, vec, l, j1, j2, j3, w00, w01, w02, w10, w20, nx1, nx2)
        # The coupling rows 4 and 5, the elastic rows and the elastic block.
        for k in range(na):
            ak = A[k]
            m1 = 0.5 * fv[2, k, l] - fv[11, k, l]
            m2 = fv[10, k, l] - 0.5 * fv[1, k, l]
            M_b[4, 6 + ak, l] += m1
            M_b[6 + ak, 4, l] += m1
            M_b[5, 6 + ak, l] += m2
            M_b[6 + ak, 5, l] += m2
            gf = 0.0
            gc = 0.0
            for i in range(na):
                qi = qa[i, l]
                gf -= 0.5 * fm[0, k, i, l] * qi
                gc += fm[1, k, i, l] * qi
            facc = (oxv0 * fv[17, k, l] + a00 * (fv[15, k, l] + fv[9, k, l] + gf)
                    + a01 * fv[10, k, l] + a02 * fv[11, k, l]
                    + 2.0 * (om1 * fv[14, k, l] - om2 * fv[13, k, l]) - gc)
            gq[1, ak, l] += (-0.5 * (a00 * fv[0, k, l] + a10 * fv[1, k, l] + a20 * fv[2, k, l])
                             - fv[6, k, l] - 2.0 * om2 * fv[4, k, l] + 2.0 * om1 * fv[5, k, l]
                             - facc)
            for i in range(na):
                M_b[6 + ak, 6 + A[i], l] += fm[2, k, i, l] - fm[3, k, i, l] - fm[3, i, k, l]


@njit(**_LEAF_OPTS)
def _body(body, q, u, M_b, r_b, Z, Zu, Y, mat, vec, sc, tag, gq, fm, fv):
    """Fill ``M_b (6+n, 6+n, L)`` and ``r_b = f_grav - h_vp (6+n, L)`` of one body over its
    quasi-velocities (V, Omega, u): ``q, u (n, L)``; ``V, Om, g`` (body axes) are read from the
    ``vec`` slots ``_VB, _OMB, _GB``; ``s = int r dm`` is left in ``vec[_S]``. The
    foreshortening terms (:mod:`flexarm_env.dynamics.body`) use ``gq (3, >= n, L)``: ``G_m q``,
    the corrections of the elastic rows, ``H_p q``; and, from a body's moments, the scratch
    ``fm`` and ``fv`` of :func:`_foreshortening_moments`."""
    mass, c0, C1, E0, D, S_ptr, S_idx, S_val, I_rot, P, M_uu, G_m = body[:12]
    n = q.shape[0]
    L = len(tag)
    # Foreshortening: G_m q, q G_m q / 2, u G_m u and u G_m q.
    _quadratic_forms(G_m, q, u, gq, sc, tag)
    for k in range(n):
        for l in range(L):
            gq[1, k, l] = 0.0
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
    for l in range(L):
        vec[_S, 0, l] -= sc[_FA, l]
        vec[_SU, 0, l] -= sc[_FSU, l]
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
        for l in range(L):
            M_b[0, 6 + k, l] -= gq[0, k, l]
            M_b[6 + k, 0, l] -= gq[0, k, l]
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

    _cross(vec, _OMB, _VB, _OXV, tag)
    for l in range(L):
        om0, om1, om2 = vec[_OMB, 0, l], vec[_OMB, 1, l], vec[_OMB, 2, l]
        sc[_OMSQ, l] = om0 * om0 + om1 * om1 + om2 * om2
    for a in range(3):
        for b in range(3):
            for l in range(L):
                mat[_A, a, b, l] = vec[_OMB, a, l] * vec[_OMB, b, l]
        for l in range(L):
            mat[_A, a, a, l] -= sc[_OMSQ, l]
    for a in range(3):
        for l in range(L):
            vec[_NX, a, l] = 0.0
    # A compile-time choice (the length of a tuple argument is a constant and the dead
    # branch is pruned), so that a specialisation compiles only the one its arm uses.
    if len(body) == 19:  # :func:`pack`'s 18 arrays and ``(None,)``: no moments (a full FE link)
        _foreshortening(body, q, u, M_b, mat, vec, sc, gq, tag)
    else:
        _foreshortening_moments(body, q, u, M_b, mat, vec, gq, fm, fv, tag)

    # Velocity products (Kane) and gravity.
    _cross(vec, _OMB, _S, _OXS, tag)
    _cross(vec, _OMB, _OXS, _OXOXS, tag)
    _cross(vec, _OMB, _SU, _OXSU, tag)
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
    _cross(vec, _OMB, _JOM, _OXJOM, tag)
    _cross(vec, _S, _OXV, _SXOXV, tag)
    _cross(vec, _S, _GB, _SXG, tag)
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
        r_b[0, l] += sc[_FUU, l]
        r_b[3, l] -= vec[_NX, 0, l]
        r_b[4, l] -= vec[_NX, 1, l]
        r_b[5, l] -= vec[_NX, 2, l]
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
            acc = 0.0
            grav = 0.0
            for a in range(3):
                c = C1[a, k]
                acc += vec[_OXV, a, l] * c
                grav += vec[_GB, a, l] * c
                for b in range(3):
                    acc += (mat[_A, a, b, l] * Y[b, a, k, l]
                            + 2.0 * mat[_SK, a, b, l] * Zu[a, b, k, l])
            acc += gq[1, k, l]
            grav -= vec[_GB, 0, l] * gq[0, k, l]
            r_b[6 + k, l] = grav - acc


@njit(inline="always", **_OPTS)
def _link2_frame(q, qd, params, mat, vec, sc, tag, gq):
    """Link 1's deformed tip, the frame link 2 hangs on, for a block ``q, qd (nq, L)``: its
    point ``a`` (``vec[_AV]``, link-1 axes, foreshortened by ``q1 H_tip q1 / 2``) and rate
    (``_ADV``), its small rotation angles (``_PV``, Rt = Rz Ry Rx) and rates (``_PDV``), their
    sines and cosines and those of theta2 (``sc``), ``Q = Rt Rz(theta2)``, link 2's axes in
    link 1's (``mat[_Q]``), ``H_tip q1`` (``gq[0]``) and ``qd1 H_tip qd1`` (``sc[_FUU]``,
    which link 1's :func:`_body` has read and link 2's overwrites)."""
    n1 = params[0]
    Ta, Tpsi, a0, Ht = params[4], params[5], params[6], params[12]
    L = len(tag)
    q1 = q[2:2 + n1]
    qd1 = qd[2:2 + n1]
    _quadratic_forms(Ht, q1, qd1, gq, sc, tag)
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
        vec[_AV, 0, l] -= sc[_FA, l]
        vec[_ADV, 0, l] -= sc[_FSU, l]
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


@njit(**_LEAF_OPTS)
def _assemble(x, tau, params, ws):
    """Fill ``ws``'s ``M (nq, nq, L)`` and ``f (nq, L)`` so that ``M qdd = f`` for a block
    ``x (nx, L)``, ``tau (2, L)``; the gravity potential energy goes to ``sc[_VG]``."""
    (n1, n2, b1, b2, Ta, Tpsi, a0, grav, Kmat, Dmat, _tb, _l2, _ht, _hb, _na) = params
    (Z, Zu, Y, mat, Mb1, rb1, Mb2, rb2, M, f, J2, MJ, vec, sc, bad, tag, gq, fm, fv) = ws
    nq = 2 + n1 + n2
    nf = 2 + n1
    L = len(tag)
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
        vec[_G1, 0, l] = vec[_GB, 0, l]
        vec[_G1, 1, l] = vec[_GB, 1, l]
        vec[_G1, 2, l] = gr2
        vec[_VB, 0, l] = 0.0
        vec[_VB, 1, l] = 0.0
        vec[_VB, 2, l] = 0.0
        vec[_OMB, 0, l] = 0.0
        vec[_OMB, 1, l] = 0.0
        vec[_OMB, 2, l] = qd[0, l]

    # Link 1: V = 0, Omega = dtheta1 e3; quasi-velocity rows 5 and 6.. map to q rows 0 and 2..
    _body(b1, q1, qd1, Mb1, rb1, Z, Zu, Y, mat, vec, sc, tag, gq, fm, fv)
    for l in range(L):
        sc[_VG, l] = -(vec[_G1, 0, l] * vec[_S, 0, l] + vec[_G1, 1, l] * vec[_S, 1, l]
                       + vec[_G1, 2, l] * vec[_S, 2, l])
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
    _link2_frame(q, qd, params, mat, vec, sc, tag, gq)
    for l in range(L):
        cx, sx = sc[_CX, l], sc[_SX, l]
        cy, sy = sc[_CY, l], sc[_SY, l]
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
        q00, q01, q02 = mat[_Q, 0, 0, l], mat[_Q, 0, 1, l], mat[_Q, 0, 2, l]
        q10, q11, q12 = mat[_Q, 1, 0, l], mat[_Q, 1, 1, l], mat[_Q, 1, 2, l]
        q20, q21, q22 = mat[_Q, 2, 0, l], mat[_Q, 2, 1, l], mat[_Q, 2, 2, l]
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
        # ... - Q^T e_x (qd1 H_tip qd1), the foreshortening's velocity product.
        hh = sc[_FUU, l]  # qd1 H_tip qd1 (_link2_frame)
        vec[_KV, 0, l] -= q00 * hh
        vec[_KV, 1, l] -= q01 * hh
        vec[_KV, 2, l] -= q02 * hh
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
            t0k = t0 - gq[0, k, l]
            for r in range(3):
                J2[r, 2 + k, l] = (mat[_Q, 0, r, l] * t0k + mat[_Q, 1, r, l] * t1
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
    _body(b2, q2, qd2, Mb2, rb2, Z, Zu, Y, mat, vec, sc, tag, gq, fm, fv)
    m2 = b2[0]
    for l in range(L):
        sc[_VG, l] -= (vec[_GB, 0, l] * vec[_S, 0, l] + vec[_GB, 1, l] * vec[_S, 1, l]
                       + vec[_GB, 2, l] * vec[_S, 2, l]
                       + m2 * (vec[_G1, 0, l] * vec[_AV, 0, l] + vec[_G1, 1, l] * vec[_AV, 1, l]
                               + vec[_G1, 2, l] * vec[_AV, 2, l]))
    nb = 6 + n2
    for i in range(nb):
        for l in range(L):
            acc = 0.0
            for j in range(3):
                acc += Mb2[i, j, l] * vec[_KV, j, l]
            for j in range(3):
                acc += Mb2[i, 3 + j, l] * vec[_KO, j, l]
            rb2[i, l] -= acc
    # M += J2^T Mb2 J2 and f += J2^T rb2 with J2 = [[J2_frame, 0], [0, I]].
    for i in range(nb):
        for j in range(nf):
            for l in range(L):
                acc = 0.0
                for r in range(6):
                    acc += Mb2[i, r, l] * J2[r, j, l]
                MJ[i, j, l] = acc
        for k in range(n2):
            for l in range(L):
                MJ[i, nf + k, l] = Mb2[i, 6 + k, l]
    for i in range(nf):
        for l in range(L):
            acc = 0.0
            for r in range(6):
                acc += J2[r, i, l] * rb2[r, l]
            f[i, l] += acc
        for j in range(nq):
            for l in range(L):
                acc = 0.0
                for r in range(6):
                    acc += J2[r, i, l] * MJ[r, j, l]
                M[i, j, l] += acc
    for k in range(n2):
        for l in range(L):
            f[nf + k, l] += rb2[6 + k, l]
        for j in range(nq):
            for l in range(L):
                M[nf + k, j, l] += MJ[6 + k, j, l]


@njit(inline="always", **_OPTS)
def _cholesky(M, d, bad, tag):
    """Lower Cholesky factor of every lane's ``M (n, n, L)`` in place (``d (L,)`` scratch,
    ``L = len(tag)``, a compile-time constant for a tuple tag); a lane whose pivot is not
    positive sets ``bad[l]`` (its factor is then meaningless)."""
    n = M.shape[0]
    L = len(tag)
    for j in range(n):
        for l in range(L):
            d[l] = M[j, j, l]
        for k in range(j):
            for l in range(L):
                d[l] -= M[j, k, l] * M[j, k, l]
        for l in range(L):
            p = d[l]
            bad[l] |= p <= 0.0
            p = np.sqrt(p)
            d[l] = p
            M[j, j, l] = p
        for i in range(j + 1, n):
            for k in range(j):
                for l in range(L):
                    M[i, j, l] -= M[i, k, l] * M[j, k, l]
            for l in range(L):
                M[i, j, l] = M[i, j, l] / d[l]


@njit(inline="always", **_OPTS)
def _cholesky_solve(C, f, out, tag):
    """``out (n, L)`` solving ``C C^T out = f`` for the factor ``C`` of :func:`_cholesky`;
    ``f (n, L)`` is overwritten (forward substitution)."""
    n = f.shape[0]
    L = len(tag)
    for i in range(n):
        for k in range(i):
            for l in range(L):
                f[i, l] -= C[i, k, l] * f[k, l]
        for l in range(L):
            f[i, l] = f[i, l] / C[i, i, l]
    for i in range(n - 1, -1, -1):
        for l in range(L):
            out[i, l] = f[i, l]
        for k in range(i + 1, n):
            for l in range(L):
                out[i, l] -= C[k, i, l] * out[k, l]
        for l in range(L):
            out[i, l] = out[i, l] / C[i, i, l]


@njit(inline="always", **_OPTS)
def _nan_lanes(out, bad, tag):
    """NaN in every row of the lanes of ``out (n, L)`` that ``bad`` flags."""
    for l in range(len(tag)):
        if bad[l]:
            for i in range(out.shape[0]):
                out[i, l] = np.nan


@njit(inline="always", **_OPTS)
def _solve(ws, qdd):
    """``qdd (nq, L)`` solving the ``M qdd = f`` that :func:`_assemble` left in ``ws``: a
    Cholesky factorisation per lane, in place; a lane whose pivot is not positive gets NaN
    accelerations (its later values are discarded) without stopping the others."""
    M, f, sc, bad = ws[8], ws[9], ws[13], ws[14]
    tag = ws[15]
    for l in range(len(tag)):
        bad[l] = False
    _cholesky(M, sc[_D], bad, tag)
    _cholesky_solve(M, f, qdd, tag)
    _nan_lanes(qdd, bad, tag)


@njit(inline="always", **_OPTS)
def _evaluate(x, tau, params, out, ws, mode):
    """One block ``x (nx, L)``: the state derivative into ``out (nx, L)`` (``mode`` _STEP or
    _RHS), or the kinetic, elastic and gravity energies into ``out[:3]`` (_ENERGIES)."""
    nq = x.shape[0] // 2
    L = len(ws[15])
    _assemble(x, tau, params, ws)
    if mode == _ENERGIES:
        M, sc = ws[8], ws[13]
        Kmat = params[8]
        for r in range(3):
            for l in range(L):
                out[r, l] = 0.0
        for i in range(nq):
            for j in range(nq):
                kij = Kmat[i, j]
                for l in range(L):
                    out[0, l] += x[nq + i, l] * M[i, j, l] * x[nq + j, l]
                    out[1, l] += x[i, l] * kij * x[j, l]
        for l in range(L):
            out[0, l] *= 0.5
            out[1, l] *= 0.5
            out[2, l] = sc[_VG, l]
        return
    for i in range(nq):
        for l in range(L):
            out[i, l] = x[nq + i, l]
    _solve(ws, out[nq:])


@njit(inline="always", **_OPTS)
def _tip(q, params, ws, out, o):
    """Tip B of a block ``q (>= nq, L)`` in world axes into ``out[o:o + 3]``:
    ``Rz(theta1) (a + Q (L2 e1 + Tb q2 - e1 q2 Hb q2 / 2))`` (:func:`_link2_frame`)."""
    n1, Tb, L2, Hb = params[0], params[10], params[11], params[13]
    mat, vec, sc, tag, gq = ws[3], ws[12], ws[13], ws[15], ws[16]
    L = len(tag)
    nf = 2 + n1
    n2 = Tb.shape[1]
    _link2_frame(q, q, params, mat, vec, sc, tag, gq)
    for l in range(L):
        lx = L2
        ly = lz = 0.0
        for k in range(n2):
            lx += Tb[0, k] * q[nf + k, l]
            ly += Tb[1, k] * q[nf + k, l]
            lz += Tb[2, k] * q[nf + k, l]
            for m in range(n2):
                lx -= 0.5 * q[nf + k, l] * Hb[k, m] * q[nf + m, l]
        bx = vec[_AV, 0, l] + mat[_Q, 0, 0, l] * lx + mat[_Q, 0, 1, l] * ly + mat[_Q, 0, 2, l] * lz
        by = vec[_AV, 1, l] + mat[_Q, 1, 0, l] * lx + mat[_Q, 1, 1, l] * ly + mat[_Q, 1, 2, l] * lz
        bz = vec[_AV, 2, l] + mat[_Q, 2, 0, l] * lx + mat[_Q, 2, 1, l] * ly + mat[_Q, 2, 2, l] * lz
        c1, s1 = np.cos(q[0, l]), np.sin(q[0, l])
        out[o, l] = c1 * bx - s1 * by
        out[o + 1, l] = s1 * bx + c1 * by
        out[o + 2, l] = bz


@njit(**_LEAF_OPTS)
def _tip_motion(x, params, ws, h, xs, out):
    """Tip B, its velocity (the central difference ``(tip(q + h qd) - tip(q - h qd)) / 2h``)
    and the rigid arm's tip at the same joint angles, of a block ``x (nx, L)``: ``out (9, L)``.
    """
    nq = x.shape[0] // 2
    L = len(ws[15])
    L1, L2 = params[6][0], params[11]
    for m in range(3):
        step = (0.0, h, -h)[m]
        for i in range(nq):
            for l in range(L):
                xs[i, l] = x[i, l] + step * x[nq + i, l]
        _tip(xs, params, ws, out, 3 * m)
    for l in range(L):
        for r in range(3):
            out[3 + r, l] = (out[3 + r, l] - out[6 + r, l]) / (2.0 * h)
        th1, th12 = x[0, l], x[0, l] + x[1, l]
        out[6, l] = L1 * np.cos(th1) + L2 * np.cos(th12)
        out[7, l] = L1 * np.sin(th1) + L2 * np.sin(th12)
        out[8, l] = 0.0


@njit(inline="always", **_OPTS)
def _process_block(x, tau, dt, substeps, a, b, params, ws, k, xs, mode):
    """One block ``x (nx, L)`` by ``mode``: _STEP advances it in place by ``dt`` in
    ``substeps`` steps of the explicit Runge-Kutta tableau ``a (S, S)``, ``b (S,)`` (stages in
    ``k (S, nx, L)``; zero coefficients skipped); _RHS and _ENERGIES evaluate it once into
    ``k[0]``. Every evaluation goes through one call site of the inlined :func:`_evaluate`, so
    that its code is compiled once (cold start), and ``mode`` stays a run-time value (a
    constant argument would be typed as a literal and compile a second specialisation)."""
    nx = x.shape[0]
    L = len(ws[15])
    S = b.shape[0]
    h = dt / substeps
    stages = S * substeps if mode == _STEP else 1
    for j in range(stages):
        s = j % S
        for i in range(nx):
            for l in range(L):
                xs[i, l] = x[i, l]
        for r in range(s):
            c = h * a[s, r]
            if c != 0.0:
                for i in range(nx):
                    for l in range(L):
                        xs[i, l] += c * k[r, i, l]
        _evaluate(xs, tau, params, k[s], ws, mode)
        if mode == _STEP and s == S - 1:
            for r in range(S):
                c = h * b[r]
                if c != 0.0:
                    for i in range(nx):
                        for l in range(L):
                            x[i, l] += c * k[r, i, l]


@njit(inline="always", **_OPTS)
def _load_block(states, torques, b0, x, tau, tag):
    """Rows ``b0 .. b0 + L - 1`` of ``states (B, nx)`` and ``torques (B, 2)`` into the block
    ``x (nx, L)``, ``tau (2, L)``; past the batch's end the last row is repeated (padding)."""
    batch, nx = states.shape
    for l in range(len(tag)):
        row = min(b0 + l, batch - 1)
        for i in range(nx):
            x[i, l] = states[row, i]
        tau[0, l] = torques[row, 0]
        tau[1, l] = torques[row, 1]


@njit(inline="always", **_OPTS)
def _store_block(result, out, b0, tag):
    """The block ``result (>= width, L)`` into rows ``b0 ..`` of ``out (B, width)``, the
    padding lanes dropped."""
    for l in range(min(len(tag), out.shape[0] - b0)):
        for i in range(out.shape[1]):
            out[b0 + l, i] = result[i, l]


@njit(nogil=True, **_OPTS)
def _run(mode, states, torques, dt, substeps, a, b, params, tag):
    """Every row of ``states (B, nx)`` with ``torques (B, 2)`` held, in blocks of
    ``len(tag)`` arms, by ``mode``: one period of ``dt`` in ``substeps`` steps of the tableau
    ``a``, ``b`` (``(B, nx)`` new states), the state
    derivatives (``(B, nx)``), the energies (``(B, 3)``) or :func:`_tip_motion` with
    ``h = dt`` (``(B, 9)``)."""
    batch, nx = states.shape
    L = len(tag)
    width = nx
    if mode == _ENERGIES:
        width = 3
    elif mode == _TIPS:
        width = 9
    out = np.empty((batch, width))
    if batch == 0:
        return out
    ws = workspace(params[0], params[1], params[14], tag)
    x = np.empty((nx, L))
    tau = np.empty((2, L))
    k = np.empty((max(b.shape[0], 1), nx, L))
    xs = np.empty((nx, L))
    tips = np.empty((9, L))
    for b0 in range(0, batch, L):
        _load_block(states, torques, b0, x, tau, tag)
        if mode == _TIPS:
            _tip_motion(x, params, ws, dt, xs, tips)
            result = tips
        else:
            _process_block(x, tau, dt, substeps, a, b, params, ws, k, xs, mode)
            result = x if mode == _STEP else k[0]
        _store_block(result, out, b0, tag)
    return out


@njit(nogil=True, **_OPTS)
def _run_rosenbrock(states, torques, dt, substeps, a, gamma, b, g, params, tag):
    """Every row of ``states (B, nx)`` advanced by ``dt`` in ``substeps`` steps of the
    Rosenbrock-W method ``a``, ``gamma`` (``(S, S - 1)``), ``b (S,)``, ``g`` with ``torques
    (B, 2)`` held, in blocks of ``len(tag)`` arms: ``(B, nx)`` new states.

    ``W = [[0, I], [-M0^-1 K, -M0^-1 D]]``, ``M0`` the mass matrix at the step's start, so
    that a stage's ``(I - h g W) k = h f(y + sum_j a_ij k_j) + h W s`` (``s = sum_j gamma_ij
    k_j``) reduces to ``(M0 + h g D + (h g)^2 K) k_v = h (M0 f_v - K s_q - D s_v) - h g K
    r_q``, ``k_q = r_q + h g k_v``, ``r_q = h (f_q + s_v)``: one Cholesky factorisation a step
    and none of ``M0``'s inverse (the numpy form is ``integrate._rosenbrock_w``). Separate from
    :func:`_run` so that the Runge-Kutta specialisations' compile time does not grow; it
    shares :func:`_assemble`'s compiled code."""
    batch, nx = states.shape
    nq = nx // 2
    L = len(tag)
    out = np.empty((batch, nx))
    if batch == 0:
        return out
    ws = workspace(params[0], params[1], params[14], tag)
    Kmat, Dmat = params[8], params[9]
    S = b.shape[0]
    x = np.empty((nx, L))
    tau = np.empty((2, L))
    k = np.empty((S, nx, L))
    xs = np.empty((nx, L))
    s = np.empty((nx, L))
    M0 = np.empty((nq, nq, L))
    A = np.empty((nq, nq, L))
    acc = np.empty((nq, L))
    rq = np.empty((nq, L))
    rhs = np.empty((nq, L))
    kv = np.empty((nq, L))
    d = np.empty(L)
    bad = np.empty(L, dtype=np.bool_)
    h = dt / substeps
    gh = g * h
    for b0 in range(0, batch, L):
        _load_block(states, torques, b0, x, tau, tag)
        for _ in range(substeps):
            for st in range(S):
                for i in range(nx):
                    for l in range(L):
                        xs[i, l] = x[i, l]
                        s[i, l] = 0.0
                for j in range(st):
                    c = a[st, j]
                    if c != 0.0:
                        for i in range(nx):
                            for l in range(L):
                                xs[i, l] += c * k[j, i, l]
                    c = gamma[st, j]
                    if c != 0.0:
                        for i in range(nx):
                            for l in range(L):
                                s[i, l] += c * k[j, i, l]
                _assemble(xs, tau, params, ws)
                M = ws[8]
                if st == 0:
                    for i in range(nq):
                        for j in range(nq):
                            kij = gh * (Dmat[i, j] + gh * Kmat[i, j])
                            for l in range(L):
                                M0[i, j, l] = M[i, j, l]
                                A[i, j, l] = M[i, j, l] + kij
                    for l in range(L):
                        bad[l] = False
                    _cholesky(A, d, bad, tag)
                _solve(ws, acc)
                for i in range(nq):
                    for l in range(L):
                        rq[i, l] = h * (xs[nq + i, l] + s[nq + i, l])
                for i in range(nq):
                    for l in range(L):
                        rhs[i, l] = 0.0
                    for j in range(nq):
                        kij, dij = Kmat[i, j], Dmat[i, j]
                        for l in range(L):
                            rhs[i, l] += (h * (M0[i, j, l] * acc[j, l] - kij * s[j, l]
                                               - dij * s[nq + j, l]) - gh * kij * rq[j, l])
                _cholesky_solve(A, rhs, kv, tag)
                for i in range(nq):
                    for l in range(L):
                        k[st, i, l] = rq[i, l] + gh * kv[i, l]
                        k[st, nq + i, l] = kv[i, l]
            for r in range(S):
                c = b[r]
                if c != 0.0:
                    for i in range(nx):
                        for l in range(L):
                            x[i, l] += c * k[r, i, l]
            _nan_lanes(x, bad, tag)
        _store_block(x, out, b0, tag)
    return out


def _tag(batch: int, lanes: int | None):
    return lane_tag(lanes_for(batch) if lanes is None else lanes)


#: The lane specialisations of :func:`_run` this process has called, by packed-model type
#: (:func:`_model_type`): ``1`` and ``8`` the compile-time ones, ``0`` the run-time one.
_CALLED: dict[tuple[bool, bool], set[int]] = {}


#: Index in a packed body (:func:`pack`) of its moments' first entry, None without them.
_MOMENTS = 18


def _model_type(params) -> tuple[bool, bool]:
    """What sets the numba type of a packed model: whether each body carries moments."""
    return params[2][_MOMENTS] is None, params[3][_MOMENTS] is None


def _kind(lanes: int) -> int:
    return lanes if lanes in CONSTANT_LANES else 0


def _call(mode, states, torques, dt, substeps, a, b, params, tag):
    """:func:`_run`, recording the specialisation it used (:data:`_CALLED`)."""
    out = _run(mode, states, torques, dt, substeps, a, b, params, tag)
    _CALLED.setdefault(_model_type(params), set()).add(_kind(len(tag)))
    return out


def _evaluation_tag(batch: int, lanes: int | None, params):
    """The tag of a call that takes no step (right-hand sides, energies, tips): that of
    :func:`_tag`, unless it is a lane specialisation that has not run in this process for this
    model type while another has, which it then takes (the same result bit for bit).
    Compiling one costs 25-40 s, and these calls cost microseconds a row at any lane count:
    the energies and tip kinematics of a trajectory after a scalar simulation (``flexarm
    simulate``'s output table) or the Jacobian batch of an implicit solver would otherwise
    compile a lane specialisation for them alone. One or two rows keep the scalar one (an
    integrator's right-hand side, called many times)."""
    if lanes is None:
        lanes = lanes_for(batch)
        called = _CALLED.get(_model_type(params), set())
        if lanes > 1 and called and _kind(lanes) not in called:
            if 8 in called:
                lanes = 8
            elif 0 in called:  # any run-time count; 8 would be the compile-time one
                lanes = min(batch, 64) if min(batch, 64) not in CONSTANT_LANES else 16
            else:
                lanes = 1
    return lane_tag(lanes)


def _rows(a) -> np.ndarray:
    """`a` as a writeable C-contiguous float64 array: one array type, so that no second
    specialisation compiles for a read-only or strided input."""
    a = np.ascontiguousarray(a, dtype=float)
    return a if a.flags.writeable else a.copy()


def rk_period(states, torques, dt, substeps, a, b, params, lanes=None):
    """Every row of ``states (B, nx)`` advanced by ``dt`` in ``substeps`` steps of the explicit
    Runge-Kutta tableau ``a (S, S)``, ``b (S,)`` with ``torques (B, 2)`` held, in blocks of
    ``lanes`` arms (default :func:`lanes_for`); a new array. Every ``lanes`` gives the same
    result bit for bit."""
    a = np.ascontiguousarray(a, dtype=float)
    b = np.ascontiguousarray(b, dtype=float)
    if a.shape != (b.size, b.size) or b.ndim != 1 or b.size < 1:
        raise ValueError(f"a Runge-Kutta tableau needs a (S, S) and b (S,), got {a.shape} "
                         f"and {b.shape}")
    return _call(_STEP, _rows(states), _rows(torques), float(dt), int(substeps), a, b, params,
                 _tag(states.shape[0], lanes))


def rosenbrock_period(states, torques, dt, substeps, method, params, lanes=None):
    """Every row of ``states (B, nx)`` advanced by ``dt`` in ``substeps`` steps of the
    Rosenbrock-W method `method` (:class:`~flexarm_env.dynamics.integrate.RosenbrockW`) with
    ``torques (B, 2)`` held, in blocks of ``lanes`` arms (default :func:`lanes_for`); a new
    array, the same bit for bit for every ``lanes``. A lane whose mass or stage matrix is not
    positive definite comes back NaN."""
    return _run_rosenbrock(_rows(states), _rows(torques), float(dt), int(substeps),
                           np.ascontiguousarray(method.a, dtype=float),
                           np.ascontiguousarray(method.gamma, dtype=float),
                           np.ascontiguousarray(method.b, dtype=float), float(method.g), params,
                           _tag(states.shape[0], lanes))


#: The tableau argument of the calls that take no step.
_NO_STEP = (np.zeros((1, 1)), np.zeros(1))


def rhs_batch(states, torques, params, lanes=None):
    """State derivatives of every row of ``states (B, nx)``."""
    return _call(_RHS, _rows(states), _rows(torques), 0.0, 1, *_NO_STEP, params,
                 _evaluation_tag(states.shape[0], lanes, params))


def energies_batch(states, params, lanes=None):
    """Kinetic, elastic and gravity energy of every row of ``states (B, nx)``: ``(B, 3)``."""
    return _call(_ENERGIES, _rows(states), np.zeros((states.shape[0], 2)), 0.0, 1, *_NO_STEP,
                 params, _evaluation_tag(states.shape[0], lanes, params))


def tip_motion_batch(states, h, params, lanes=None):
    """Tip B, its velocity (central difference of step ``h`` along ``qd``) and the rigid-arm
    tip of every row of ``states (B, nx)``: ``(B, 9)``."""
    return _call(_TIPS, _rows(states), np.zeros((states.shape[0], 2)), float(h), 1, *_NO_STEP,
                 params, _evaluation_tag(states.shape[0], lanes, params))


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


def _compressed_rows(mask: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(row pointers, column indices)`` of the True entries of a 2-d boolean `mask`, in
    compressed-row form (int64, contiguous)."""
    ptr = np.concatenate(([0], np.cumsum(mask.sum(axis=1)))).astype(np.int64)
    return ptr, np.ascontiguousarray(np.nonzero(mask)[1], np.int64)


def _touched(inv) -> np.ndarray:
    """``(P, n)`` mask: the coordinates each mass point's ``H_p`` (rows or columns) or
    ``S_p`` touch; the others add exact zeros to its sums."""
    H = np.asarray(inv.H_points, float)
    S = np.asarray(inv.S_points, float)
    return (H != 0.0).any(axis=2) | (H != 0.0).any(axis=1) | (S != 0.0).any(axis=1)


def _active_coordinates(inv) -> tuple:
    """``(A_ptr, A_idx)``: :func:`_touched` per mass point, in compressed-row form."""
    return _compressed_rows(_touched(inv))


def _moments(inv, use: bool | None = None) -> tuple:
    """``(A, G, Hx, T, Q4)`` of :func:`_foreshortening_moments` for a body's mass points:
    ``A`` the coordinates their ``H_p`` or ``S_p`` touch (``na`` of them), ``G = sum m H``,
    ``Hx = sum m x H``, ``T[a, j, k, i] = sum m S[a, j] H[k, i]`` and ``Q4[k, i, m, j] =
    sum m H[k, i] H[m, j]``, all over ``A``. Built where they are cheaper than the point sums
    (``na^2 <= P``: a reduced link, not a full FE one, whose ``na^4`` would be large) or
    where `use` says so; else ``(None,)``, and :func:`_body` sums over the points."""
    m = np.asarray(inv.m_points, float)
    S = np.asarray(inv.S_points, float)
    H = np.asarray(inv.H_points, float)
    A = np.flatnonzero(_touched(inv).any(axis=0)).astype(np.int64)
    if use is None:
        use = m.size > 0 and A.size ** 2 <= m.size
    if not use or A.size == 0:
        return (None,)
    HA = H[:, A][:, :, A]
    c = np.ascontiguousarray
    return (A, c(np.einsum("p,pki->ki", m, HA)),
            c(np.einsum("p,p,pki->ki", m, np.asarray(inv.x_points, float), HA)),
            c(np.einsum("p,paj,pki->ajki", m, S[:, :, A], HA)),
            c(np.einsum("p,pki,pmj->kimj", m, HA, HA)))


def pack(model, moments: bool | None = None) -> tuple:
    """The model's arrays in the layout :func:`_assemble` expects: writeable contiguous
    float64 (:func:`_rows`: a read-only one, as a full FE link's tip maps are, is another
    array type and would compile every specialisation a second time), except ``Sab``, stored
    as the nonzeros of its ``(9 n, n)`` reshape in compressed-row form (int64 row pointers and
    column indices, float64 values), and each body's foreshortening moments
    (:func:`_moments`; `moments` True or False forces them on or off, for a test)."""
    def body(inv):
        c = _rows
        n = int(inv.n)
        S = np.asarray(inv.Sab, float).reshape(9 * n, n)
        nonzero = S != 0.0
        S_ptr, S_idx = _compressed_rows(nonzero)
        return (float(inv.mass), c(inv.c0), c(inv.C1), c(inv.E0), c(inv.D), S_ptr, S_idx,
                c(S[nonzero]), c(inv.I_rot), c(inv.P), c(inv.M_uu), c(inv.G_m),
                c(inv.m_points), c(inv.x_points), c(inv.S_points), c(inv.H_points)
                ) + _active_coordinates(inv) + _moments(inv, moments)
    b1, b2 = model.bodies
    bodies = body(b1), body(b2)
    return (int(b1.n), int(b2.n), *bodies,
            _rows(b1.tip_displacement), _rows(b1.tip_rotation),
            np.array([model.config.links[0].length, 0.0, 0.0]), _rows(model.gravity),
            _rows(model.K), _rows(model.D), _rows(b2.tip_displacement),
            float(model.config.links[1].length), _rows(b1.H_tip), _rows(b2.H_tip),
            max(0 if b[_MOMENTS] is None else b[_MOMENTS].size for b in bodies))
