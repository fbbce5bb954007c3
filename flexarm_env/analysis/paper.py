"""The paper's published numbers, read from the package data file ``flexarm_env/data/paper.json``.

The paper is "Dynamic analysis of two-link flexible manipulator using FEM undergoing
bending-torsional vibrations"; ``docs/paper_reproduction.md`` sets these numbers beside the
model's. Everything here is the paper's own (its tables, its text, its spectra read off the
figures); nothing is computed.
"""

from __future__ import annotations

import json
from importlib import resources
from typing import Any

__all__ = ["FAILURE_TIMES_S", "FFT_PEAKS_HZ", "TABLE4_10FE_HZ", "TABLE4_2FE_HZ",
           "TABLE5_LOWEST_HZ", "TITLE", "load"]


def load() -> dict[str, Any]:
    """The parsed data file."""
    text = resources.files("flexarm_env").joinpath("data", "paper.json").read_text(
        encoding="utf-8")
    return json.loads(text)


_DATA = load()

#: The paper's title.
TITLE: str = _DATA["title"]
#: Table 4: natural frequencies [Hz] of the Table 3 arm with 2 and with 10 elements.
TABLE4_2FE_HZ: tuple[float, ...] = tuple(_DATA["table4_2fe_hz"])
TABLE4_10FE_HZ: tuple[float, ...] = tuple(_DATA["table4_10fe_hz"])
#: Table 5 case: the lowest two natural frequencies [Hz] the paper states.
TABLE5_LOWEST_HZ: tuple[float, ...] = tuple(_DATA["table5_lowest_hz"])
#: Fig. 3-5: the times [s] at which the paper's solver stopped with full coupling.
FAILURE_TIMES_S: tuple[float, ...] = tuple(_DATA["solver_failure_times_s"])
#: Fig. 16-18: the dominant peaks [Hz] of tip B's vibration along X, Y and Z.
FFT_PEAKS_HZ: dict[str, tuple[float, ...]] = {
    axis: tuple(peaks) for axis, peaks in _DATA["fig16_18_peaks_hz"].items()}
