"""Spectra of a run matched to the model's modes: the linearised modes and their dominant
deformation kind, the prominent peaks of a spectrum, the mode (or alias) behind each peak, and
how far the modes drift over a run. ``flexarm reproduce`` builds its Fig. 16-18 tables on them.
"""

from __future__ import annotations

from typing import Any

__all__ = ["linear_modes", "match_mode", "mode_drift", "paper_peak_matches",
           "prominent_peaks", "spectrum_entry"]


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


def paper_peak_matches(entry: dict[str, Any], paper_hz) -> list[dict[str, Any]]:
    """For each of the paper's peaks ``paper_hz`` [Hz], our nearest prominent peak of
    ``entry``; ``found`` when it lies within 1.5 bins or 10 % of the paper's frequency."""
    out = []
    for fp in paper_hz:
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
