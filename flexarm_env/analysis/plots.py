"""Plots of a run, from plain arrays (so the CLI, the paper reproduction and the docs share them).

Every ``plot_*`` function returns a :class:`matplotlib.figure.Figure` built without pyplot (no
GUI backend, no global state), with a title, axis labels with units and a legend.
:func:`standard_plots` writes the set ``flexarm simulate`` produces from an
:class:`~flexarm_env.analysis.run.OutputTable`.
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from flexarm_env.analysis.fft import amplitude_spectrum

__all__ = [
    "figure",
    "plot_deflections",
    "plot_energy",
    "plot_joint_angles",
    "plot_ob",
    "plot_spectrum",
    "plot_tip_path",
    "plot_tip_velocity",
    "standard_plots",
]

_AXES = ("X", "Y", "Z")


def figure(nrows: int = 1, height: float = 3.2, width: float = 7.5) -> tuple[Figure, list]:
    """A figure of ``nrows`` stacked axes, ``height`` each [in], and the axes."""
    fig = Figure(figsize=(width, height * nrows), layout="constrained")
    axes = [fig.add_subplot(nrows, 1, i + 1) for i in range(nrows)]
    return fig, axes


def _title(text: str, title: str | None) -> str:
    return f"{title}: {text}" if title else text


def plot_joint_angles(t: np.ndarray, theta1: np.ndarray, theta2: np.ndarray,
                      dtheta: tuple[np.ndarray, np.ndarray] | None = None,
                      title: str | None = None, degrees: bool = True) -> Figure:
    """Joint angles (and rates, if given) against time."""
    fig, axes = figure(2 if dtheta is not None else 1)
    k, unit = (180.0 / np.pi, "deg") if degrees else (1.0, "rad")
    ax = axes[0]
    ax.plot(t, k * np.asarray(theta1), label=r"$\theta_1$")
    ax.plot(t, k * np.asarray(theta2), label=r"$\theta_2$")
    ax.set(xlabel="t [s]", ylabel=f"angle [{unit}]", title=_title("joint angles", title))
    ax.legend()
    ax.grid(alpha=0.3)
    if dtheta is not None:
        ax = axes[1]
        ax.plot(t, k * np.asarray(dtheta[0]), label=r"$\dot\theta_1$")
        ax.plot(t, k * np.asarray(dtheta[1]), label=r"$\dot\theta_2$")
        ax.set(xlabel="t [s]", ylabel=f"rate [{unit}/s]", title="joint rates")
        ax.legend()
        ax.grid(alpha=0.3)
    return fig


def plot_deflections(t: np.ndarray, deflections: Mapping[str, np.ndarray],
                     twists: Mapping[str, np.ndarray] | None = None,
                     title: str | None = None) -> Figure:
    """Tip deflections [mm] (label -> array in m) and, if given, tip twists [mrad]."""
    fig, axes = figure(2 if twists else 1)
    ax = axes[0]
    for label, y in deflections.items():
        ax.plot(t, 1e3 * np.asarray(y), label=label)
    ax.set(xlabel="t [s]", ylabel="deflection [mm]",
           title=_title("tip deflections in each link's hub frame", title))
    ax.legend(ncols=2, fontsize="small")
    ax.grid(alpha=0.3)
    if twists:
        ax = axes[1]
        for label, y in twists.items():
            ax.plot(t, 1e3 * np.asarray(y), label=label)
        ax.set(xlabel="t [s]", ylabel="twist [mrad]", title="tip twists")
        ax.legend(fontsize="small")
        ax.grid(alpha=0.3)
    return fig


def plot_tip_velocity(t: np.ndarray, velocity: np.ndarray,
                      angular: np.ndarray | None = None, title: str | None = None) -> Figure:
    """Tip B velocity ``(T, 3)`` [m/s] and, if given, angular velocity ``(T, 3)`` [rad/s]."""
    fig, axes = figure(2 if angular is not None else 1)
    v = np.asarray(velocity)
    for i, a in enumerate(_AXES):
        axes[0].plot(t, v[:, i], label=f"$v_{a}$")
    axes[0].set(xlabel="t [s]", ylabel="velocity [m/s]",
                title=_title("tip B velocity (world axes)", title))
    axes[0].legend()
    axes[0].grid(alpha=0.3)
    if angular is not None:
        w = np.asarray(angular)
        for i, a in enumerate(_AXES):
            axes[1].plot(t, w[:, i], label=rf"$\omega_{a}$")
        axes[1].set(xlabel="t [s]", ylabel="angular velocity [rad/s]",
                    title="angular velocity of link 2's tip section (world axes)")
        axes[1].legend()
        axes[1].grid(alpha=0.3)
    return fig


def plot_ob(t: np.ndarray, ob_flex: np.ndarray, ob_rigid: np.ndarray,
            title: str | None = None) -> Figure:
    """|OB| of the flexible and the rigid arm (paper Fig. 14), and their difference [mm]."""
    fig, axes = figure(2)
    axes[0].plot(t, ob_rigid, "--", label="rigid arm")
    axes[0].plot(t, ob_flex, label="flexible arm")
    axes[0].set(xlabel="t [s]", ylabel="|OB| [m]", title=_title("|OB| (paper eq. 16)", title))
    axes[0].legend()
    axes[0].grid(alpha=0.3)
    axes[1].plot(t, 1e3 * (np.asarray(ob_flex) - np.asarray(ob_rigid)), color="C2")
    axes[1].set(xlabel="t [s]", ylabel="flexible - rigid [mm]", title="|OB| error")
    axes[1].grid(alpha=0.3)
    return fig


def plot_tip_path(paths: Mapping[str, np.ndarray], title: str | None = None) -> Figure:
    """3-D paths of tip B (label -> ``(T, 3)`` in m; paper Fig. 15). Z is drawn in mm, since
    the out-of-plane motion is small."""
    fig = Figure(figsize=(7.0, 6.0), layout="constrained")
    ax = fig.add_subplot(projection="3d")
    for label, p in paths.items():
        p = np.asarray(p)
        ax.plot(p[:, 0], p[:, 1], 1e3 * p[:, 2], label=label)
        ax.scatter(p[:1, 0], p[:1, 1], 1e3 * p[:1, 2], marker="o", s=12)
    ax.set_xlabel("X [m]")
    ax.set_ylabel("Y [m]")
    ax.set_zlabel("Z [mm]")
    ax.ticklabel_format(useOffset=False)
    ax.set_title(_title("3-D path of tip B (o = start)", title))
    ax.legend()
    return fig


def plot_spectrum(signals: Mapping[str, np.ndarray], dt: float,
                  modal_hz: Sequence[float] = (), fmax: float | None = None,
                  title: str | None = None, window: str | None = "hann",
                  modal_label: str = "modal frequencies", unit: str = "mm",
                  scale: float = 1e3) -> Figure:
    """Amplitude spectra (one panel a signal, label -> samples), modal frequencies marked.

    ``fmax`` defaults to 1.3 times the 8th modal frequency (or Nyquist). Amplitudes are shown
    in ``unit`` (``scale`` times the signal's unit; mm for signals in m).
    """
    fig, axes = figure(len(signals), height=2.4)
    nyquist = 0.5 / dt
    modes = np.asarray([f for f in modal_hz if f > 0], dtype=float)
    if fmax is None:
        fmax = nyquist if modes.size == 0 else min(nyquist, 1.3 * modes[min(7, modes.size - 1)])
    for ax, (label, x) in zip(axes, signals.items(), strict=True):
        f, a = amplitude_spectrum(np.asarray(x), dt, detrend="linear", window=window)
        keep = f <= fmax
        ax.plot(f[keep], scale * a[keep], color="C0", label=label)
        for j, fm in enumerate(modes[modes <= fmax]):
            ax.axvline(fm, color="C3", ls="--", lw=0.8, alpha=0.7,
                       label=modal_label if j == 0 else None)
        ax.set(xlabel="frequency [Hz]", ylabel=f"amplitude [{unit}]", xlim=(0, fmax))
        ax.legend(fontsize="small", loc="upper right")
        ax.grid(alpha=0.3)
    n = len(next(iter(signals.values()))) if signals else 0
    axes[0].set_title(_title(f"amplitude spectrum ({n} samples at {1 / dt:g} /s, "
                             f"resolution {1 / (n * dt):.3g} Hz)", title))
    return fig


def plot_energy(t: np.ndarray, kinetic: np.ndarray, potential: np.ndarray,
                work_input: np.ndarray, work_damping: np.ndarray,
                title: str | None = None) -> Figure:
    """Energies and works, and the balance error ``E - E0 - W_in + W_damp``."""
    fig, axes = figure(2)
    total = np.asarray(kinetic) + np.asarray(potential)
    ax = axes[0]
    ax.plot(t, kinetic, label="kinetic T")
    ax.plot(t, np.asarray(potential) - potential[0], label="potential V - V(0)")
    ax.plot(t, work_input, "--", label="work of the torques")
    ax.plot(t, work_damping, ":", label="dissipated by damping")
    ax.set(xlabel="t [s]", ylabel="energy [J]", title=_title("energy", title))
    ax.legend(fontsize="small")
    ax.grid(alpha=0.3)
    err = total - total[0] - np.asarray(work_input) + np.asarray(work_damping)
    axes[1].plot(t, err, color="C3")
    axes[1].set(xlabel="t [s]", ylabel="error [J]",
                title="energy balance error E(t) - E(0) - W_in + W_damp")
    axes[1].grid(alpha=0.3)
    return fig


def standard_plots(table, modal_hz: Sequence[float], out: str | os.PathLike[str],
                   title: str | None = None, dpi: int = 110) -> list[Path]:
    """Write the PNGs of one run (an :class:`~flexarm_env.analysis.run.OutputTable`) into
    ``out`` and return their paths: joint angles, tip deflections and twists, tip B velocity,
    OB, 3-D tip path, spectrum of tip B's vibration (flexible minus rigid tip), energy."""
    out = Path(out)
    t = table["t"]
    tip = table.stack("tipB_x", "tipB_y", "tipB_z")
    rigid = table.stack("tipB_rigid_x", "tipB_rigid_y", "tipB_rigid_z")
    vib = tip - rigid
    dt = float(t[1] - t[0]) if len(t) > 1 else 1.0
    figures = {
        "joint_angles.png": plot_joint_angles(
            t, table["theta1"], table["theta2"], (table["dtheta1"], table["dtheta2"]), title),
        "tip_deflections.png": plot_deflections(
            t,
            {"link 1 in-plane": table["defl1_inplane"], "link 1 out-of-plane":
             table["defl1_outplane"], "link 2 in-plane": table["defl2_inplane"],
             "link 2 out-of-plane": table["defl2_outplane"]},
            {"link 1": table["twist1"], "link 2": table["twist2"]}, title),
        "tip_velocity.png": plot_tip_velocity(
            t, table.stack("tipB_vx", "tipB_vy", "tipB_vz"),
            table.stack("tipB_wx", "tipB_wy", "tipB_wz"), title),
        "ob.png": plot_ob(t, table["ob_flex"], table["ob_rigid"], title),
        "tip_path_3d.png": plot_tip_path({"flexible arm": tip, "rigid arm": rigid}, title),
        "energy.png": plot_energy(t, table["energy_kinetic"], table["energy_potential"],
                                  table["work_input"], table["work_damping"], title),
    }
    if len(t) >= 4:
        figures["tip_vibration_fft.png"] = plot_spectrum(
            {f"tip B {a} vibration (flexible - rigid)": vib[:, i] for i, a in enumerate(_AXES)},
            dt, modal_hz, title=title,
            modal_label="modal frequencies (linearised, joints free)")
    written = []
    for name, fig in figures.items():
        path = out / name
        fig.savefig(path, dpi=dpi)
        written.append(path)
    return written
