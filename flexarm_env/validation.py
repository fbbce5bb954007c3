"""Type-hint-driven validation of frozen dataclasses, with one-line errors naming the key.

:func:`dataclass_from_mapping` builds a dataclass from raw values (parsed YAML, keyword
arguments), checking each against its field's type hint and the ``gt`` / ``ge`` / ``le``
bounds in the field's metadata; :class:`Validated` makes a dataclass check itself the same
way on construction. Every failure is one :class:`ConfigError` whose message names the key
path and the value, e.g. ``links[1].E must be > 0, got -2e+11``. The arm configuration
(:mod:`flexarm_env.config`), the environment settings and the controllers' settings use it.
"""

from __future__ import annotations

import dataclasses
import math
import numbers
import types
import typing
from collections.abc import Mapping
from dataclasses import field
from functools import cache
from typing import Any, Literal, Union

import numpy as np

__all__ = [
    "ConfigError",
    "Validated",
    "check_bounds",
    "coerce",
    "dataclass_from_mapping",
    "format_key",
    "format_value",
    "non_negative",
    "positive",
    "replace_validated",
]

_NO_VALUE: Any = object()
_MAX_SHOWN = 200


# --------------------------------------------------------------------------------------------
# Errors and value formatting
# --------------------------------------------------------------------------------------------


def format_value(value: Any) -> str:
    """Short text for a value: floats exact and shortest (``-2e+11``), strings quoted."""
    if isinstance(value, (bool, np.bool_)):
        return repr(bool(value))
    if isinstance(value, numbers.Integral):
        return str(int(value))
    if isinstance(value, numbers.Real):
        number = float(value)
        if math.isfinite(number) and number != 0.0 and not 1e-4 <= abs(number) < 1e6:
            return np.format_float_scientific(number, unique=True, trim="-")
        return repr(number)
    if isinstance(value, np.ndarray):
        return format_value(value.tolist())
    if isinstance(value, Mapping):
        items = ", ".join(f"{format_value(k)}: {format_value(v)}" for k, v in value.items())
        return "{" + items + "}"
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(format_value(v) for v in value) + "]"
    return repr(value)


def _show(value: Any) -> str:
    """:func:`format_value` plus the type name for anything that is not a plain number or None."""
    text = format_value(value)
    if len(text) > _MAX_SHOWN:
        text = text[: _MAX_SHOWN - 3] + "..."
    plain_number = isinstance(value, numbers.Real) and not isinstance(value, (bool, np.bool_))
    if value is None or plain_number:
        return text
    return f"{text} ({type(value).__name__})"


def _join(prefix: str, path: str) -> str:
    """Join key paths: ``links[1]`` + ``E`` -> ``links[1].E``; ``a`` + ``[0]`` -> ``a[0]``."""
    if not prefix:
        return path
    if not path:
        return prefix
    if path.startswith("["):
        return prefix + path
    return f"{prefix}.{path}"


class ConfigError(ValueError):
    """An invalid configuration; one message naming the key path and the offending value.

    The message reads ``"[source: ]path problem[, got value]"``, for example
    ``"configs/arm.yaml: links[1].E must be > 0, got -2e+11"``.

    Parameters
    ----------
    problem : str
        What is wrong, phrased to follow the path (``"must be > 0"``). A complete sentence
        works too when `path` is empty.
    path : str, optional
        Key path of the offending entry, e.g. ``"links[1].E"``.
    value : object, optional
        The offending value, appended as ``", got <value>"``.
    source : str, optional
        Where the configuration came from (a file name), prefixed to the message.
    subject : str, optional
        Word used in place of an empty `path` (e.g. a class name for an object-level error).

    Attributes
    ----------
    problem, path, value, source, subject
        As given; ``value`` is absent (an internal sentinel) when none was given.
    """

    def __init__(
        self,
        problem: str,
        path: str = "",
        value: Any = _NO_VALUE,
        source: str | None = None,
        subject: str | None = None,
    ) -> None:
        self.problem = problem
        self.path = path
        self.value = value
        self.source = source
        self.subject = subject
        super().__init__(self._compose())

    def _compose(self) -> str:
        who = self.path or self.subject or ""
        text = f"{who} {self.problem}" if who else self.problem
        if self.value is not _NO_VALUE:
            text += f", got {_show(self.value)}"
        if self.source:
            text = f"{self.source}: {text}"
        return text

    def _copy(self, **changes: Any) -> ConfigError:
        fields_ = {
            "problem": self.problem,
            "path": self.path,
            "value": self.value,
            "source": self.source,
            "subject": self.subject,
        }
        fields_.update(changes)
        return ConfigError(**fields_)

    def with_path(self, path: str) -> ConfigError:
        """Return a copy whose key path is `path` (e.g. the key an alternative spelling of a
        value stands for)."""
        return self._copy(path=path)

    def at(self, prefix: str) -> ConfigError:
        """Return a copy whose path is prefixed by `prefix` (the path of the enclosing object)."""
        if not prefix:
            return self
        return self._copy(path=_join(prefix, self.path))

    def from_source(self, source: str | None) -> ConfigError:
        """Return a copy naming `source` (e.g. the YAML file) at the start of the message."""
        if not source:
            return self
        return self._copy(source=source)


