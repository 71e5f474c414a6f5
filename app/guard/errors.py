"""The guard's exception types (all under :class:`fi_core.FiError`)."""

from __future__ import annotations

from fi_core import FiError


class GuardError(FiError):
    """Base class of the websocket guard's errors."""


class GuardConfigError(GuardError, ValueError):
    """A guard parameter is invalid (an allowed origin that is not ``scheme://host[:port]``, a negative rate)."""


class GuardHookError(GuardError, RuntimeError):
    """The viser internals the guard hooks into are missing: viser was upgraded past the pinned version."""
