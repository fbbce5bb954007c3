"""Run a scenario of an arm config and turn the trajectory into a table of named outputs.

The pieces are separate so that the CLI (``flexarm simulate``), the paper reproduction
(``flexarm reproduce``) and the docs can reuse them:

* :func:`build_model` — the :class:`FlexArmModel` of a config with CLI-style overrides, and the
  resolved config that describes it;
* :func:`output_table` — an :class:`OutputTable` (ordered named columns with units) computed
  from a :class:`~flexarm_env.dynamics.integrate.Trajectory`: joint angles, tip B of the
  flexible and the rigid arm, its linear and angular velocity, OB (paper eq. 16), tip
  deflections and twists in each link's own frame, energies and works;
* :func:`modal_frequencies` — the natural frequencies the spectra are compared with;
* :func:`run_scenario` and :func:`summarize` — one run and its JSON-ready summary;
* :func:`write_outputs` — ``timeseries.csv``, ``summary.json`` and the standard plots.
"""

from __future__ import annotations

import csv
import json
import math
import os
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from flexarm_env.config import ArmConfig, ConfigError, ModalReduction, config_to_dict
from flexarm_env.dynamics import kernel
from flexarm_env.dynamics import kinematics as kin
from flexarm_env.dynamics.integrate import (
    FIXED_STEP_METHODS,
    Trajectory,
    check_linearisable,
    initial_state,
    simulate,
    stable_substeps,
)
from flexarm_env.dynamics.model import FlexArmModel
from flexarm_env.limits import full_model_coordinates, linearisation_bytes, over_limit

__all__ = [
    "COLUMNS",
    "METHODS",
    "MODES",
    "REDUCED",
    "OutputTable",
    "Scenario",
    "build_model",
    "default_method",
    "modal_frequencies",
    "output_table",
    "read_csv",
    "run_scenario",
    "summarize",
    "tip_angular_velocity",
    "tip_velocity",
    "write_outputs",
]

#: Integration methods of :func:`flexarm_env.dynamics.integrate.simulate`.
METHODS = ("RK45", "DOP853", "Radau", "BDF", "LSODA", "rk8", "rk4", "ros34pw2")

#: ``--modes`` choices: the config's discretization.modes, the full FE model, or the fast
#: reduced model :data:`REDUCED`.
MODES = ("config", "full", "reduced")

#: ``--modes reduced``: 2 in-plane, 2 out-of-plane, 1 torsion mode a link. Fewer than the
#: accuracy default ``ModalReduction()`` (5, 5, 1), whose docstring gives the cost of both on
#: Table 5 (this one: 3.6 % and 20 % tip-deflection error, 7 rather than 38 RK8 substeps a
#: 10 ms period; RK4 took 28 and 149); it also fits a 1-element mesh.
REDUCED = ModalReduction(inplane=2, outplane=2, torsion=1, axial=0)