# --------------------------------------------------------------------------------------------
# Generic, type-hint-driven validation
# --------------------------------------------------------------------------------------------


def positive(**kwargs: Any) -> Any:
    """A dataclass field whose value (or each entry, for a tuple) must be > 0."""
    return field(metadata={"gt": 0}, **kwargs)


def non_negative(**kwargs: Any) -> Any:
    """A dataclass field whose value (or each entry, for a tuple) must be >= 0."""
    return field(metadata={"ge": 0}, **kwargs)


@cache
def _type_hints(cls: type) -> dict[str, Any]:
    return typing.get_type_hints(cls)


def _is_sequence(value: Any) -> bool:
    if isinstance(value, np.ndarray):
        return value.ndim == 1
    return isinstance(value, (list, tuple))


def coerce(value: Any, hint: Any, path: str) -> Any:
    """Check `value` against the type `hint` and return it normalised.

    Ints are accepted (and converted) for floats, bools never count as numbers, floats must be
    finite, sequences become tuples, mappings become the hinted dataclass. Raises
    :class:`ConfigError` with `path`; raises TypeError for a hint it does not support.
    """
    if hint is Any:
        return value
    origin = typing.get_origin(hint)
    if origin is Literal:
        choices = typing.get_args(hint)
        if isinstance(value, str) and value in choices:
            return value
        return _fail(f"must be one of {', '.join(repr(c) for c in choices)}", path, value)
    if origin in (Union, types.UnionType):
        args = typing.get_args(hint)
        others = [a for a in args if a is not type(None)]
        if value is None and len(others) < len(args):
            return None
        if len(others) == 1:
            return coerce(value, others[0], path)
        tuples = [a for a in others if typing.get_origin(a) is tuple]
        if len(others) == 2 and len(tuples) == 1:
            # ``X | tuple[...]``: a list is the tuple, anything else the other type.
            other = next(a for a in others if a is not tuples[0])
            return coerce(value, tuples[0] if _is_sequence(value) else other, path)
        raise TypeError(f"unsupported type hint {hint!r} for {path!r}")
    if origin is tuple:
        return _coerce_tuple(value, typing.get_args(hint), path)
    if hint is float:
        if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Real):
            return _fail("must be a number", path, value)
        number = float(value)
        if not math.isfinite(number):
            return _fail("must be finite", path, value)
        return number
    if hint is int:
        if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Integral):
            return _fail("must be an integer", path, value)
        return int(value)
    if hint is bool:
        if not isinstance(value, (bool, np.bool_)):
            return _fail("must be true or false", path, value)
        return bool(value)
    if hint is str:
        if not isinstance(value, str):
            return _fail("must be a string", path, value)
        return value
    if isinstance(hint, type) and dataclasses.is_dataclass(hint):
        if isinstance(value, hint):
            return value
        return dataclass_from_mapping(hint, value, path)
    raise TypeError(f"unsupported type hint {hint!r} for {path!r}")


def _coerce_tuple(value: Any, args: tuple[Any, ...], path: str) -> tuple[Any, ...]:
    variable = len(args) == 2 and args[1] is Ellipsis
    if not _is_sequence(value):
        kind = "a list" if variable else f"a list of exactly {len(args)} entries"
        return _fail(f"must be {kind}", path, value)
    items = list(value)
    if not variable and len(items) != len(args):
        return _fail(
            f"must be a list of exactly {len(args)} entries (found {len(items)})", path, value
        )
    hints = [args[0]] * len(items) if variable else list(args)
    return tuple(
        coerce(v, h, f"{path}[{i}]") for i, (v, h) in enumerate(zip(items, hints, strict=True))
    )


def _fail(problem: str, path: str, value: Any) -> Any:
    raise ConfigError(problem, path, value)


def check_bounds(value: Any, metadata: Mapping[str, Any], path: str) -> None:
    """Apply the ``gt`` / ``ge`` / ``le`` bounds of a field's metadata (entrywise for
    tuples)."""
    if value is None or not ("gt" in metadata or "ge" in metadata or "le" in metadata):
        return
    if isinstance(value, tuple):
        for i, item in enumerate(value):
            check_bounds(item, metadata, f"{path}[{i}]")
        return
    if "gt" in metadata and not value > metadata["gt"]:
        raise ConfigError(f"must be > {format_value(metadata['gt'])}", path, value)
    if "ge" in metadata and not value >= metadata["ge"]:
        raise ConfigError(f"must be >= {format_value(metadata['ge'])}", path, value)
    if "le" in metadata and not value <= metadata["le"]:
        raise ConfigError(f"must be <= {format_value(metadata['le'])}", path, value)


