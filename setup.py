"""Build hook: ship the top-level ``configs/*.yaml`` inside the package of a built wheel.

The design keeps configurations in the repository's ``configs/`` (one source of truth); a
wheel has no repository, so ``build_py`` copies them to ``flexarm_env/configs/``, where
:data:`flexarm_env.config.CONFIG_DIR` looks first. All metadata lives in ``pyproject.toml``.
"""

import shutil
from pathlib import Path

from setuptools import setup
from setuptools.command.build_py import build_py


class BuildPyWithConfigs(build_py):
    def run(self):
        super().run()
        target = Path(self.build_lib) / "flexarm_env" / "configs"
        target.mkdir(parents=True, exist_ok=True)
        for path in sorted(Path(__file__).resolve().parent.joinpath("configs").glob("*.yaml")):
            shutil.copy2(path, target / path.name)


setup(cmdclass={"build_py": BuildPyWithConfigs})
