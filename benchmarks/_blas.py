"""Shared by the benchmark scripts: pin the BLAS thread count before numpy is imported.

For matrices of a few hundred rows or less, BLAS threads only add overhead, and on a busy
machine oversubscribed threads can make small products tens of times slower; the scripts run
single-threaded by default and ``--threads 0`` keeps the library's own default.
"""

from __future__ import annotations

import argparse
import os
import sys

_VARS = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")


def add_threads_option(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--threads", type=int, default=1,
                        help="BLAS threads (0: the library default)")


def apply_threads(parser: argparse.ArgumentParser, threads: int) -> None:
    """Set the BLAS thread variables (an argparse error if numpy is already imported)."""
    if threads < 0:
        parser.error("--threads must be >= 0")
    if threads > 0:
        if "numpy" in sys.modules:
            parser.error("--threads must be set before numpy is imported")
        for var in _VARS:
            os.environ[var] = str(threads)
