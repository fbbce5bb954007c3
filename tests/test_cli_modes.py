"""``flexarm modes``: table and JSON output, and one-line errors with exit status 2."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from flexarm_env.cli import main

CONFIGS = Path(__file__).resolve().parents[1] / "configs"
TABLE3 = str(CONFIGS / "paper_table3.yaml")
TABLE5 = str(CONFIGS / "paper_table5.yaml")


def _json(capsys, *argv: str) -> dict:
    assert main(["modes", *argv, "--json"]) == 0
    out = capsys.readouterr().out
    assert out.count("\n") == 1  # one JSON object on one line
    return json.loads(out)


def test_json_output(capsys) -> None:
    data = _json(capsys, TABLE5, "--elements", "4", "--count", "3")
    assert data["elements_per_link"] == 4 and data["joints"] == "locked"
    assert data["element"] == "plane" and data["theta2_deg"] == 0.0
    assert data["config"] == TABLE5
    f = data["frequencies_hz"]
    assert len(f) == 3 == len(data["labels"]) and f == sorted(f)
    # The 2 m cantilever of the Table 5 arm: 1.9785 and 12.3988 Hz within 0.1% (4 elements).
    assert f[0] == pytest.approx(1.9785, rel=1e-3) and f[1] == pytest.approx(12.3988, rel=1e-3)
    assert data["labels"][0] == "inplane bending"


def test_json_joints_and_theta2(capsys) -> None:
    data = _json(capsys, TABLE3, "--elements", "2", "--joints", "pinned", "--theta2", "-30")
    assert data["joints"] == "pinned" and data["theta2_deg"] == -30.0
    assert data["labels"][:2] == ["rigid", "rigid"] and data["frequencies_hz"][:2] == [0.0, 0.0]
    assert data["dof"] == 2 * 2 * 5 + 2  # 5 DOF a free node, plus two joint rotations
    free = _json(capsys, TABLE3, "--elements", "2", "--joints", "free")
    assert free["labels"].count("rigid") == 1


def test_table_output(capsys) -> None:
    assert main(["modes", TABLE3, "--elements", "1"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert "space frame" in lines[0] and "10 DOF" in lines[0]
    rows = [line.split(None, 2) for line in lines[2:]]
    assert [int(r[0]) for r in rows] == list(range(1, 11))
    freqs = [float(r[1]) for r in rows]
    assert freqs == sorted(freqs)
    assert {r[2] for r in rows} == {"inplane bending", "outplane bending", "torsion"}


@pytest.mark.parametrize(
    ("argv", "needle"),
    [
        (["--elements", "0"], "--elements"),
        (["--elements", "two"], "--elements"),
        (["--count", "-1"], "--count"),
        (["--joints", "welded"], "--joints"),
        (["--theta2", "north"], "--theta2"),
        (["--theta2", "inf"], "--theta2"),
    ],
)
def test_bad_option_values(capsys, argv: list[str], needle: str) -> None:
    assert main(["modes", TABLE5, *argv]) == 2
    captured = capsys.readouterr()
    assert captured.out == ""
    assert captured.err.count("\n") == 1 and needle in captured.err


def test_invalid_config_prints_config_error(tmp_path, capsys) -> None:
    bad = tmp_path / "bad.yaml"
    text = (CONFIGS / "paper_table5.yaml").read_text().replace("E: 2.0e+11", "E: -2.0e+11", 1)
    bad.write_text(text)
    assert main(["modes", str(bad)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1
    assert "links[0].E" in err and "Traceback" not in err


def test_missing_file_subprocess(tmp_path) -> None:
    proc = subprocess.run(
        [sys.executable, "-m", "flexarm_env.cli", "modes", "missing.yaml"],
        capture_output=True,
        text=True,
        cwd=tmp_path,
        timeout=60,
    )
    assert proc.returncode == 2
    assert proc.stdout == ""
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "missing.yaml" in lines[0]