#: Columns of :func:`output_table`: name, unit, description. SI units, angles in rad.
COLUMNS: tuple[tuple[str, str, str], ...] = (
    ("t", "s", "time"),
    ("theta1", "rad", "joint 1 angle"),
    ("theta2", "rad", "joint 2 angle"),
    ("dtheta1", "rad/s", "joint 1 rate"),
    ("dtheta2", "rad/s", "joint 2 rate"),
    ("tau1", "N m", "joint 1 torque"),
    ("tau2", "N m", "joint 2 torque"),
    ("tipB_x", "m", "tip B of the flexible arm, world X"),
    ("tipB_y", "m", "tip B of the flexible arm, world Y"),
    ("tipB_z", "m", "tip B of the flexible arm, world Z"),
    ("tipB_rigid_x", "m", "tip of the rigid arm at the same joint angles, world X"),
    ("tipB_rigid_y", "m", "tip of the rigid arm, world Y"),
    ("tipB_rigid_z", "m", "tip of the rigid arm, world Z"),
    ("tipB_vx", "m/s", "velocity of tip B, world X"),
    ("tipB_vy", "m/s", "velocity of tip B, world Y"),
    ("tipB_vz", "m/s", "velocity of tip B, world Z"),
    ("tipB_wx", "rad/s", "angular velocity of link 2's tip section, world X"),
    ("tipB_wy", "rad/s", "angular velocity of link 2's tip section, world Y"),
    ("tipB_wz", "rad/s", "angular velocity of link 2's tip section, world Z"),
    ("ob_flex", "m", "|OB| of the flexible arm (paper eq. 16)"),
    ("ob_rigid", "m", "|OB| of the rigid arm at the same joint angles"),
    ("ob_error", "m", "ob_flex - ob_rigid"),
    ("defl1_inplane", "m", "link 1 tip deflection in its hub frame, in-plane (local y)"),
    ("defl1_outplane", "m", "link 1 tip deflection in its hub frame, out-of-plane (local z)"),
    ("twist1", "rad", "link 1 tip twist about its axis"),
    ("defl2_inplane", "m", "link 2 tip deflection in its hub frame, in-plane (local y)"),
    ("defl2_outplane", "m", "link 2 tip deflection in its hub frame, out-of-plane (local z)"),
    ("twist2", "rad", "link 2 tip twist about its axis"),
    ("energy_kinetic", "J", "kinetic energy T"),
    ("energy_elastic", "J", "elastic strain energy"),
    ("energy_gravity", "J", "gravitational potential energy"),
    ("energy_potential", "J", "elastic + gravitational energy V"),
    ("energy_total", "J", "T + V"),
    ("work_input", "J", "work done by the joint torques since t = 0"),
    ("work_damping", "J", "energy dissipated by structural damping since t = 0"),
    ("energy_balance_error", "J", "E(t) - E(0) - work_input + work_damping"),
)


@dataclass(frozen=True)
class OutputTable:
    """Ordered named columns of equal length (a minimal data frame), with units.

    ``table["tipB_x"]`` is a column; ``table.names`` the column order; :meth:`to_csv` writes a
    header row and one row a sample.
    """

    columns: Mapping[str, np.ndarray]
    units: Mapping[str, str] = field(default_factory=dict)

    def __post_init__(self) -> None:
        lengths = {len(v) for v in self.columns.values()}
        if len(lengths) > 1:
            raise ValueError(f"columns have different lengths: {sorted(lengths)}")

    def __getitem__(self, name: str) -> np.ndarray:
        return self.columns[name]

    def __contains__(self, name: object) -> bool:
        return name in self.columns

    def __iter__(self) -> Iterator[str]:
        return iter(self.columns)

    def __len__(self) -> int:
        return len(next(iter(self.columns.values()))) if self.columns else 0

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(self.columns)

    def stack(self, *names: str) -> np.ndarray:
        """Columns side by side, ``(T, len(names))``."""
        return np.column_stack([self.columns[n] for n in names])

    def to_csv(self, path: str | os.PathLike[str]) -> None:
        """Write a header row (the column names) and the samples, 15 significant digits."""
        data = np.column_stack([np.asarray(v, dtype=float) for v in self.columns.values()])
        with open(path, "w", newline="", encoding="utf-8") as stream:
            writer = csv.writer(stream)
            writer.writerow(self.names)
            for row in data:
                writer.writerow([f"{v:.15g}" for v in row])


def read_csv(path: str | os.PathLike[str]) -> OutputTable:
    """Read a table written by :meth:`OutputTable.to_csv` (units from :data:`COLUMNS`)."""
    with open(path, newline="", encoding="utf-8") as stream:
        rows = list(csv.reader(stream))
    header, body = rows[0], np.array(rows[1:], dtype=float).reshape(-1, len(rows[0]))
    units = {name: unit for name, unit, _ in COLUMNS}
    return OutputTable({n: body[:, i] for i, n in enumerate(header)},
                       {n: units.get(n, "") for n in header})


