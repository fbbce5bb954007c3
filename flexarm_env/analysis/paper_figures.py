"""The figures and tables of ``flexarm reproduce``: palette PNGs, the Fig. 8-13 velocity grid,
the Fig. 16-18 spectra and peak table, the Fig. 14-18 comparison of the paper's and the
consistent arm, and Table 4 in Markdown, each beside the paper's numbers
(:mod:`flexarm_env.analysis.paper`)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from flexarm_env.analysis import paper

__all__ = ["DPI", "KIND_COLOURS", "PALETTE", "SHORT_KIND", "VEL_GRID", "consistent_figure",
           "consistent_path", "peak_text", "peaks_markdown", "save_png", "spectrum_figure",
           "table4_markdown", "twist_z", "velocity_grid"]


#: Resolution and palette size of the PNGs: a 64-colour palette keeps the committed figures
#: small (a quarter of the RGBA size) without visible loss on line plots.
DPI = 90
PALETTE = 64


def save_png(fig, path: Path, files: list[str], dpi: int = DPI) -> None:
    """Write ``fig`` as a palette PNG (``PALETTE`` colours, no dithering)."""
    import io

    from PIL import Image

    buf = io.BytesIO()
    fig.savefig(buf, dpi=dpi, format="png")
    buf.seek(0)
    with Image.open(buf) as image:
        image.convert("RGB").quantize(colors=PALETTE, method=Image.Quantize.MEDIANCUT,
                                      dither=Image.Dither.NONE).save(path, optimize=True)
    files.append(path.name)


#: Panels of the Fig. 8-13 figure: rows X, Y, Z; columns linear and angular velocity.
VEL_GRID = (("tipB_vx", "tipB_wx"), ("tipB_vy", "tipB_wy"), ("tipB_vz", "tipB_wz"))


def velocity_grid(tb, dcol, label: str):
    """Tip B's linear and angular velocity, coupled against decoupled, in a 3 x 2 grid with
    thin lines (the decoupled traces are dense: thick lines make a large PNG)."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(9.0, 6.0), layout="constrained")
    axes = fig.subplots(3, 2, sharex=True)
    for row, names in zip(axes, VEL_GRID, strict=True):
        for ax, name in zip(row, names, strict=True):
            ax.plot(tb["t"], tb[name], lw=0.7, label="coupled (this model)")
            ax.plot(dcol["t"], dcol[name], lw=0.5, alpha=0.8,
                    label="decoupled load model (paper)")
            unit = "rad/s" if "_w" in name else "m/s"
            ax.set_ylabel(f"{name} [{unit}]", fontsize="small")
            ax.tick_params(labelsize="small")
            ax.grid(alpha=0.3)
    for ax in axes[-1]:
        ax.set_xlabel("t [s]")
    axes[0][0].legend(fontsize="x-small", loc="upper left")
    fig.suptitle(f"tip B velocity, {label}, no gravity (Fig. 7-13)", fontsize="medium")
    return fig


#: Colours of the modal lines in the spectra, by deformation kind.
KIND_COLOURS = {"inplane": "C3", "outplane": "C2", "torsion": "C4", "axial": "C5"}


