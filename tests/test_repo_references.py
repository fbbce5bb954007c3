"""The repository cites what a reader of it can follow: the paper by its title and the docs in
the repository, never notes outside it or tracker issue numbers."""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
FOLDERS = ("flexarm_env", "agents", "tests", "benchmarks", "configs", "docs", ".ci")
SUFFIXES = {".py", ".yaml", ".yml", ".md", ".toml", ""}
#: Built from pieces so that this file does not match itself.
UNFOLLOWABLE = re.compile("|".join([
    r"NOTES" + r"\.md", r"/sha" + r"red/", r"\bpaper" + r"/NOTES", r"\b[Ii]ssues? " + r"#?\d",
]))


def _files():
    yield ROOT / "README.md"
    yield ROOT / "pyproject.toml"
    for folder in FOLDERS:
        for path in sorted((ROOT / folder).rglob("*")):
            if path.is_file() and path.suffix in SUFFIXES and "__pycache__" not in path.parts:
                yield path


def test_no_reference_outside_the_repository():
    found = []
    for path in _files():
        for number, line in enumerate(path.read_text(errors="replace").splitlines(), 1):
            if UNFOLLOWABLE.search(line):
                found.append(f"{path.relative_to(ROOT)}:{number}: {line.strip()}")
    assert not found, "\n".join(found)