def _validate_fields(obj: Any) -> None:
    """Coerce and bound-check every field of the dataclass instance `obj` in place."""
    hints = _type_hints(type(obj))
    for f in dataclasses.fields(obj):
        value = coerce(getattr(obj, f.name), hints[f.name], f.name)
        check_bounds(value, f.metadata, f.name)
        object.__setattr__(obj, f.name, value)


class Validated:
    """Mixin for the config dataclasses: normalise, type-check and bound-check on construction.

    Subclasses may override ``_normalize`` (runs before the type checks) and ``_check``
    (cross-field rules, runs after); both raise :class:`ConfigError` with paths relative to the
    object.
    """

    def __post_init__(self) -> None:
        self._normalize()
        _validate_fields(self)
        self._check()

    def _normalize(self) -> None:
        pass

    def _check(self) -> None:
        pass


def _allowed_keys(cls: type) -> list[str]:
    return [f.name for f in dataclasses.fields(cls) if f.init]


def dataclass_from_mapping(cls: type, data: Mapping[str, Any], path: str = "") -> Any:
    """Build the dataclass `cls` from a mapping, validating it against the type hints.

    Keys must be field names; fields without a default are required. Each value is checked
    against its field's type hint: ``float`` (ints accepted, bools and strings rejected, finite
    only), ``int``, ``bool``, ``str``, ``Literal[...]``, ``X | None``, ``X | tuple[...]``
    (a list is the tuple), ``tuple[X, Y]`` (exact length) and ``tuple[X, ...]`` (from a
    list), ``Any``, and nested dataclasses (from nested mappings). Field metadata
    ``{"gt": a}`` / ``{"ge": a}`` bounds a number (each entry of a tuple). The dataclass's own
    ``__post_init__`` then runs; a ValueError it raises is reported as a ConfigError at `path`.

    Parameters
    ----------
    cls : type
        A dataclass type. A class may take over its own parsing with a classmethod
        ``_config_from_mapping(data)`` (as :class:`Section` does for ``b, h``).
    data : Mapping
        Raw values, e.g. parsed YAML.
    path : str
        Key path of `data` in the whole document (``"links[1]"``); prefixed to error paths.

    Returns
    -------
    object
        The validated `cls` instance.

    Raises
    ------
    ConfigError
        For an unknown or missing key, a wrong type, a non-finite number or a violated bound;
        the message names the full key path and the value.
    """
    if not (isinstance(cls, type) and dataclasses.is_dataclass(cls)):
        raise TypeError(f"{cls!r} is not a dataclass type")
    try:
        custom = getattr(cls, "_config_from_mapping", None)
        if custom is not None:
            return custom(data)
        return _generic_from_mapping(cls, data)
    except ConfigError as exc:
        if path:
            raise exc.at(path) from None
        if not exc.path and not exc.subject:
            raise exc._copy(subject=cls.__name__) from None
        raise


def _generic_from_mapping(cls: type, data: Any) -> Any:
    if not isinstance(data, Mapping):
        raise ConfigError("must be a mapping", "", data)
    allowed = _allowed_keys(cls)
    for key in data:
        if not isinstance(key, str) or key not in allowed:
            raise ConfigError(
                f"is not a valid key; allowed keys: {', '.join(allowed)}", format_key(key)
            )
    hints = _type_hints(cls)
    kwargs: dict[str, Any] = {}
    for f in dataclasses.fields(cls):
        if not f.init:
            continue
        if f.name not in data:
            if f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING:
                raise ConfigError("is required (missing)", f.name)
            continue
        if issubclass(cls, Validated):
            kwargs[f.name] = data[f.name]  # the class validates itself in __post_init__
        else:
            value = coerce(data[f.name], hints[f.name], f.name)
            check_bounds(value, f.metadata, f.name)
            kwargs[f.name] = value
    try:
        return cls(**kwargs)
    except ConfigError:
        raise
    except ValueError as exc:
        raise ConfigError(f"is invalid: {exc}", "") from exc


def format_key(key: Any) -> str:
    return key if isinstance(key, str) else format_value(key)


def replace_validated(obj: Any, changes: Mapping[str, Any], path: str) -> Any:
    allowed = _allowed_keys(type(obj))
    for key in changes:
        if key not in allowed:
            raise ConfigError(
                f"is not a valid key; allowed keys: {', '.join(allowed)}", _join(path, key)
            )
    try:
        return dataclasses.replace(obj, **changes)
    except ConfigError as exc:
        raise exc.at(path) from None