def spectrum_figure(vib, dt: float, windows, modes_hz, kinds, allowed: tuple[str, ...],
                    title: str, fmax_hz: float):
    """Log-amplitude spectra of tip B's X, Y, Z vibration (rows) for each window (columns:
    ``(label, samples, step)`` takes ``vib[:samples:step]``), the modes of ``allowed``
    kinds marked, coloured by kind."""
    import numpy as np
    from matplotlib.figure import Figure

    from flexarm_env.analysis.fft import amplitude_spectrum

    fig = Figure(figsize=(10.0, 6.5), layout="constrained")
    axes = fig.subplots(3, len(windows), squeeze=False)
    for col, (wlabel, n, step) in enumerate(windows):
        seg = vib[:n:step]
        h = dt * step
        fmax = min(0.5 / h, fmax_hz)
        for row, axis in enumerate("XYZ"):
            ax = axes[row][col]
            x = seg[:, row]
            for fm, kind in zip(modes_hz, kinds, strict=True):
                if fm <= fmax and kind in allowed:
                    ax.axvline(fm, color=KIND_COLOURS[kind], lw=0.6, alpha=0.7)
            if np.ptp(x) > 0:
                f, a = amplitude_spectrum(x, h, detrend="linear", window="hann")
                keep = (f > 0) & (f <= fmax)
                ax.semilogy(f[keep], 1e3 * a[keep], color="C0", lw=0.8)
            else:
                ax.text(0.5, 0.5, f"tip B's {axis} vibration is zero (planar motion)",
                        transform=ax.transAxes, ha="center", va="center")
                ax.set_yticks([])
            ax.set_xlim(0, fmax)
            ax.set_ylabel(f"{axis} [mm]", fontsize="small")
            ax.tick_params(labelsize="small")
            ax.grid(alpha=0.3)
        axes[0][col].set_title(f"{wlabel} ({len(seg)} samples, "
                               f"{1 / (len(seg) * h):.3g} Hz bins)", fontsize="small")
        axes[-1][col].set_xlabel("frequency [Hz]")
    handles = [axes[0][0].plot([], [], color=KIND_COLOURS[k], lw=2.0, label=f"{k} mode")[0]
               for k in KIND_COLOURS if k in allowed and k in kinds]
    axes[0][-1].legend(handles=handles, fontsize="x-small", loc="upper right",
                       title="linearised at t = 0, joints free", title_fontsize="x-small")
    fig.suptitle(title, fontsize="medium")
    return fig


#: Short names of the deformation kinds in the tables.
SHORT_KIND = {"inplane": "in", "outplane": "out", "torsion": "tor", "axial": "ax"}


def peak_text(peak: dict[str, Any] | None) -> str:
    """``"250 -> 257.0 in"``: a peak [Hz] and its mode [Hz] and kind (alias noted)."""
    if peak is None:
        return "none"
    mode = peak["mode"]
    hz = f"{peak['hz']:.0f}" + ("*" if peak.get("harmonic") else "")
    if mode is None:
        return hz
    alias = f" (alias at {mode['image_hz']:.0f})" if mode["aliased"] else ""
    return f"{hz} -> {mode['mode_hz']:.1f} {SHORT_KIND[mode['kind']]}{alias}"


def peaks_markdown(spectra: dict[str, Any], fmax_hz: float) -> str:
    """Markdown of the full-FE spectra: the paper's peaks against our nearest prominent peak
    in each case and window, then every prominent peak with its mode, and the mode drift."""
    cols = [(key, w) for key, sp in spectra.items() for w in sp["windows"]]
    head = " | ".join(f"{key}, {spectra[key]['windows'][w]}" for key, w in cols)
    lines = ["# Fig. 16-18 regenerated: full FE model of the Table 3 arm", "",
             "Our nearest prominent peak [Hz] -> its mode [Hz] and kind; in parentheses when "
             "it is more than 1.5 bins and 10 % away from the paper's peak; * when it lies on "
             "an odd harmonic of the square-wave torques (forced response; flagged only in "
             "windows with bins a quarter of the fundamental or finer).", "",
             f"| axis | paper [Hz] | {head} |", "|:--|---:|" + ":--|" * len(cols)]
    for axis in "XYZ":
        for i, fp in enumerate(paper.FFT_PEAKS_HZ[axis]):
            cells = []
            for key, w in cols:
                m = spectra[key]["paper_peaks"][w][axis][i]
                text = peak_text(m["ours"])
                cells.append(text if m["found"] or m["ours"] is None else f"({text})")
            lines.append(f"| {axis} | {fp:g} | " + " | ".join(cells) + " |")
    for key, sp in spectra.items():
        lines += ["", f"## {key}: {sp['label']}", "",
                  f"{sp['duration_s']:g} s, {sp['nq']} coordinates, {sp['method']}, "
                  f"{sp['wall_time_s']:.1f} s wall, energy balance "
                  f"{sp['energy_balance']['relative']:.1e} of the peak energy; excited kinds: "
                  + ", ".join(sp["excited_kinds"]) + ".", "",
                  f"Most prominent peaks (8 at most a window and axis, up to {fmax_hz:g} Hz):",
                  ""]
        for w, wlabel in sp["windows"].items():
            for axis in "XYZ":
                peaks = sp["spectra"][w][axis]["peaks"]
                text = "; ".join(peak_text(p) for p in peaks) or "none (zero signal)"
                lines.append(f"- {wlabel}, {axis}: {text}")
        if sp["drift"]:
            lines += ["", "Drift of the modes over the run (nearest mode of the same kind, "
                      "linearised at 11 states):", ""]
            lines += [f"- {d['mode_hz']:.1f} Hz {SHORT_KIND[d['kind']]}: {d['min_hz']:.1f} "
                      f"to {d['max_hz']:.1f} Hz" for d in sp["drift"]]
    return "\n".join(lines) + "\n"


