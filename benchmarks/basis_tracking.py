"""How reduced bases track the full FE model under the reference's recorded torques.

The full-model reference of ``tests/test_env_full_model.py`` (``tests/full_model_reference.py``:
the arm of FlexArm2BT-v0 as a full FE model, 8 elements a link, Radau at rtol 1e-9, driven by
the joint torques full-state LQR gave in the env) is replayed on reduced models of the same arm:
each starts from the reference's start mapped onto its coordinates
(:func:`~flexarm_env.dynamics.kinematics.transfer_state`) and is integrated with DOP853 at the
same tolerance, one control period at a time, so the error is the discretisation's alone (not
the env's fixed step, not a different start). Printed per model: its elastic coordinates, the
joint-angle error [rad], each output's error as a percentage of the reference's peak, and
what it would cost the env: its fastest mode over elbow angles and the RK8 substeps that sets
a control period (``auto_substeps``, the env's rule).

A variant is ``ELEMENTS:IN,OUT,TORSION/IN,OUT,TORSION[:BASIS]`` (link 1 / link 2; one group
for both links; ``BASIS`` ``coupled``, the default, or ``clamped``), e.g. ``5:2,1,1/3,0,1``
(the env's) or ``8:5,5,3:clamped``, or ``ELEMENTS:full``, the full FE model (``8:full`` is the
reference's: ``--integrator radau`` reproduces it, ``--integrator ros34pw2:128`` times the
implicit fixed step against it in the same run). Usage::

    python benchmarks/basis_tracking.py [--task suppress] [--variant 5:2,1,1/3,0,1 ...]
        [--duration 1.0] [--reference tests/data/full_model_reference.npz]
        [--integrator dop853 | radau | radau@1e-5 | ros34pw2:16 | lawson-rk4:8 | qs:300@1e-7 ...]

``--integrator`` replaces DOP853 by a fixed-step candidate for the env's stepping of a
larger basis, one whose stiff modes (0.7-4 kHz) an explicit step must resolve: ROS34PW2, a
Rosenbrock-W method (linearly implicit, L-stable, order 3 with any Jacobian) with the linear
elastic part as its ``W`` (``integrate.ROS34PW2``, ``simulate(method="ros34pw2")``), or
Lawson's RK4 with that part propagated exactly (a prototype here); ``qs:CUTOFF_HZ[@RTOL]``
makes the coordinates whose link mode lies above the cutoff quasi-static
(:func:`quasi_static_replay`, a prototype). None is the env's path.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
from full_model_reference import ATOL, DATA, ELEMENTS, RTOL, outputs  # noqa: E402

KINDS = ("inplane", "outplane", "torsion")
LABELS = ("tip x", "tip y", "tip z", "inplane 1", "inplane 2", "outplane 1", "outplane 2",
          "twist 1", "twist 2")
#: The env's basis; it with link 2's out-of-plane mode; many clamped modes on the env's mesh
#: (what the basis's truncation costs), and on the reference's (what the mesh costs).
DEFAULT_VARIANTS = ("5:2,1,1/3,0,1", "5:2,1,1/3,1,1", "5:5,5,3:clamped", "8:5,5,3:clamped")


def parse_variant(text: str) -> tuple[int, list[dict[str, int]] | None, str]:
    """``(elements a link, [modes of link 1, modes of link 2], basis)`` of a variant string
    (``(elements, None, "full")`` for ``ELEMENTS:full``, the full FE model)."""
    try:
        elements, links, *rest = text.split(":")
        if links == "full" and not rest:
            return int(elements), None, "full"
        basis = rest[0] if rest else "coupled"
        if len(rest) > 1 or basis not in ("coupled", "clamped"):
            raise ValueError
        groups = [[int(v) for v in group.split(",")] for group in links.split("/")]
        if len(groups) == 1:
            groups *= 2
        if len(groups) != 2 or any(len(g) != 3 or min(g) < 0 for g in groups):
            raise ValueError
        return (int(elements), [dict(zip(KINDS, g, strict=True), axial=0) for g in groups],
                basis)
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected ELEMENTS:IN,OUT,TORSION[/IN,OUT,TORSION][:coupled|clamped] or "
            f"ELEMENTS:full, got {text!r}") from None


def linear_elastic_jacobian(model, x: np.ndarray) -> np.ndarray:
    """``[[0, I], [-M^-1 K, -M^-1 D]]`` with ``M = M(q)`` at ``x``: the stiff linear part of
    the right-hand side (the ``W`` of ``integrate.ROS34PW2`` too)."""
    nq = model.nq
    M = model.mass_matrix(x[:nq])
    W = np.zeros((2 * nq, 2 * nq))
    W[:nq, nq:] = np.eye(nq)
    W[nq:, :nq] = -np.linalg.solve(M, model.K)
    W[nq:, nq:] = -np.linalg.solve(M, model.D)
    return W


def lawson_rk4_period(model, rhs, x: np.ndarray, dt: float, substeps: int) -> np.ndarray:
    """One period of Lawson's integrating-factor RK4 on ``rhs(y)``:
    :func:`linear_elastic_jacobian` at the period's start propagated exactly (``expm``), the
    rest of the right-hand side by RK4 (:func:`lawson_step`)."""
    from flexarm_env.dynamics.integrate import RK4

    h = dt / substeps
    W = linear_elastic_jacobian(model, x)
    for _ in range(substeps):
        x = lawson_step(rhs, W, x, h, RK4)
    return x


def lawson_step(rhs, W: np.ndarray, x: np.ndarray, h: float, tableau) -> np.ndarray:
    """One step ``h`` of Lawson's integrating-factor method on the explicit Runge-Kutta
    `tableau` (:class:`~flexarm_env.dynamics.integrate.Tableau`): ``Y_i = E(c_i) y + h sum_j
    a_ij E(c_i - c_j) N(Y_j)``, ``y_new = E(1) y + h sum_j b_j E(1 - c_j) N(Y_j)``, with
    ``E(t) = expm(t h W)`` and ``N(y) = rhs(y) - W y``."""
    import scipy.linalg

    a, b, c = tableau.a, tableau.b, tableau.c
    cache: dict[float, np.ndarray] = {}

    def E(t):
        key = round(float(t), 14)
        if key not in cache:
            cache[key] = scipy.linalg.expm(key * h * W)
        return cache[key]

    N = []
    for i in range(b.size):
        y = E(c[i]) @ x
        for j in range(i):
            if a[i, j] != 0.0:
                y = y + h * a[i, j] * (E(c[i] - c[j]) @ N[j])
        N.append(rhs(y) - W @ y)
    x_new = E(1.0) @ x
    for j in range(b.size):
        if b[j] != 0.0:
            x_new = x_new + h * b[j] * (E(1.0 - c[j]) @ N[j])
    return x_new


def stiff_coordinates(model, cutoff_hz: float) -> np.ndarray:
    """Indices (into ``q``) of the elastic coordinates whose link mode lies above
    `cutoff_hz` (``model.mode_frequencies_hz``)."""
    index, stiff = 2, []
    for freqs in model.mode_frequencies_hz:
        stiff += [index + j for j, f in enumerate(freqs) if f > cutoff_hz]
        index += len(freqs)
    return np.array(stiff, dtype=int)


def quasi_static_replay(model, x0: np.ndarray, torques: np.ndarray, dt: float,
                        cutoff_hz: float, rtol: float) -> np.ndarray:
    """A prototype: the coordinates of :func:`stiff_coordinates` quasi-static, the rest
    integrated by DOP853 (at `rtol`, atol in the reference's ratio), each torque held a
    period; states ``(len(torques) + 1, nx)`` with the stiff rates 0.

    The stiff coordinates ``q_s`` carry no dynamics of their own: at every right-hand side
    they are solved (Newton, their acceleration Jacobian by finite differences in one batch)
    so that their accelerations vanish with their rates held at 0, i.e. ``M_sd qdd_d = F_s``
    and ``M_dd qdd_d = F_d``: their static response to the stiffness, gravity and the soft
    coordinates' inertial loads (singular perturbation; the stiff modes' own inertia dropped).
    """
    from scipy.integrate import solve_ivp

    from flexarm_env.dynamics import kernel

    nq = model.nq
    stiff = stiff_coordinates(model, cutoff_hz)
    soft = np.setdiff1d(np.arange(nq), stiff)
    params = kernel.params(model)
    q_s = np.array(x0[stiff], dtype=float)
    eps = 1e-7 * max(1e-6, float(np.abs(x0[2:nq]).max()))

    def full_state(y):
        x = np.zeros(2 * nq)
        x[soft], x[nq + soft], x[stiff] = y[:soft.size], y[soft.size:], q_s
        return x

    def accelerations(y, tau):
        nonlocal q_s
        for _ in range(8):
            x = full_state(y)
            X = np.repeat(x[None], 1 + stiff.size, axis=0)
            X[1 + np.arange(stiff.size), stiff] += eps
            A = kernel.rhs_batch(X, np.broadcast_to(tau, (X.shape[0], 2)), params)[:, nq:]
            residual = A[0, stiff]
            jac = ((A[1:, stiff] - residual) / eps).T
            delta = np.linalg.solve(jac, residual)
            q_s = q_s - delta
            if np.abs(delta).max() <= 1e-12 * max(1e-9, float(np.abs(q_s).max())):
                break
        x = full_state(y)
        return kernel.rhs_batch(x[None], np.asarray(tau, dtype=float)[None], params)[0, nq:]

    y = np.concatenate([x0[soft], x0[nq + soft]])
    states = [full_state(y)]
    for tau in torques:
        tau = np.asarray(tau, dtype=float)

        def fun(t, y, tau=tau):
            return np.concatenate([y[soft.size:], accelerations(y, tau)[soft]])

        sol = solve_ivp(fun, (0.0, dt), y, method="DOP853", rtol=rtol,
                        atol=rtol * ATOL / RTOL)
        y = sol.y[:, -1]
        accelerations(y, tau)  # q_s at the period's end
        states.append(full_state(y))
    return np.array(states)


#: The adaptive integrators, at the reference's tolerance or ``NAME@RTOL``'s (atol in the
#: reference's ratio to rtol): ``solve_ivp``'s method names.
ADAPTIVE = {"dop853": "DOP853", "radau": "Radau"}
#: The fixed-step ones (``NAME:SUBSTEPS``): ``simulate``'s ROS34PW2 and this file's prototype.
FIXED_STEP = ("ros34pw2", "lawson-rk4")


def parse_integrator(text: str) -> tuple[str, int, float]:
    """``(name, 0, rtol)`` of an adaptive ``NAME`` or ``NAME@RTOL`` (:data:`ADAPTIVE`), or
    ``(name, substeps, nan)`` of ``NAME:SUBSTEPS`` (:data:`FIXED_STEP`)."""
    def tolerance(text: str) -> float:  # "" -> the reference's; nan where not in (0, 1)
        try:
            rtol = float(text) if text else RTOL
        except ValueError:
            return np.nan
        return rtol if 0.0 < rtol < 1.0 else np.nan

    name, _, count = text.partition(":")
    if name == "qs":  # qs:CUTOFF_HZ[@RTOL], the quasi-static prototype
        cutoff, _, rtol = count.partition("@")
        if cutoff.isdigit() and int(cutoff) > 0 and np.isfinite(tolerance(rtol)):
            return name, int(cutoff), tolerance(rtol)
    adaptive, _, rtol = name.partition("@")
    if adaptive in ADAPTIVE and not count and np.isfinite(tolerance(rtol)):
        return adaptive, 0, tolerance(rtol)
    if name in FIXED_STEP and count.isdigit() and int(count) > 0:
        return name, int(count), np.nan
    raise argparse.ArgumentTypeError(
        f"expected dop853 or radau (@RTOL, 0 < RTOL < 1, optional), one of "
        f"{', '.join(FIXED_STEP)} as NAME:SUBSTEPS, or qs:CUTOFF_HZ[@RTOL], got {text!r}")


def integrator_label(integrator: tuple[str, int, float]) -> str:
    """How a table row names `integrator`: ``radau@1e-09``, ``ros34pw2:128``."""
    name, substeps, rtol = integrator
    if name == "qs":
        return f"qs:{substeps} Hz@{rtol:g}"
    return f"{name}:{substeps}" if substeps else f"{name}@{rtol:g}"


def replay(model, x0: np.ndarray, torques: np.ndarray, dt: float,
           integrator: tuple[str, int, float] = ("dop853", 0, RTOL)) -> np.ndarray:
    """States ``(len(torques) + 1, nx)``, each torque held a period: DOP853 or Radau (Radau
    at the reference's tolerance is the reference's own integration) restarted each period,
    or a fixed-step candidate."""
    from flexarm_env.dynamics.integrate import _single_rhs, simulate

    name, substeps, rtol = integrator
    if name == "qs":
        return quasi_static_replay(model, np.asarray(x0, dtype=float), torques, dt, substeps,
                                   rtol)
    states = [np.asarray(x0, dtype=float)]
    single = _single_rhs(model)
    options = ({"method": ADAPTIVE[name], "rtol": rtol, "atol": rtol * ATOL / RTOL}
               if name in ADAPTIVE else {"method": name, "substeps": substeps})
    for tau in torques:
        if name == "lawson-rk4":
            states.append(lawson_rk4_period(model, lambda y, tau=tau: single(y, tau),
                                            states[-1], dt, substeps))
        else:
            traj = simulate(model, dt, x0=states[-1], torque=lambda t, tau=tau: tau,
                            dt_out=dt, **options)
            states.append(traj.states[-1])
    return np.array(states)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--reference", type=Path, default=DATA,
                        help="the full-model reference .npz (tests/full_model_reference.py)")
    parser.add_argument("--task", action="append", choices=("reach", "suppress"),
                        help="the reference episode (repeatable; default both)")
    parser.add_argument("--variant", action="append", type=parse_variant,
                        help="ELEMENTS:IN,OUT,TORSION[/IN,OUT,TORSION][:BASIS] (repeatable; "
                             "default " + " ".join(DEFAULT_VARIANTS) + ")")
    parser.add_argument("--duration", type=float, default=None,
                        help="replay only the first seconds [s] (default: the whole episode)")
    parser.add_argument("--dt", type=float, default=0.01, help="the control period [s]")
    parser.add_argument("--integrator", type=parse_integrator, action="append",
                        help="dop853 (default) or radau at the reference's tolerance (or "
                             "at RTOL: radau@1e-5), or a "
                             "fixed-step candidate with the stiff linear elastic part implicit "
                             "or exact: ros34pw2:SUBSTEPS, lawson-rk4:SUBSTEPS, or the "
                             "stiff modes above CUTOFF_HZ quasi-static: qs:CUTOFF_HZ[@RTOL] "
                             "(repeatable: rows for each, timed in the same run)")
    args = parser.parse_args(argv)

    from flexarm_env.dynamics.kinematics import transfer_state
    from flexarm_env.dynamics.model import FlexArmModel
    from flexarm_env.envs.physics import (
        QuasiStaticShape,
        auto_substeps,
        max_frequency_over_elbow_angles,
    )
    from flexarm_env.envs.settings import load_env_config

    if not args.reference.is_file():
        parser.error(f"{args.reference} is missing: run python tests/full_model_reference.py")
    with np.load(args.reference) as data:
        reference = {key: data[key] for key in data.files}
    arm = load_env_config("flexarm2bt_v0")[0]
    full = FlexArmModel(arm.with_discretization(modes=None, elements_per_link=ELEMENTS))
    variants = args.variant or [parse_variant(v) for v in DEFAULT_VARIANTS]
    integrators = args.integrator or [("dop853", 0, RTOL)]
    for task in args.task or ("reach", "suppress"):
        torques, expected = reference[f"{task}_torques"], reference[f"{task}_full"]
        if args.duration is not None:
            periods = int(round(args.duration / args.dt))
            torques, expected = torques[:periods], expected[:periods + 1]
        peak = np.abs(expected[:, 2:]).max(axis=0)
        print(f"\n{task}: {len(torques) * args.dt:g} s; reference peaks "
              + ", ".join(f"{k} {p:.3g}" for k, p in zip(LABELS, peak, strict=True)))
        print("| model | coordinates | integrator | joint angles [rad] | "
              + " | ".join(f"{k} [%]" for k in LABELS)
              + " | fastest mode [Hz] | RK8 substeps | wall [s] |")
        print("|---" * (len(LABELS) + 7) + "|")
        for elements, modes, basis in variants:
            model = (full if basis == "full" and elements == ELEMENTS else FlexArmModel(
                arm.with_discretization(modes=modes, elements_per_link=elements,
                                        **({} if basis == "full" else {"basis": basis}))))
            if basis == "full":
                name, speed = f"{elements} el, full", " | |"
            else:
                omega = max_frequency_over_elbow_angles(model, QuasiStaticShape(model))
                name = f"{elements} el, {basis} " + " / ".join(
                    ",".join(str(m[k]) for k in KINDS) for m in modes)
                speed = f" | {omega / (2 * np.pi):.1f} | {auto_substeps(model, args.dt, omega)} |"
            x0 = transfer_state(full, model, reference[f"{task}_start"])
            for integrator in integrators:
                start = time.perf_counter()
                with np.errstate(all="ignore"):
                    got = outputs(model, replay(model, x0, torques, args.dt, integrator))
                wall = time.perf_counter() - start
                angle = np.abs(got[:, :2] - expected[:, :2]).max()
                error = 100 * np.abs(got[:, 2:] - expected[:, 2:]).max(axis=0) / peak
                print(f"| {name} | {model.nq - 2} | {integrator_label(integrator)} | "
                      f"{angle:.2e} | " + " | ".join(f"{e:.2f}" for e in error)
                      + f"{speed} {wall:.1f} |", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
