"""The one error type of the physics package's input checks.

Each model raises its own subclass, so callers can tell which model refused, and the
adapters (API, CLI, jobs) can catch :class:`PhysicsInputError` once and report ``field``
and ``reason`` to the user.
"""

from __future__ import annotations


class PhysicsInputError(ValueError):
    """Bad input to a physics model; ``field`` names the offending input and ``reason`` says why."""

    def __init__(self, field: str, reason: str):
        super().__init__(f"{field}: {reason}")
        self.field = field
        self.reason = reason