def twist_z(tb, length2: float):
    """Out-of-plane displacement of tip B that link 1's tip twist alone gives:
    ``L2 sin(theta2) phi1`` (link 2 rotated about link 1's axis)."""
    import numpy as np

    return length2 * np.sin(tb["theta2"]) * tb["twist1"]


def consistent_figure(runs, spectra_z):
    """Fig. 14-18 on the consistent arm beside the paper's: the |OB| error (flexible - rigid)
    under the paper's loading and for the horizontal arm, tip B's out-of-plane motion
    (with the part link 1's twist makes), link 1's twist and the spectrum of tip B's Z
    vibration (Fig. 16-18) with each model's modes."""
    from matplotlib.figure import Figure

    from flexarm_env.analysis.fft import amplitude_spectrum

    fig = Figure(figsize=(10.0, 8.5), layout="constrained")
    (a, b), (c, d), (e, g) = fig.subplots(3, 2)
    style = {"paper": ("C0", "paper_table3.yaml (EIy = EIz)"),
             "consistent": ("C1", "paper_table3_consistent.yaml")}
    for arm, (colour, label) in style.items():
        tb = runs[arm, "paper's loading"].table
        a.plot(tb["t"], 1e3 * tb["ob_error"], color=colour, lw=0.9, label=label)
        sc = runs[arm, "horizontal arm"]
        tb = sc.table
        b.plot(tb["t"], 1e3 * tb["ob_error"], color=colour, lw=0.9, label=label)
        c.plot(tb["t"], 1e6 * (tb["tipB_z"] - tb["tipB_z"][0]), color=colour, lw=0.9,
               label=f"tip B, {label}")
        c.plot(tb["t"], 1e6 * twist_z(tb, sc.config.links[1].length), "--", color=colour,
               lw=0.8, label="from link 1's twist, L2 sin(theta2) phi1")
        d.plot(tb["t"], 1e3 * tb["twist1"], color=colour, lw=0.9, label=label)
    a.set(ylabel="|OB| flexible - rigid [mm]",
          title="paper's loading (gravity in plane): |OB| error (Fig. 14)")
    b.set(ylabel="|OB| flexible - rigid [mm]", title="horizontal arm: |OB| error")
    c.set(xlabel="t [s]", ylabel="Z - Z(0) [um]",
          title="horizontal arm: tip B out of plane (Fig. 15)")
    d.set(xlabel="t [s]", ylabel="twist [mrad]", title="horizontal arm: link 1 tip twist")
    for ax, arm in ((e, "paper"), (g, "consistent")):
        tb = runs[arm, "horizontal arm"].table
        dt = float(tb["t"][1] - tb["t"][0])
        fmax = 0.5 / dt
        for m in spectra_z[arm]["modes"]:
            ax.axvline(m["hz"], color=KIND_COLOURS[m["kind"]], lw=0.7, alpha=0.7)
        f, amp = amplitude_spectrum(tb["tipB_z"] - tb["tipB_rigid_z"], dt, detrend="linear",
                                    window="hann")
        keep = (f > 0) & (f <= fmax)
        ax.semilogy(f[keep], 1e6 * amp[keep], color=style[arm][0], lw=0.8, label=style[arm][1])
        for k, colour in KIND_COLOURS.items():
            if any(m["kind"] == k for m in spectra_z[arm]["modes"]):
                ax.plot([], [], color=colour, lw=2.0, label=f"{k} mode")
        ax.set(xlabel="frequency [Hz]", ylabel="Z amplitude [um]", xlim=(0, fmax),
               title=f"horizontal arm: tip B's Z spectrum, {1 / (len(tb) * dt):.2g} Hz bins")
    for ax in (a, b, c, d):
        ax.sharex(a)
    for ax in (a, b, c, d, e, g):
        ax.grid(alpha=0.3)
        ax.tick_params(labelsize="small")
        ax.legend(fontsize="x-small")
    fig.suptitle("Table 3 arm, the paper's and the physically consistent configuration "
                 "(reduced model)", fontsize="medium")
    return fig