# ---------------------------------------------------------------------------------- model
def build_model(cfg: ArmConfig, *, elements: int | None = None, modes: str = "config"
                ) -> tuple[FlexArmModel, ArmConfig]:
    """The model of ``cfg`` with ``elements`` a link and the ``modes`` choice of :data:`MODES`,
    and the resolved config (its discretization is what the model uses).

    Raises :class:`~flexarm_env.config.ConfigError` when the choice is invalid for the mesh
    (e.g. more modes than a 1-element link has) or the mesh too fine for
    :data:`flexarm_env.limits.MAX_ARRAY_BYTES` (every run linearises its model).
    """
    if modes not in MODES:
        raise ValueError(f"modes must be one of {MODES}, got {modes!r}")
    changes: dict[str, Any] = {}
    if elements is not None:
        changes["elements_per_link"] = int(elements)
    if modes == "full":
        changes["modes"] = None
    elif modes == "reduced":
        changes["modes"] = REDUCED
    resolved = cfg.with_discretization(**changes) if changes else cfg
    disc = resolved.discretization
    if disc.modes is None:
        nq = full_model_coordinates(disc.element, disc.elements_per_link, disc.axial)
        too_large = over_limit(linearisation_bytes(nq),
                               f"linearising the {nq}-coordinate full FE model")
        if too_large:
            raise ConfigError(too_large, "elements_per_link", disc.elements_per_link)
    return FlexArmModel(resolved), resolved


#: The most steps a simulated second for which :func:`default_method` takes the compiled
#: fixed-step RK8 on a full FE model (240,000 right-hand sides: 6-22 s of wall time a
#: simulated second at the kernel's 23-90 us for the Table 5 arm at 4-8 elements a link); a
#: stiffer model goes to Radau.
MAX_FIXED_STEP_RATE = 20_000.0


def default_method(model: FlexArmModel, dt_out: float = 1e-3) -> str:
    """``"RK45"`` for a modally reduced model. For the full FE model, ``"rk8"`` (the compiled
    fixed step at :func:`~flexarm_env.dynamics.integrate.stable_substeps`) when the kernel is
    available and the model's fastest eigenvalue allows at most :data:`MAX_FIXED_STEP_RATE`
    steps a second; else ``"Radau"``. On the paper's Table 5 arm (4 elements a link) RK8 is
    1.7 s of wall time a simulated second at 0.005 % of the peak tip deflection, where Radau
    at rtol 1e-6 took 39 s and DOP853 12 s (``benchmarks/dynamics_speed.py``); a Rayleigh- or
    Kelvin-Voigt-damped full model has real eigenvalues in the 1e6-1e8 1/s, which only an
    implicit method steps over."""
    if model.modes is not None:
        return "RK45"
    if not kernel.available():
        return "Radau"
    try:
        steps = stable_substeps(model, dt_out, scheme_name="rk8")
    except ConfigError:
        return "Radau"
    return "rk8" if steps / dt_out <= MAX_FIXED_STEP_RATE else "Radau"


# ---------------------------------------------------------------------------------- outputs
def _pseudo_time_difference(fun, q: np.ndarray, qd: np.ndarray, rel: float = 1e-6):
    """``d/ds fun(q + s qd)`` at ``s = 0`` by central differences, row by row: the time
    derivative of ``fun(q(t))``. The step keeps ``|s qd|_inf = rel``."""
    scale = np.maximum(np.abs(qd).max(axis=1), rel)
    s = rel / scale
    shape = (-1,) + (1,) * (fun(q[:1]).ndim - 1)
    plus = fun(q + s[:, None] * qd)
    minus = fun(q - s[:, None] * qd)
    return (plus - minus) / (2.0 * s.reshape(shape))


def tip_velocity(model: FlexArmModel, states: np.ndarray) -> np.ndarray:
    """Velocity of tip B in world axes ``(T, 3)`` [m/s] for states ``(T, nx)``."""
    q, qd = model.layout.split(np.atleast_2d(states))
    return _pseudo_time_difference(lambda x: kin.tip_position(model, x), q, qd)


