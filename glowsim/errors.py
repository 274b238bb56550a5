"""User-facing errors.

A `UserError` is a mistake the user can fix (bad path, malformed file, bad option value). The CLI
prints its message as one line and exits non-zero, without a traceback. Messages say what is wrong,
where, and what to do.
"""
from __future__ import annotations


class UserError(Exception):
    """A mistake in the user's input; the message is shown as one line, without traceback."""

    exit_code = 2

    def __init__(self, message: str, hint: str | None = None) -> None:
        self.message = message
        self.hint = hint
        super().__init__(self.one_line())

    def one_line(self) -> str:
        text = self.message.replace("\n", " ").strip()
        if self.hint:
            text += f" ({self.hint.strip()})"
        return text


def warn(message: str) -> None:
    """A one-line warning on stderr."""
    import sys

    print(f"glowsim: warning: {message}", file=sys.stderr)