def consistent_path(runs):
    """3-D path of tip B, horizontal arm, both configurations, Z relative to the start."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(7.0, 5.5), layout="constrained")
    ax = fig.add_subplot(projection="3d")
    for arm, colour in (("paper", "C0"), ("consistent", "C1")):
        tb = runs[arm, "horizontal arm"].table
        z0 = tb["tipB_z"][0]
        ax.plot(tb["tipB_x"], tb["tipB_y"], 1e6 * (tb["tipB_z"] - z0), color=colour, lw=0.8,
                label=f"{arm} config (static sag Z(0) = {1e3 * z0:.3g} mm)")
    ax.set_xlabel("X [m]")
    ax.set_ylabel("Y [m]")
    ax.set_zlabel("Z - Z(0) [um]")
    ax.ticklabel_format(useOffset=False)
    ax.set_title("horizontal arm, gravity -Z: 3-D path of tip B (Fig. 15)", fontsize="medium")
    ax.legend(fontsize="small")
    return fig


def table4_markdown(t4: dict[str, Any]) -> str:
    short = {"inplane bending": "in", "outplane bending": "out", "torsion": "tor",
             "axial": "ax", "rigid": "rigid"}
    lines = ["# Table 4 regenerated (Table 3 arm, joints locked, theta2 = 0, axial DOFs on)", "",
             "See docs/table4.md for why the paper's columns differ.", "",
             "| # | paper 2 FEs | ours 1/link | kind | paper 10 FEs | ours 5/link | kind "
             "| ours 20/link | kind |", "|---:|---:|---:|:--|---:|---:|:--|---:|:--|"]
    a, b, c = t4["1_per_link"], t4["5_per_link"], t4["20_per_link"]
    for i in range(31):
        def cell(col, paper=None, i=i):
            f = f"{col['hz'][i]:.2f}" if i < len(col["hz"]) else ""
            k = short.get(col["labels"][i], "") if i < len(col["labels"]) else ""
            return f, k
        p2 = f"{paper.TABLE4_2FE_HZ[i]:g}" if i < 12 else ""
        p10 = f"{paper.TABLE4_10FE_HZ[i]:g}" if i < 30 else ""
        f1, k1 = cell(a)
        f5, k5 = cell(b)
        f20, k20 = cell(c)
        lines.append(f"| {i + 1} | {p2} | {f1} | {k1} | {p10} | {f5} | {k5} | {f20} | {k20} |")
    return "\n".join(lines) + "\n"
