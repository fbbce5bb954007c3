"""The benchmark scripts are commands: each answers ``--help``; the fast ones run whole."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

BENCHMARKS = Path(__file__).resolve().parents[1] / "benchmarks"
SCRIPTS = sorted(p.name for p in BENCHMARKS.glob("*.py") if not p.name.startswith("_"))


def run(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, *args], cwd=BENCHMARKS, capture_output=True,
                          text=True, timeout=300)


@pytest.mark.parametrize("script", SCRIPTS)
def test_every_benchmark_answers_help(script):
    proc = run(script, "--help")
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.startswith("usage:")


def test_family_bound_prints_the_documented_bound_of_the_env_basis_size():
    proc = run("family_bound.py", "--max-coordinates", "8")
    assert proc.returncode == 0, proc.stderr
    row = next(line for line in proc.stdout.splitlines() if line.startswith("8 "))
    assert row.split()[1:4] == ["5", "+", "3"]
    assert "30.7 %" in row and "ruled out" in row and "not ruled out" not in row


def test_family_bound_names_a_missing_config():
    proc = run("family_bound.py", "--config", "no_such.yaml")
    assert proc.returncode == 2
    assert "no config file no_such.yaml" in proc.stderr