def tip_angular_velocity(model: FlexArmModel, states: np.ndarray) -> np.ndarray:
    """Angular velocity of link 2's tip section in world axes ``(T, 3)`` [rad/s].

    The frame rate of link 2 (``dR2/dt R2^T``) plus the elastic tip rotation rate, rotated to
    world axes; the elastic part is to first order in the tip rotation, as in the model's own
    kinematics of the payload.
    """
    q, qd = model.layout.split(np.atleast_2d(states))
    R2 = model.frames(q)[1]
    dR2 = _pseudo_time_difference(lambda x: model.frames(x)[1], q, qd)
    W = dR2 @ R2.transpose(0, 2, 1)
    frame = np.stack([W[:, 2, 1], W[:, 0, 2], W[:, 1, 0]], axis=-1)
    elastic = qd[:, model.layout.link2] @ model.bodies[1].tip_rotation.T
    return frame + np.einsum("Bab,Bb->Ba", R2, elastic)


def output_table(model: FlexArmModel, traj: Trajectory) -> OutputTable:
    """The columns of :data:`COLUMNS` for every sample of ``traj``."""
    states = traj.states
    q, qd = model.layout.split(states)
    tip = kin.tip_position(model, q)
    rigid = kin.rigid_tip_position(model, q[:, :2])
    vel = tip_velocity(model, states)
    omega = tip_angular_velocity(model, states)
    ob_flex, ob_rigid = kin.ob_lengths(model, q)
    d = kin.tip_deflections(model, q)
    e = kernel.energies(model, states)
    total = e.total
    cols: dict[str, np.ndarray] = {
        "t": traj.t,
        "theta1": q[:, 0],
        "theta2": q[:, 1],
        "dtheta1": qd[:, 0],
        "dtheta2": qd[:, 1],
        "tau1": traj.torques[:, 0],
        "tau2": traj.torques[:, 1],
    }
    for i, axis in enumerate("xyz"):
        cols[f"tipB_{axis}"] = tip[:, i]
    for i, axis in enumerate("xyz"):
        cols[f"tipB_rigid_{axis}"] = rigid[:, i]
    for i, axis in enumerate("xyz"):
        cols[f"tipB_v{axis}"] = vel[:, i]
    for i, axis in enumerate("xyz"):
        cols[f"tipB_w{axis}"] = omega[:, i]
    cols.update(ob_flex=ob_flex, ob_rigid=ob_rigid, ob_error=ob_flex - ob_rigid)
    for k in range(2):
        cols[f"defl{k + 1}_inplane"] = d.inplane[k]
        cols[f"defl{k + 1}_outplane"] = d.outplane[k]
        cols[f"twist{k + 1}"] = d.twist[k]
    cols.update(
        energy_kinetic=e.kinetic,
        energy_elastic=e.elastic,
        energy_gravity=e.gravity,
        energy_potential=e.potential,
        energy_total=total,
        work_input=traj.work_input,
        work_damping=traj.work_damping,
        energy_balance_error=total - total[0] - traj.work_input + traj.work_damping,
    )
    units = {name: unit for name, unit, _ in COLUMNS}
    return OutputTable({name: np.asarray(cols[name], dtype=float) for name, _, _ in COLUMNS},
                       units)


# ---------------------------------------------------------------------------------- modes
def modal_frequencies(model: FlexArmModel, state: np.ndarray | None = None,
                      count: int | None = None) -> np.ndarray:
    """Natural (damped) frequencies [Hz] of ``model`` linearised at ``state`` with the joints
    free and zero torque: ``Im(lambda) / 2 pi`` of the positive-imaginary eigenvalues of ``A``,
    ascending. This is the model that was simulated (reduced or full, with gravity), so its
    frequencies are the ones a spectrum of the run shows. The config's initial state by
    default.
    """
    check_linearisable(model)
    x0 = initial_state(model) if state is None else np.asarray(state, dtype=float)
    A, _ = model.linearize(x0, np.zeros(2))
    lam = np.linalg.eigvals(A)
    im = lam.imag
    tol = 1e-9 * max(1.0, float(np.abs(lam).max()))
    f = np.sort(im[im > tol]) / (2.0 * np.pi)
    return f if count is None else f[:count]


