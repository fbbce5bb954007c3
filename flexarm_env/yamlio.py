"""The project's YAML reader: PyYAML's safe loader that reads ``7e10`` as a float (YAML 1.2;
plain YAML 1.1 reads it as a string) and rejects duplicate keys, with one-line errors."""

from __future__ import annotations

import errno
import os
import re
from typing import Any

import yaml

from flexarm_env.validation import ConfigError

__all__ = ["read_yaml"]


class _ConfigLoader(yaml.SafeLoader):
    """SafeLoader reading ``7e10`` and ``7.0e10`` as floats and rejecting duplicate keys."""


_ConfigLoader.yaml_implicit_resolvers = {
    key: list(resolvers) for key, resolvers in yaml.SafeLoader.yaml_implicit_resolvers.items()
}
_ConfigLoader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"^[-+]?(?:[0-9][0-9_]*(?:\.[0-9_]*)?|\.[0-9][0-9_]*)[eE][-+]?[0-9]+$"),
    list("-+0123456789."),
)


def _construct_unique_mapping(loader: yaml.SafeLoader, node: yaml.MappingNode) -> dict:
    loader.flatten_mapping(node)
    mapping: dict[Any, Any] = {}
    for key_node, value_node in node.value:
        key = loader.construct_object(key_node, deep=True)
        try:
            duplicate = key in mapping
        except TypeError:
            raise yaml.constructor.ConstructorError(
                "while constructing a mapping",
                node.start_mark,
                f"found an unhashable key {key!r}",
                key_node.start_mark,
            ) from None
        if duplicate:
            raise yaml.constructor.ConstructorError(
                "while constructing a mapping",
                node.start_mark,
                f"found duplicate key {key!r}",
                key_node.start_mark,
            )
        mapping[key] = loader.construct_object(value_node, deep=True)
    return mapping


_ConfigLoader.add_constructor(
    yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, _construct_unique_mapping
)


def read_yaml(path: str | os.PathLike) -> Any:
    """The YAML document in ``path`` read with the project's loader (a ``SafeLoader`` that
    reads YAML 1.2 floats such as ``7e10`` as numbers and rejects duplicate keys).

    Raises ``FileNotFoundError`` naming the path, or ``ConfigError`` naming the file and
    position for invalid YAML.
    """
    name = os.fspath(path)
    try:
        with open(name, encoding="utf-8") as stream:
            text = stream.read()
    except FileNotFoundError:
        raise FileNotFoundError(errno.ENOENT, "configuration file not found", name) from None
    try:
        return yaml.load(text, Loader=_ConfigLoader)  # a SafeLoader subclass
    except yaml.YAMLError as exc:
        raise ConfigError(f"is not valid YAML: {_yaml_problem(exc)}", "", source=None,
                          subject=name) from None


def _yaml_problem(exc: yaml.YAMLError) -> str:
    """One line of a YAML error: the problem and where (1-based line and column)."""
    problem = getattr(exc, "problem", None)
    mark = getattr(exc, "problem_mark", None)
    if not problem:
        return " ".join(str(exc).split())
    context = getattr(exc, "context", None)
    text = f"{context}, {problem}" if context else problem
    if mark is not None:
        text += f" (line {mark.line + 1}, column {mark.column + 1})"
    return text
