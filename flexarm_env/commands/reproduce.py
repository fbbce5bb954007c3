"""``flexarm reproduce``: regenerate the paper's tables and figures from ``configs/``.

Writes ``report.json`` (the key numbers), ``table4.md``, ``fig16_18_peaks.md`` and one PNG an
item into ``--out``; ``docs/paper_reproduction.md`` discusses them beside the paper's numbers.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path
from typing import Any

from flexarm_env.config import CONFIG_DIR

DESCRIPTION = """\
Regenerate the paper's tables and figures (Table 4, Table 5 / Fig. 19-21, Fig. 3-5, Fig. 7-13
with the paper's decoupled load model beside the coupled one, Fig. 14-15, Fig. 14-18 on
paper_table3_consistent.yaml, Fig. 16-18 on the full FE model) from the configs in configs/,
into DIR: report.json with the key numbers, table4.md, fig16_18_peaks.md and PNG figures.
The full run takes a few minutes (the full-FE spectra most of it). --quick shortens every run
(under a minute; the full-FE runs last the paper's 0.1 s window) for tests; the figures are
then previews.
"""

#: The paper's Table 4 frequencies [Hz] (2 and 10 elements a link) and the times [s] at which
#: its solver stopped (Fig. 3-5), as docs/paper_reproduction.md quotes them.
PAPER_TABLE4_2FE = (1.6, 2.1, 5.7, 7.1, 27.5, 35.3, 56, 71, 1019, 1497, 1646.5, 42294)
PAPER_TABLE4_10FE = (2.05, 2.07, 6.99, 7.00, 19.9, 20.5, 39.6, 42.6, 60.46, 67.3, 98.6, 112.9,
                     132.07, 153.79, 175.52, 184.78, 245.2, 248.3, 302.87, 336.13, 391.53,
                     425.97, 449.47, 462.91, 508.78, 587.4, 592.88, 651.24, 705.69, 779.52)
FAILURE_TIMES_S = (0.018, 0.336, 0.207)

#: Durations [s] and meshes of the runs: full and --quick.
PLAN = {
    False: {"t5": 4.5, "t5_el": 4, "t2": 1.0, "t2_el": 2, "vel": 1.0, "t3_el": 5, "path": 1.0,
            "fft": 1.0},
    True: {"t5": 1.2, "t5_el": 2, "t2": 0.4, "t2_el": 1, "vel": 0.1, "t3_el": 2, "path": 0.15,
           "fft": 0.1},
}


def add_parser(subparsers: Any) -> argparse.ArgumentParser:
    """Add the ``reproduce`` subcommand to the ``flexarm`` parser."""
    parser = subparsers.add_parser(
        "reproduce", help="regenerate the paper's tables and figures",
        description=DESCRIPTION, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--out", metavar="DIR", default="runs/reproduce",
                        help="output directory (default: runs/reproduce)")
    parser.add_argument("--quick", action="store_true", help="short runs (under a minute)")
    parser.add_argument("--force", action="store_true",
                        help="write into an existing non-empty DIR")
    parser.add_argument("--configs", metavar="DIR", default=str(CONFIG_DIR),
                        help="folder with the paper_table*.yaml configs")
    parser.add_argument("--quiet", action="store_true", help="no progress lines")
    parser.set_defaults(func=run)
    return parser


#: Resolution and palette size of the PNGs: a 64-colour palette keeps the committed figures
#: small (a quarter of the RGBA size) without visible loss on line plots.
DPI = 90
PALETTE = 64


def _save(fig, path: Path, files: list[str], dpi: int = DPI) -> None:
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


def _velocity_grid(tb, dcol, label: str):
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


#: The paper's dominant peaks of tip B's vibration (Fig. 16-18, read off its spectra), Hz.
PAPER_FFT_PEAKS = {"X": (40.0, 70.0), "Y": (7.0, 70.0, 300.0), "Z": (35.0, 56.0, 350.0)}

#: Output step of the full-FE runs of Fig. 16-18 [s] (4 kHz: the paper's 1 kHz window is every
#: 4th sample) and the highest frequency the spectra show [Hz].
FFT_DT = 2.5e-4
FFT_FMAX = 1000.0

#: Colours of the modal lines in the spectra, by deformation kind.
KIND_COLOURS = {"inplane": "C3", "outplane": "C2", "torsion": "C4", "axial": "C5"}


def linear_modes(model, state) -> tuple[Any, list[str]]:
    """Natural frequencies [Hz] of ``model`` linearised at ``state`` with the joints free and
    zero torque (the selection of :func:`~flexarm_env.analysis.run.modal_frequencies`), and
    the dominant deformation kind of each mode: the elastic kind (axial, inplane, outplane,
    torsion) holding the largest share of the mode's kinetic energy ``v^H M(q) v``, split by
    coordinate blocks."""
    import numpy as np

    state = np.asarray(state, dtype=float)
    A, _ = model.linearize(state, np.zeros(2))
    lam, vec = np.linalg.eig(A)
    tol = 1e-9 * max(1.0, float(np.abs(lam).max()))
    keep = np.flatnonzero(lam.imag > tol)
    keep = keep[np.argsort(lam.imag[keep])]
    nq = model.nq
    M = model.mass_matrix(state[:nq])
    kinds = np.array(["joint", "joint", *model.mode_kinds[0], *model.mode_kinds[1]])
    V = vec[:nq, keep]
    share = np.real(np.conj(V) * (M @ V))
    names = ("inplane", "outplane", "torsion", "axial")
    per_kind = np.array([share[kinds == k].sum(axis=0) for k in names])
    labels = [names[i] for i in np.argmax(per_kind, axis=0)]
    return lam.imag[keep] / (2.0 * np.pi), labels


def prominent_peaks(f, amp, count: int = 8, prominence: float = 0.5,
                    fmax: float | None = None) -> list[tuple[float, float, float]]:
    """The ``count`` most prominent local maxima of a spectrum on a log scale (prominence in
    decades, so small high-frequency peaks count as much as large low ones), as
    ``(frequency, amplitude, prominence)`` sorted by frequency; DC excluded."""
    import numpy as np
    from scipy.signal import find_peaks

    f = np.asarray(f, dtype=float)
    a = np.asarray(amp, dtype=float)
    top = float(a[1:].max()) if a.size > 1 else 0.0
    if top <= 0.0:
        return []
    la = np.log10(np.maximum(a, 1e-12 * top))
    idx, props = find_peaks(la, prominence=prominence)
    ok = (f[idx] > 0) & (f[idx] <= (np.inf if fmax is None else fmax))
    idx, prom = idx[ok], props["prominences"][ok]
    best = np.argsort(prom)[::-1][:count]
    return sorted((float(f[idx[i]]), float(a[idx[i]]), float(prom[i])) for i in best)


def match_mode(freq: float, modes_hz, kinds, nyquist: float, allowed: tuple[str, ...],
               bin_hz: float = 0.0) -> dict[str, Any] | None:
    """The mode of an ``allowed`` kind nearest ``freq``: a mode below ``nyquist`` when one lies
    within ``bin_hz``, else the nearer of that and the nearest alias (a mode between
    ``nyquist`` and ``2 nyquist`` folds to ``2 nyquist - f`` when sampled at ``2 nyquist``)."""
    direct = alias = None
    for fm, kind in zip(modes_hz, kinds, strict=True):
        if kind not in allowed or fm >= 2.0 * nyquist:
            continue
        image = fm if fm <= nyquist else 2.0 * nyquist - fm
        cand = {"mode_hz": float(fm), "kind": kind, "image_hz": float(image),
                "aliased": bool(fm > nyquist)}
        if cand["aliased"]:
            if alias is None or abs(image - freq) < abs(alias["image_hz"] - freq):
                alias = cand
        elif direct is None or abs(image - freq) < abs(direct["image_hz"] - freq):
            direct = cand
    if direct is not None and (alias is None or abs(direct["image_hz"] - freq) <= bin_hz):
        return direct
    if direct is None:
        return alias
    return min((direct, alias), key=lambda c: abs(c["image_hz"] - freq))


def spectrum_entry(signal, dt: float, modes_hz, kinds, allowed: tuple[str, ...],
                   count: int = 8, fmax: float | None = None,
                   forcing_hz: float | None = None) -> dict[str, Any]:
    """Spectrum summary of one window: samples, bin width, largest amplitude and the
    ``count`` most prominent peaks up to ``fmax``, each matched to a mode
    (:func:`match_mode`). With ``forcing_hz`` (a square wave's fundamental) a peak within one
    bin of an odd harmonic is flagged ``harmonic``, where the bins are at most a quarter of the
    fundamental wide (coarser bins all sit on harmonics)."""
    import numpy as np

    from flexarm_env.analysis.fft import amplitude_spectrum

    x = np.asarray(signal, dtype=float)
    f, a = amplitude_spectrum(x, dt, detrend="linear", window="hann")
    nyquist = 0.5 / dt
    bin_hz = float(1.0 / (x.size * dt))
    peaks = []
    if np.ptp(x) > 0:
        for fr, amp, prom in prominent_peaks(f, a, count=count, fmax=fmax):
            harmonic = None
            if forcing_hz and bin_hz <= 0.25 * forcing_hz:
                k = max(0, round((fr / forcing_hz - 1.0) / 2.0))
                harmonic = bool(abs(fr - (2 * k + 1) * forcing_hz) <= bin_hz)
            peaks.append({"hz": fr, "amplitude_m": amp, "prominence_decades": prom,
                          "mode": match_mode(fr, modes_hz, kinds, nyquist, allowed, bin_hz),
                          "harmonic": harmonic})
    return {"samples": int(x.size), "dt_s": dt, "bin_hz": bin_hz,
            "peak_amplitude_m": float(a[1:].max()), "peaks": peaks}


def paper_peak_matches(entry: dict[str, Any], axis: str) -> list[dict[str, Any]]:
    """For each of the paper's peaks on ``axis``, our nearest prominent peak of ``entry``;
    ``found`` when it lies within 1.5 bins or 10 % of the paper's frequency."""
    out = []
    for fp in PAPER_FFT_PEAKS[axis]:
        peaks = entry["peaks"]
        near = min(peaks, key=lambda p: abs(p["hz"] - fp)) if peaks else None
        found = near is not None and abs(near["hz"] - fp) <= max(1.5 * entry["bin_hz"],
                                                                  0.1 * fp)
        out.append({"paper_hz": fp, "ours": near, "found": bool(found)})
    return out


def mode_drift(model, states, modes_hz, kinds, allowed: tuple[str, ...],
               band: tuple[float, float] = (50.0, 500.0), samples: int = 11
               ) -> list[dict[str, Any]]:
    """How far the modes of ``allowed`` kinds in ``band`` (linearised at the first state) move
    over the run: each one's nearest mode of its kind at ``samples`` states spread over
    ``states``, lowest and highest."""
    import numpy as np

    idx = np.linspace(0, len(states) - 1, samples).round().astype(int)
    later = [linear_modes(model, states[i]) for i in idx]
    out = []
    for f0, k0 in zip(modes_hz, kinds, strict=True):
        if k0 not in allowed or not band[0] <= f0 <= band[1]:
            continue
        seen = []
        for f, k in later:
            same = np.array([fi for fi, ki in zip(f, k, strict=True) if ki == k0])
            if same.size:
                seen.append(float(same[np.argmin(np.abs(same - f0))]))
        out.append({"mode_hz": float(f0), "kind": k0, "min_hz": min(seen), "max_hz": max(seen)})
    return out


def _spectrum_figure(vib, dt: float, windows, modes_hz, kinds, allowed: tuple[str, ...],
                     title: str):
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
        fmax = min(0.5 / h, FFT_FMAX)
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


def _peak_text(peak: dict[str, Any] | None) -> str:
    """``"250 -> 257.0 in"``: a peak [Hz] and its mode [Hz] and kind (alias noted)."""
    if peak is None:
        return "none"
    mode = peak["mode"]
    hz = f"{peak['hz']:.0f}" + ("*" if peak.get("harmonic") else "")
    if mode is None:
        return hz
    alias = f" (alias at {mode['image_hz']:.0f})" if mode["aliased"] else ""
    return f"{hz} -> {mode['mode_hz']:.1f} {SHORT_KIND[mode['kind']]}{alias}"


def _peaks_md(spectra: dict[str, Any]) -> str:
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
        for i, fp in enumerate(PAPER_FFT_PEAKS[axis]):
            cells = []
            for key, w in cols:
                m = spectra[key]["paper_peaks"][w][axis][i]
                text = _peak_text(m["ours"])
                cells.append(text if m["found"] or m["ours"] is None else f"({text})")
            lines.append(f"| {axis} | {fp:g} | " + " | ".join(cells) + " |")
    for key, sp in spectra.items():
        lines += ["", f"## {key}: {sp['label']}", "",
                  f"{sp['duration_s']:g} s, {sp['nq']} coordinates, {sp['method']}, "
                  f"{sp['wall_time_s']:.1f} s wall, energy balance "
                  f"{sp['energy_balance']['relative']:.1e} of the peak energy; excited kinds: "
                  + ", ".join(sp["excited_kinds"]) + ".", "",
                  f"Most prominent peaks (8 at most a window and axis, up to {FFT_FMAX:g} Hz):",
                  ""]
        for w, wlabel in sp["windows"].items():
            for axis in "XYZ":
                peaks = sp["spectra"][w][axis]["peaks"]
                text = "; ".join(_peak_text(p) for p in peaks) or "none (zero signal)"
                lines.append(f"- {wlabel}, {axis}: {text}")
        if sp["drift"]:
            lines += ["", "Drift of the modes over the run (nearest mode of the same kind, "
                      "linearised at 11 states):", ""]
            lines += [f"- {d['mode_hz']:.1f} Hz {SHORT_KIND[d['kind']]}: {d['min_hz']:.1f} "
                      f"to {d['max_hz']:.1f} Hz" for d in sp["drift"]]
    return "\n".join(lines) + "\n"


def _modes_by_kind(cfg, elements: int, count: int = 3) -> dict[str, list[float]]:
    """Lowest ``count`` natural frequencies [Hz] of each kind, joints free (pinned),
    theta2 = 0, no gravity, full FE model of ``elements`` a link."""
    from flexarm_env.fem.modal import arm_modes

    res = arm_modes(cfg, "pinned", 0.0, elements_per_link=elements, count=40)
    out: dict[str, list[float]] = {}
    for f, label in zip(res.frequencies_hz, res.labels, strict=True):
        kind = label.split()[0]
        if kind != "rigid" and len(out.setdefault(kind, [])) < count:
            out[kind].append(float(f))
    return out


def _twist_z(tb, length2: float):
    """Out-of-plane displacement of tip B that link 1's tip twist alone gives:
    ``L2 sin(theta2) phi1`` (link 2 rotated about link 1's axis)."""
    import numpy as np

    return length2 * np.sin(tb["theta2"]) * tb["twist1"]


def _torsion_metrics(sc) -> dict[str, float]:
    """OB, static sag, out-of-plane range of tip B and the part of it link 1's twist makes."""
    import numpy as np

    from flexarm_env.analysis.run import energy_balance

    tb = sc.table
    z = tb["tipB_z"] - tb["tipB_z"][0]
    zt = _twist_z(tb, sc.config.links[1].length)
    zr = float(np.ptp(z))
    out_of_plane = zr > 1e-9  # 1 nm: round-off grows to 1e-11 m in the planar runs
    return {
        "ob_min_m": float(tb["ob_flex"].min()),
        "ob_error_peak_m": float(np.abs(tb["ob_error"]).max()),
        "tip_z0_m": float(tb["tipB_z"][0]),
        "tip_z_range_m": zr,
        "twist1_range_rad": float(np.ptp(tb["twist1"])),
        "twist1_peak_rad": float(np.abs(tb["twist1"]).max()),
        "z_from_twist_range_m": float(np.ptp(zt)),
        # Shares of round-off mean nothing: None when the arm stays in its plane.
        "z_from_twist_share": float(np.ptp(zt) / zr) if out_of_plane else None,
        "z_twist_correlation": (float(np.corrcoef(z, zt)[0, 1])
                                if out_of_plane and np.ptp(zt) > 0 else None),
        "theta2_range_rad": float(np.ptp(tb["theta2"])),
        "theta2_start_end_rad": [float(tb["theta2"][0]), float(tb["theta2"][-1])],
        "theta2_min_max_rad": [float(tb["theta2"].min()), float(tb["theta2"].max())],
        # |twist1| peak in each 0.1 s of the run: how round-off grows in a planar run.
        "twist1_peak_per_0_1s_rad": [
            float(np.abs(tb["twist1"][(tb["t"] > t0 - 1e-9) & (tb["t"] < t0 + 0.1 + 1e-9)]).max())
            for t0 in np.arange(0.0, tb["t"][-1] - 1e-9, 0.1)],
        "energy_balance_relative": energy_balance(tb)["relative"],
        "wall_time_s": sc.trajectory.wall_time,
    }


def _consistent_figure(runs, spectra_z):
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
        c.plot(tb["t"], 1e6 * _twist_z(tb, sc.config.links[1].length), "--", color=colour,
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


def _consistent_path(runs):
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


def table4(configs: Path) -> dict[str, Any]:
    """Table 4: the Table 3 arm, joints locked, theta2 = 0, axial on (docs/table4.md)."""
    from flexarm_env.config import load_config
    from flexarm_env.fem.modal import arm_modes

    cfg = load_config(configs / "paper_table3.yaml")
    out: dict[str, Any] = {"joints": "locked", "theta2": 0.0, "axial": True}
    for n, count in ((1, 12), (5, 31), (20, 31)):
        res = arm_modes(cfg, "locked", 0.0, elements_per_link=n, count=count, axial=True)
        out[f"{n}_per_link"] = {"hz": [float(f) for f in res.frequencies_hz],
                                "labels": list(res.labels)}
    out["paper_2fe"] = list(PAPER_TABLE4_2FE)
    out["paper_10fe"] = list(PAPER_TABLE4_10FE)
    return out


def _table4_md(t4: dict[str, Any]) -> str:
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
        p2 = f"{PAPER_TABLE4_2FE[i]:g}" if i < 12 else ""
        p10 = f"{PAPER_TABLE4_10FE[i]:g}" if i < 30 else ""
        f1, k1 = cell(a)
        f5, k5 = cell(b)
        f20, k20 = cell(c)
        lines.append(f"| {i + 1} | {p2} | {f1} | {k1} | {p10} | {f5} | {k5} | {f20} | {k20} |")
    return "\n".join(lines) + "\n"


def run(args: argparse.Namespace) -> int:  # noqa: C901 - one straight script of items
    import numpy as np

    from flexarm_env.analysis import plots
    from flexarm_env.analysis.fft import amplitude_spectrum, find_peaks
    from flexarm_env.analysis.run import (
        check_out_dir,
        energy_balance,
        modal_frequencies,
        run_scenario,
    )
    from flexarm_env.cli import UsageError
    from flexarm_env.config import load_config
    from flexarm_env.dynamics import kinematics as kin
    from flexarm_env.dynamics.decoupled import DecoupledModel
    from flexarm_env.fem.modal import arm_modes

    try:
        out = check_out_dir(args.out, args.force)
    except FileExistsError as exc:
        raise UsageError(str(exc)) from None
    configs = Path(args.configs)
    if not configs.is_dir():
        raise UsageError(f"--configs {configs} is not a directory")
    cfgs = {k: load_config(configs / f"paper_{k}.yaml") for k in ("table2", "table3", "table5")}
    plan = PLAN[bool(args.quick)]
    out.mkdir(parents=True, exist_ok=True)
    report: dict[str, Any] = {"quick": bool(args.quick), "plan": plan}
    files: list[str] = []
    start = time.perf_counter()

    def say(msg: str) -> None:
        if not args.quiet:
            print(f"[{time.perf_counter() - start:6.1f} s] {msg}", flush=True)

    # ---------------------------------------------------------------- Table 4
    say("Table 4")
    t4 = table4(configs)
    report["table4"] = t4
    (out / "table4.md").write_text(_table4_md(t4))
    files.append("table4.md")

    # ---------------------------------------------------------------- Table 5 / Fig. 19-21
    say("Table 5 / Fig. 19-21")
    c5 = cfgs["table5"]
    locked = arm_modes(c5, "locked", 0.0, count=2)
    sc5 = run_scenario(c5, plan["t5"], elements=plan["t5_el"], modes="reduced")
    tab = sc5.table
    t = tab["t"]
    q5 = sc5.trajectory.states[:, : sc5.model.nq]
    tip_a = kin.link_points(sc5.model, q5, 0, np.array([c5.links[0].length]))[:, 0, :]
    after = t > 1.0 + 1e-9
    vib_y = (tab["tipB_y"] - tab["tipB_rigid_y"])[after]
    f, amp = amplitude_spectrum(vib_y, float(t[1] - t[0]), detrend="linear", window="hann")
    ring = find_peaks(f, amp, count=1)
    modal5 = modal_frequencies(sc5.model, sc5.trajectory.states[np.flatnonzero(after)[0]])
    report["table5"] = {
        "locked_lowest_hz": [float(v) for v in locked.frequencies_hz],
        "paper_hz": [2.0, 12.0], "cantilever_2m_hz": [1.98, 12.4],
        "free_joint_modes_hz": [float(v) for v in modal5[:4]],
        "ringing_after_torque_hz": ring[0].frequency if ring else None,
        "ringing_resolution_hz": float(f[1]) if len(f) > 1 else None,
        "theta_final": [float(tab["theta1"][-1]), float(tab["theta2"][-1])],
        "peak_tipB_minus_rigid_y_m": float(np.abs(tab["tipB_y"] - tab["tipB_rigid_y"]).max()),
        "energy_balance": energy_balance(tab),
        "wall_time_s": sc5.trajectory.wall_time,
    }
    _save(plots.plot_joint_angles(t, tab["theta1"], tab["theta2"],
                                  title="Table 5 (Fig. 19)"), out / "fig19_joint_angles.png",
          files)
    fig = plots.plot_deflections(
        t, {"link 1 tip (A), global Y": tip_a[:, 1] - c5.links[0].length * np.sin(tab["theta1"]),
            "link 2 tip (B), global Y": tab["tipB_y"] - tab["tipB_rigid_y"]},
        title="Table 5 (Fig. 20-21): flexible minus rigid position")
    fig.axes[0].set_title("Table 5 (Fig. 20-21): tip displacement along global Y, "
                          "flexible minus rigid arm")
    _save(fig, out / "fig20_21_tip_y.png", files)

    # ---------------------------------------------------------------- Fig. 3-5
    say("Fig. 3-5 (Table 2, full coupling, gravity)")
    sc2 = run_scenario(cfgs["table2"], plan["t2"], elements=plan["t2_el"], modes="full",
                       method="Radau")
    tab2 = sc2.table
    report["fig3_5"] = {
        "duration_s": plan["t2"], "paper_failure_times_s": list(FAILURE_TIMES_S),
        "completed": bool(np.isclose(tab2["t"][-1], plan["t2"])),
        "energy_balance": energy_balance(tab2), "wall_time_s": sc2.trajectory.wall_time,
        "nfev": sc2.trajectory.nfev,
        "peak_defl_m": [float(np.abs(tab2["defl1_inplane"]).max()),
                        float(np.abs(tab2["defl2_inplane"]).max())],
    }
    fig = plots.plot_deflections(tab2["t"], {"link 1": tab2["defl1_inplane"],
                                             "link 2": tab2["defl2_inplane"]},
                                 title="Table 2, full coupling and gravity (Fig. 3-5)")
    for tf in FAILURE_TIMES_S:
        fig.axes[0].axvline(tf, color="k", ls=":", lw=0.8)
    fig.axes[0].text(FAILURE_TIMES_S[1], fig.axes[0].get_ylim()[1], " paper's runs stop",
                     va="top", fontsize="small")
    _save(fig, out / "fig3_5_deflections.png", files)
    _save(plots.plot_energy(tab2["t"], tab2["energy_kinetic"], tab2["energy_potential"],
                            tab2["work_input"], tab2["work_damping"],
                            title="Table 2 (Fig. 3-5)"), out / "fig3_5_energy.png", files)

    # ---------------------------------------------------------------- Fig. 7-13
    say("Fig. 7-13 (tip velocities, coupled vs decoupled, no gravity)")
    vel: dict[str, Any] = {}
    for key, label, el_n, modes in (("table2", "bending only (Table 2)", plan["t2_el"], "full"),
                                    ("table3", "bending-torsion (Table 3)", plan["t3_el"],
                                     "reduced")):
        cfg = cfgs[key].replace(gravity=(0.0, 0.0, 0.0))
        sc = run_scenario(cfg, plan["vel"], elements=el_n, modes=modes)
        dec = DecoupledModel(sc.config).simulate(plan["vel"])
        dcol = dec.columns()
        tb = sc.table
        if key == "table2":
            names = ["tipB_vy"]
            fig = plots._figure(1, height=2.2)[0]
            ax = fig.axes[0]
            ax.plot(tb["t"], tb["tipB_vy"], label="coupled (this model)")
            ax.plot(dcol["t"], dcol["tipB_vy"], "--", label="decoupled load model (paper)")
            ax.set(xlabel="t [s]", ylabel="tipB_vy [m/s]")
            ax.grid(alpha=0.3)
            ax.legend(fontsize="small")
            ax.set_title(f"tip B velocity, {label}, no gravity (Fig. 7-13)")
        else:
            names = [n for row in VEL_GRID for n in row]
            fig = _velocity_grid(tb, dcol, label)
        fname = "fig7_tip_velocity.png" if key == "table2" else "fig8_13_tip_velocities.png"
        _save(fig, out / fname, files)
        vel[key] = {
            "coupled_peak": {n: float(np.abs(tb[n]).max()) for n in names},
            "decoupled_peak": {n: float(np.abs(dcol[n]).max()) for n in names},
            "coupled_wall_s": sc.trajectory.wall_time, "decoupled_wall_s": dec.wall_time,
        }
    report["fig7_13"] = vel

    # ---------------------------------------------------------------- Fig. 14-15
    say("Fig. 14-15 (OB, 3-D path, reduced model)")
    c3 = cfgs["table3"]
    cases = {
        "bending only (plane element)": c3.with_discretization(element="plane"),
        "bending-torsion, gravity in plane (paper)": c3,
        "bending-torsion, horizontal arm, gravity -Z, from static sag": c3.replace(
            gravity=(0.0, 0.0, -9.81)),
    }
    runs = {}
    for label, cfg in cases.items():
        runs[label] = run_scenario(cfg, plan["path"], elements=plan["t3_el"], modes="reduced",
                                   start="equilibrium" if "-Z" in label else "config")
    fig = plots._figure(2)[0]
    ax0, ax1 = fig.axes
    paths = {}
    ob = {}
    for label, sc in runs.items():
        tb = sc.table
        ax0.plot(tb["t"], tb["ob_flex"], label=label)
        ax1.plot(tb["t"], 1e3 * tb["ob_error"], label=label)
        paths[label] = tb.stack("tipB_x", "tipB_y", "tipB_z")
        ob[label] = {"ob_min_m": float(tb["ob_flex"].min()),
                     "ob_error_peak_m": float(np.abs(tb["ob_error"]).max()),
                     "tip_z_peak_m": float(np.abs(tb["tipB_z"]).max()),
                     "tip_z_range_m": float(np.ptp(tb["tipB_z"])),
                     "twist1_peak_rad": float(np.abs(tb["twist1"]).max()),
                     "twist1_range_rad": float(np.ptp(tb["twist1"])),
                     "energy_balance": energy_balance(tb)}
    first = next(iter(runs.values())).table
    ax0.plot(first["t"], first["ob_rigid"], "k:", label="rigid arm")
    ax0.set(xlabel="t [s]", ylabel="|OB| [m]", title="|OB|, Table 3 arm (Fig. 14)")
    ax1.set(xlabel="t [s]", ylabel="flexible - rigid [mm]", title="|OB| error")
    ax0.legend(fontsize="small")
    for ax in fig.axes:
        ax.grid(alpha=0.3)
    _save(fig, out / "fig14_ob.png", files)
    _save(plots.plot_tip_path(paths, title="Table 3 arm (Fig. 15)"), out / "fig15_tip_path.png",
          files)
    report["fig14_15"] = ob

    # ---------------------------------------------------------------- Fig. 14-18, consistent
    say("Fig. 14-18 on paper_table3_consistent.yaml (reduced model)")
    cc = load_config(configs / "paper_table3_consistent.yaml")
    arms = {"paper": c3, "consistent": cc}
    loads = {"paper's loading": ("config", None),
             "horizontal arm": ("equilibrium", (0.0, 0.0, -9.81))}
    cons_runs: dict[tuple[str, str], Any] = {}
    for load, (start_at, grav) in loads.items():
        for arm, cfg in arms.items():
            if arm == "paper":  # already run above
                key = ("bending-torsion, gravity in plane (paper)" if grav is None else
                       "bending-torsion, horizontal arm, gravity -Z, from static sag")
                cons_runs[arm, load] = runs[key]
                continue
            cfg = cfg if grav is None else cfg.replace(gravity=grav)
            cons_runs[arm, load] = run_scenario(cfg, plan["path"], elements=plan["t3_el"],
                                                modes="reduced", start=start_at)
    # The square-wave torques' fundamental: peaks on its odd harmonics are forced response.
    periods = {tq.period for tq in c3.torques if tq.kind == "square"}
    forcing_hz = 1.0 / periods.pop() if len(periods) == 1 else None
    spectra_z = {}
    for arm in arms:
        sc = cons_runs[arm, "horizontal arm"]
        tb = sc.table
        f_hz, kinds = linear_modes(sc.model, sc.trajectory.states[0])
        dt = float(tb["t"][1] - tb["t"][0])
        spectra_z[arm] = {
            "modes": [{"hz": float(f), "kind": k} for f, k in zip(f_hz, kinds, strict=True)
                      if f <= 0.5 / dt],
            "Z": spectrum_entry(tb["tipB_z"] - tb["tipB_rigid_z"], dt, f_hz, kinds,
                                tuple(KIND_COLOURS), forcing_hz=forcing_hz)}
    report["consistent"] = {
        "modes_pinned": {arm: _modes_by_kind(cfg, plan["t3_el"]) for arm, cfg in arms.items()},
        "runs": {f"{arm}, {load}": _torsion_metrics(sc) for (arm, load), sc in
                 cons_runs.items()},
        "spectra_z_horizontal": spectra_z,
    }
    _save(_consistent_figure(cons_runs, spectra_z), out / "fig14_18_consistent.png", files)
    _save(_consistent_path(cons_runs), out / "fig15_consistent_path.png", files)


    # ---------------------------------------------------------------- Fig. 16-18
    say("Fig. 16-18 (spectra, full FE model, DOP853)")
    step = int(round(1e-3 / FFT_DT))
    fft_cases = {
        "paper": ("bending-torsion, gravity in plane (paper)", c3, "config"),
        "horizontal": ("bending-torsion, horizontal arm, gravity -Z, from static sag",
                       c3.replace(gravity=(0.0, 0.0, -9.81)), "equilibrium"),
    }
    spectra = {}
    for key, (label, cfg, start_at) in fft_cases.items():
        sc = run_scenario(cfg, plan["fft"], modes="full", method="DOP853", dt_out=FFT_DT,
                          start=start_at)
        tb = sc.table
        states = sc.trajectory.states
        modes_hz, kinds = linear_modes(sc.model, states[0])
        planar = bool(np.abs(tb["tipB_z"]).max() < 1e-12 and np.abs(tb["twist1"]).max() < 1e-12)
        allowed = tuple(k for k in (("inplane", "axial") if planar else KIND_COLOURS)
                        if k in kinds)
        vib = tb.stack("tipB_x", "tipB_y", "tipB_z") - tb.stack(
            "tipB_rigid_x", "tipB_rigid_y", "tipB_rigid_z")
        windows = {"paper_100": ("the paper's window, 100 samples at 1 kHz", 100 * step, step),
                   "long": (f"{plan['fft']:g} s at {1e-3 / FFT_DT:g} kHz", len(tb), 1)}
        entry: dict[str, Any] = {
            "label": label, "duration_s": plan["fft"], "dt_out_s": FFT_DT,
            "elements_per_link": sc.model.elements_per_link, "nq": sc.model.nq,
            "method": "DOP853", "planar": planar, "excited_kinds": list(allowed),
            "wall_time_s": sc.trajectory.wall_time, "nfev": sc.trajectory.nfev,
            "energy_balance": energy_balance(tb), "forcing_hz": forcing_hz,
            "theta_range_rad": [[float(tb[n].min()), float(tb[n].max())]
                                for n in ("theta1", "theta2")],
            "modes": [{"hz": float(f), "kind": k}
                      for f, k in zip(modes_hz, kinds, strict=True) if f <= FFT_FMAX],
            "windows": {w: lab for w, (lab, _, _) in windows.items()}, "spectra": {},
            "paper_peaks": {},
        }
        for wname, (_, n, stp) in windows.items():
            seg = vib[:n:stp]
            entry["spectra"][wname] = {
                axis: spectrum_entry(seg[:, i], FFT_DT * stp, modes_hz, kinds, allowed,
                                     fmax=FFT_FMAX, forcing_hz=forcing_hz)
                for i, axis in enumerate("XYZ")}
            entry["paper_peaks"][wname] = {
                axis: paper_peak_matches(entry["spectra"][wname][axis], axis)
                for axis in "XYZ"}
        entry["drift"] = mode_drift(sc.model, states, modes_hz, kinds, allowed)
        spectra[key] = entry
        fig = _spectrum_figure(
            vib, FFT_DT, list(windows.values()), modes_hz, kinds,
            allowed, f"Fig. 16-18, full FE model (Table 3, {sc.model.nq} coordinates): "
                     f"{label}")
        _save(fig, out / f"fig16_18_fft_full_{key}.png", files)
    report["fig16_18"] = spectra
    (out / "fig16_18_peaks.md").write_text(_peaks_md(spectra))
    files.append("fig16_18_peaks.md")
    report["files"] = files
    report["wall_time_s"] = time.perf_counter() - start
    with open(out / "report.json", "w", encoding="utf-8") as stream:
        json.dump(report, stream, indent=1, default=float)
        stream.write("\n")
    say(f"wrote {len(files) + 1} files to {out}")
    return 0
