"""The one base of every error pathfollow raises on bad input, or on a fault of the environment:
`PathfollowError`. A leaf module (no layer, no JAX), so that any layer's error and the command
line share it: the command line prints any of them as its one `error:` line and exits with its
`exit_code` (cli/_main.py, `_internal_failures`), in one place.

`str(err)` is one line: what is wrong, naming the file and the key (or option) where they are
known, and what would be valid. `key` is the scenario key or option it is about (e.g.
"[robot] file", "--grid"), `file` the file; None where the error does not know it (the caller
that does wraps it: an `ExpressionError` becomes a `ScenarioError` naming its key)."""

from __future__ import annotations

#: exit codes (the command line's; pathfollow/_exit.py has them all)
_BAD_INPUT, _ENVIRONMENT = 2, 4


class PathfollowError(Exception):
    """Bad input (`exit_code` 2), or a fault of the environment (4): one line."""

    exit_code: int = _BAD_INPUT
    key: str | None = None
    file: str | None = None


class EnvironmentFault(PathfollowError):
    """Not the input's fault: the environment's (a scheduler that does not answer)."""

    exit_code = _ENVIRONMENT
