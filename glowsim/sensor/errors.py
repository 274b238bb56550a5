"""The sensor layer's error type: a user mistake (bad option, bad HDR) that a library caller can also
catch as a `ValueError`."""
from __future__ import annotations

from glowsim.errors import UserError


class SensorInputError(UserError, ValueError):
    """A bad camera option, search space or HDR array; the message says what to change."""
