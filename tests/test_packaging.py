"""A built wheel carries the shipped configurations (the env's defaults live in configs/), and
the code finds them there."""

from __future__ import annotations

import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_wheel_ships_every_config(tmp_path):
    subprocess.run([sys.executable, "-m", "pip", "wheel", str(ROOT), "--no-deps",
                    "--no-build-isolation", "-q", "-w", str(tmp_path)], check=True)
    (wheel,) = tmp_path.glob("flexarm_env-*.whl")
    with zipfile.ZipFile(wheel) as archive:
        for path in sorted((ROOT / "configs").glob("*.yaml")):
            assert archive.read(f"flexarm_env/configs/{path.name}") == path.read_bytes()
        for path in sorted((ROOT / "flexarm_env" / "data").glob("*.json")):
            assert archive.read(f"flexarm_env/data/{path.name}") == path.read_bytes()


def test_config_dir_is_found_from_a_checkout():
    from flexarm_env.config import CONFIG_DIR

    assert (CONFIG_DIR / "flexarm2bt_v0.yaml").is_file()


def _installed_layout(site: Path) -> None:
    """The package as a wheel installs it: ``flexarm_env/`` with the configs copied to
    ``flexarm_env/configs/`` (what ``setup.py``'s build step does), no repository around it."""
    shutil.copytree(ROOT / "flexarm_env", site / "flexarm_env",
                    ignore=shutil.ignore_patterns("__pycache__", "configs"))
    (site / "flexarm_env" / "configs").mkdir()
    for path in (ROOT / "configs").glob("*.yaml"):
        shutil.copy2(path, site / "flexarm_env" / "configs" / path.name)


def test_commands_find_the_configs_of_an_installed_package(tmp_path):
    """Every config path the commands default to lies in the installed package, not beside it
    (``site-packages/configs`` does not exist), and the paper's numbers load from its data."""
    site = tmp_path / "site"
    _installed_layout(site)
    script = (
        "import sys; sys.path.insert(0, sys.argv[1])\n"
        "import flexarm_env\n"
        "from pathlib import Path\n"
        "from flexarm_env.cli import build_parser\n"
        "from flexarm_env.config import CONFIG_DIR\n"
        "assert Path(flexarm_env.__file__).is_relative_to(sys.argv[1]), flexarm_env.__file__\n"
        "args = build_parser().parse_args(['reproduce'])\n"
        "from flexarm_env.analysis import paper\n"
        "assert paper.FFT_PEAKS_HZ['Z'] and paper.TABLE4_2FE_HZ\n"
        "print(CONFIG_DIR)\n"
        "print(args.configs)\n"
    )
    res = subprocess.run([sys.executable, "-I", "-c", script, str(site)], cwd=tmp_path,
                         capture_output=True, text=True, check=False)
    assert res.returncode == 0, res.stderr
    config_dir, reproduce_dir = (Path(line) for line in res.stdout.split())
    assert config_dir == site / "flexarm_env" / "configs"
    assert reproduce_dir == config_dir
    for name in ("paper_table2", "paper_table3", "paper_table5", "paper_table3_consistent"):
        assert (reproduce_dir / f"{name}.yaml").is_file(), name
