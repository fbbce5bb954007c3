"""Amplitude spectra of sampled signals and peak picking (paper Fig. 16-18).

:func:`amplitude_spectrum` is scaled so that a sinusoid ``a sin(2 pi f t)`` sampled over a whole
number of periods gives a peak of height ``a`` at ``f`` (single-sided spectrum; the DC bin holds
the mean). With a window the coherent gain is divided out, so peak heights stay amplitudes.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

__all__ = ["Peak", "amplitude_spectrum", "find_peaks", "match_peaks"]

DETRENDS = (None, "mean", "linear")
WINDOWS = (None, "hann")


def amplitude_spectrum(signal: np.ndarray, dt: float, *, detrend: str | None = "mean",
                       window: str | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Single-sided amplitude spectrum of a uniformly sampled real signal.

    Parameters
    ----------
    signal : array (N,)
        Samples, spaced ``dt`` apart.
    dt : float
        Sample interval [s].
    detrend : None, "mean" or "linear"
        Remove the mean or a least-squares line first (the slow rigid drift of a signal
        otherwise leaks into every low bin).
    window : None or "hann"
        Taper before the transform; amplitudes are corrected by the window's coherent gain.

    Returns
    -------
    freqs : array (N // 2 + 1,)
        Bin frequencies [Hz], ``k / (N dt)``.
    amplitude : array (N // 2 + 1,)
        Amplitude in the units of ``signal``.
    """
    x = np.asarray(signal, dtype=float)
    if x.ndim != 1 or x.size < 2:
        raise ValueError(f"signal must be 1-D with at least 2 samples, got shape {x.shape}")
    if not (np.isfinite(dt) and dt > 0):
        raise ValueError(f"dt must be a positive number of seconds, got {dt!r}")
    if not np.all(np.isfinite(x)):
        raise ValueError("signal has non-finite samples")
    if detrend not in DETRENDS:
        raise ValueError(f"detrend must be one of {DETRENDS}, got {detrend!r}")
    if window not in WINDOWS:
        raise ValueError(f"window must be one of {WINDOWS}, got {window!r}")
    n = x.size
    if detrend == "mean":
        x = x - x.mean()
    elif detrend == "linear":
        s = np.arange(n, dtype=float)
        x = x - np.polyval(np.polyfit(s, x, 1), s)
    w = np.ones(n) if window is None else np.hanning(n)
    spec = np.abs(np.fft.rfft(x * w)) / w.sum()
    spec[1:] *= 2.0
    if n % 2 == 0:
        spec[-1] /= 2.0  # the Nyquist bin has no mirror image
    return np.fft.rfftfreq(n, dt), spec


@dataclass(frozen=True)
class Peak:
    """A spectral peak: bin frequency [Hz], amplitude, and (after :func:`match_peaks`) the
    nearest modal frequency [Hz] or None."""

    frequency: float
    amplitude: float
    mode_hz: float | None = None

    @property
    def relative_error(self) -> float | None:
        if self.mode_hz is None or self.mode_hz == 0:
            return None
        return (self.frequency - self.mode_hz) / self.mode_hz


def find_peaks(freqs: np.ndarray, amplitude: np.ndarray, count: int = 5,
               min_relative: float = 0.02, fmin: float = 0.0) -> list[Peak]:
    """The ``count`` largest local maxima above ``min_relative`` of the largest one, at
    frequencies above ``fmin``, sorted by frequency. The DC bin is never a peak."""
    f = np.asarray(freqs, dtype=float)
    a = np.asarray(amplitude, dtype=float)
    if f.shape != a.shape or f.ndim != 1:
        raise ValueError("freqs and amplitude must be 1-D arrays of one length")
    if a.size < 3:
        return []
    left = np.r_[-np.inf, a[:-1]]
    right = np.r_[a[1:], -np.inf]
    idx = np.flatnonzero((a > left) & (a >= right) & (f > max(fmin, 0.0)))
    idx = idx[f[idx] > 0]
    if idx.size == 0:
        return []
    top = a[idx].max()
    if top <= 0:
        return []
    idx = idx[a[idx] >= min_relative * top]
    idx = idx[np.argsort(a[idx])[::-1][:count]]
    return [Peak(float(f[i]), float(a[i])) for i in sorted(idx, key=lambda i: f[i])]


def match_peaks(peaks: Sequence[Peak], modal_hz: Sequence[float]) -> list[Peak]:
    """Each peak with the nearest of ``modal_hz`` (positive frequencies only) attached."""
    modes = np.asarray([m for m in modal_hz if m > 0], dtype=float)
    if modes.size == 0:
        return list(peaks)
    out = []
    for p in peaks:
        j = int(np.argmin(np.abs(modes - p.frequency)))
        out.append(Peak(p.frequency, p.amplitude, float(modes[j])))
    return out
