"""A built wheel carries the shipped configurations (the env's defaults live in configs/)."""

from __future__ import annotations

import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.slow
def test_wheel_ships_every_config(tmp_path):
    subprocess.run([sys.executable, "-m", "pip", "wheel", str(ROOT), "--no-deps",
                    "--no-build-isolation", "-q", "-w", str(tmp_path)], check=True)
    (wheel,) = tmp_path.glob("flexarm_env-*.whl")
    with zipfile.ZipFile(wheel) as archive:
        for path in sorted((ROOT / "configs").glob("*.yaml")):
            assert archive.read(f"flexarm_env/configs/{path.name}") == path.read_bytes()


def test_config_dir_is_found_from_a_checkout():
    from flexarm_env.config import CONFIG_DIR

    assert (CONFIG_DIR / "flexarm2bt_v0.yaml").is_file()
