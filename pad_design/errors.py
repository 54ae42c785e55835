"""Exceptions with one-line messages meant for users.

The CLI turns every :class:`PadDesignError` into a single line on stderr and
exit code 2; nothing else is caught, so a real bug still shows its traceback.
"""

from __future__ import annotations

__all__ = ["InfeasibleError", "InputError", "PadDesignError", "ParameterError"]


class PadDesignError(Exception):
    """Base class of the errors caused by what the user asked for."""


class InputError(PadDesignError, ValueError):
    """A value given on the command line or to the API is malformed or out of range."""


class ParameterError(InputError):
    """A parameter set (preset or user TOML) is incomplete, malformed or non-physical."""


class InfeasibleError(PadDesignError):
    """A request is well formed but cannot be met (e.g. a bandwidth too high)."""
