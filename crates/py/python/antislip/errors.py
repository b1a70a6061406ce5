"""The exceptions antislip raises: one base class, :class:`AntislipError`.

Every error that comes from antislip's own checks is an ``AntislipError``;
the ones about values you gave are also ``ValueError``, so code written for
the standard exceptions keeps working::

    AntislipError
    ├── ScenarioError   (also ValueError)   a scenario file, string or dict that cannot be used
    ├── ConfigError     (also ValueError)   a configuration that cannot be read (unknown key, wrong type)
    ├── ParameterError  (also ValueError)   a value outside its valid range
    ├── LogError        (also ValueError)   a file that is not a readable antislip log
    └── InternalError   (also RuntimeError) a bug in antislip (a Rust panic, caught)

The exceptions pickle with their attributes, so they come back intact from
a worker process of :func:`antislip.sweep`.
"""

from __future__ import annotations

from typing import Any, Optional

__all__ = [
    "AntislipError",
    "ConfigError",
    "InternalError",
    "LogError",
    "ParameterError",
    "ScenarioError",
]


class AntislipError(Exception):
    """Base class of every exception antislip raises."""

    def __reduce__(self) -> Any:
        # Keyword attributes travel in the state, so unpickling works.
        return (type(self), self.args, self.__dict__)


class ScenarioError(AntislipError, ValueError):
    """A scenario that cannot be used.

    ``str(error)`` is the CLI's message, ``file:line:column: field `path`:
    detail``. The parts are attributes: ``file`` (the file name, or
    ``"<string>"``, ``"<dict>"``), ``line`` and ``column`` (1-based, or
    ``None`` when the problem has no place in a file), ``path`` (the field,
    such as ``"controller.period_s"``; empty for the whole file),
    ``detail`` (what is wrong and what to change) and ``via`` (the change
    that holds the bad value, e.g. ``with_changes({'wheelset.mass_kg': -1})``
    or ``--set wheelset.mass_kg=-1``; ``None`` when the file does).
    """

    def __init__(
        self,
        message: str,
        *,
        file: Optional[str] = None,
        line: Optional[int] = None,
        column: Optional[int] = None,
        path: str = "",
        detail: str = "",
        via: Optional[str] = None,
    ) -> None:
        super().__init__(message)
        self.file = file
        self.line = line
        self.column = column
        self.path = path
        self.detail = detail or message
        self.via = via


class ConfigError(AntislipError, ValueError):
    """A configuration that cannot be read: an unknown key, a value of the
    wrong type. ``path`` names the field (``"rls.forgetting"``)."""

    def __init__(self, message: str, *, path: str = "") -> None:
        super().__init__(message)
        self.path = path


class ParameterError(AntislipError, ValueError):
    """A value outside its valid range.

    ``parameter`` names it (``"c1"``, ``"rls.forgetting"``; ``None`` when a
    relation between several fails), ``value`` is the value given (when one
    value is at fault) and ``range`` the valid range or the relation that
    must hold (``"> 0"``, ``"in (0, 1]"``, ``"0 < a < b"``).
    """

    def __init__(
        self,
        message: str,
        *,
        parameter: Optional[str] = None,
        value: Optional[float] = None,
        range: Optional[str] = None,
    ) -> None:
        super().__init__(message)
        self.parameter = parameter
        self.value = value
        self.range = range


class LogError(AntislipError, ValueError):
    """A file that is not a readable antislip MCAP log."""


class InternalError(AntislipError, RuntimeError):
    """A bug in antislip: a Rust panic, caught before it could crash the
    interpreter. Please report it with the input that caused it."""