# ---------------------------------------------------------------------------------- runs
@dataclass
class Scenario:
    """One run: the resolved config, its model, the trajectory, the output table, the modal
    frequencies (model linearised at the initial state, joints free) and the run settings."""

    config: ArmConfig
    model: FlexArmModel
    trajectory: Trajectory
    table: OutputTable
    modal_hz: np.ndarray
    settings: dict[str, Any]


def run_scenario(cfg: ArmConfig, duration: float, *, elements: int | None = None,
                 modes: str = "config", method: str | None = None, rtol: float = 1e-8,
                 atol: float = 1e-10, dt_out: float = 1e-3, progress: bool = False,
                 model: FlexArmModel | None = None, source: str | None = None,
                 start: str = "config", substeps: int | None = None) -> Scenario:
    """Simulate the config's torque profiles from its initial state for ``duration`` seconds.

    ``method`` defaults to :func:`default_method`; ``substeps`` (a fixed-step method's steps an
    output interval ``dt_out``) to :func:`~flexarm_env.dynamics.integrate.stable_substeps`.
    A prebuilt ``model`` (of ``cfg``) skips
    :func:`build_model`. ``start="equilibrium"`` starts from the static equilibrium under
    gravity at the initial joint angles (joints held) instead of the undeformed arm, so that a
    run shows the motion rather than the arm settling under its own weight.
    """
    if model is None:
        model, cfg = build_model(cfg, elements=elements, modes=modes)
    method = method or default_method(model, dt_out)
    if method not in METHODS:
        raise ValueError(f"method must be one of {METHODS}, got {method!r}")
    if substeps is not None and method not in FIXED_STEP_METHODS:
        raise ValueError(f"substeps are a fixed-step method's "
                         f"({', '.join(FIXED_STEP_METHODS)}), not {method}'s")
    if start not in ("config", "equilibrium"):
        raise ValueError(f"start must be 'config' or 'equilibrium', got {start!r}")
    x0 = initial_state(model)
    if start == "equilibrium":
        x0[: model.nq] = model.static_equilibrium(x0[:2])
    traj = simulate(model, duration, x0=x0, method=method, rtol=rtol, atol=atol,
                    dt_out=dt_out, substeps=substeps, progress=progress)
    table = output_table(model, traj)
    modal = modal_frequencies(model, x0)
    settings = {
        "config": source,
        "name": cfg.name,
        "duration_s": float(duration),
        "method": method,
        "rtol": rtol if method not in FIXED_STEP_METHODS else None,
        "atol": atol if method not in FIXED_STEP_METHODS else None,
        "dt_out_s": dt_out,
        "element": model.element,
        "elements_per_link": model.elements_per_link,
        "axial": model.axial,
        "modes": model.modes,
        "basis": model.basis if model.modes is not None else None,
        "nq": model.nq,
        "start": start,
        "integrator": {k: _plain(v) for k, v in traj.settings.items()},
    }
    return Scenario(cfg, model, traj, table, modal, settings)


def _plain(value: Any) -> Any:
    """JSON-safe scalars (infinities become None)."""
    if isinstance(value, (np.floating, float)):
        v = float(value)
        return v if math.isfinite(v) else None
    if isinstance(value, np.integer):
        return int(value)
    return value


def energy_balance(table: OutputTable) -> dict[str, float | None]:
    """``max |E - E0 - W_in + W_damp|`` [J], the peak energy it is measured against and the
    ratio. Peak energy = max over the run of ``T + V_elastic + |V_grav - V_grav(0)|`` and of
    the works (the energy that moved, independent of the gravity datum)."""
    err = float(np.max(np.abs(table["energy_balance_error"])))
    g = table["energy_gravity"]
    moved = table["energy_kinetic"] + table["energy_elastic"] + np.abs(g - g[0])
    scale = float(max(moved.max(), np.abs(table["work_input"]).max(),
                      np.abs(table["work_damping"]).max()))
    return {"max_abs_J": err, "peak_energy_J": scale,
            "relative": err / scale if scale > 0 else None}


def summarize(sc: Scenario, wall_time: float | None = None) -> dict[str, Any]:
    """JSON-ready summary: settings, resolved config, timing, final state, peaks, energy
    balance and modal frequencies."""
    from flexarm_env.fem.modal import arm_modes

    tab, traj, model = sc.table, sc.trajectory, sc.model
    lay = model.layout
    final = traj.states[-1]
    peaks = {name: float(np.max(np.abs(tab[name])))
             for name in ("defl1_inplane", "defl1_outplane", "twist1", "defl2_inplane",
                          "defl2_outplane", "twist2", "ob_error", "tipB_z")}
    dev = tab.stack("tipB_x", "tipB_y", "tipB_z") - tab.stack(
        "tipB_rigid_x", "tipB_rigid_y", "tipB_rigid_z")
    peaks["tipB_minus_rigid"] = float(np.max(np.linalg.norm(dev, axis=1)))
    fe = arm_modes(sc.config, "pinned", float(sc.config.initial.theta[1]))
    fe_hz = [float(f) for f, lab in zip(fe.frequencies_hz, fe.labels, strict=True)
             if lab != "rigid"][:12]
    return {
        "settings": sc.settings,
        "resolved_config": config_to_dict(sc.config),
        "wall_time_s": float(traj.wall_time if wall_time is None else wall_time),
        "integration_wall_time_s": float(traj.wall_time),
        "nfev": int(traj.nfev),
        "samples": len(tab),
        "final": {
            "t": float(traj.t[-1]),
            "theta": [float(v) for v in final[:2]],
            "dtheta": [float(v) for v in final[lay.nq: lay.nq + 2]],
            "elastic_q": [float(v) for v in final[lay.elastic]],
            "elastic_qd": [float(v) for v in final[lay.nq + 2:]],
            "tipB": [float(tab[f"tipB_{a}"][-1]) for a in "xyz"],
            "ob_flex": float(tab["ob_flex"][-1]),
            "ob_rigid": float(tab["ob_rigid"][-1]),
        },
        "peak_abs": peaks,
        "energy_balance": energy_balance(tab),
        "modal_frequencies": {
            "linearized_joints_free_hz": [float(f) for f in sc.modal_hz[:12]],
            "linearized_note": ("the simulated model linearised at the initial state, joints "
                                "free, zero torque: Im(eig(A)) / 2 pi"),
            "fe_pinned_hz": fe_hz,
            "fe_pinned_note": ("arm_modes(cfg, joints='pinned', theta2 = initial theta2) on the "
                               "full FE mesh, no gravity stiffness"),
        },
    }


# ---------------------------------------------------------------------------------- files
def check_out_dir(out: str | os.PathLike[str], force: bool) -> Path:
    """``out`` as a Path, after checking it may be written: it must be named, must not be a
    file, and an existing non-empty directory needs ``force``. Raises ``FileExistsError`` otherwise;
    creates nothing."""
    if not os.fspath(out):
        raise FileExistsError("--out must name a directory, got ''")
    path = Path(out)
    if path.exists() and not path.is_dir():
        raise FileExistsError(f"--out {path} exists and is not a directory")
    if path.is_dir() and any(path.iterdir()) and not force:
        raise FileExistsError(f"--out {path} exists and is not empty (use --force to overwrite)")
    return path


def write_outputs(sc: Scenario, out: str | os.PathLike[str], *, plots: bool = True,
                  wall_time: float | None = None) -> list[Path]:
    """Write ``timeseries.csv``, ``summary.json`` and (``plots``) the PNGs of
    :func:`flexarm_env.analysis.plots.standard_plots` into ``out``; returns the files."""
    path = Path(out)
    path.mkdir(parents=True, exist_ok=True)
    files = [path / "timeseries.csv", path / "summary.json"]
    sc.table.to_csv(files[0])
    summary = summarize(sc, wall_time)
    if plots:
        from flexarm_env.analysis.plots import standard_plots

        written = standard_plots(sc.table, sc.modal_hz, path, title=sc.config.name)
        summary["plots"] = [p.name for p in written]
        files.extend(written)
    with open(files[1], "w", encoding="utf-8") as stream:
        json.dump(summary, stream, indent=2, default=_plain)
        stream.write("\n")
    return files
