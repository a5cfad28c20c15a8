"""Ctrl-C (SIGINT) and SIGTERM (a batch scheduler's) stop a command cleanly: the handlers raise
`Interrupted`, which unwinds like any exception (staging folders and temporary files go, a
sweep's finished chunks stay) and is turned into one line and exit 130 / 143 (128 + the signal's
number) at the top. Python runs a handler only between bytecodes: a compiled JAX call (a chunk
of a sweep, a run's solve, a compilation) finishes first."""

from __future__ import annotations

import contextlib
import signal
import threading

SIGNALS = (signal.SIGINT, signal.SIGTERM)


class Interrupted(BaseException):
    """A signal stopped the command; `note` says what it leaves behind. A BaseException, like
    KeyboardInterrupt, so that no `except Exception` takes it for a failure."""

    def __init__(self, signum: int, note: str = "nothing written"):
        super().__init__(signum, note)
        self.signum, self.note = signum, note

    @property
    def exit_code(self) -> int:
        return 128 + self.signum


def _raise(signum, frame):
    # once: a second Ctrl-C while unwinding would cut the clean-up short (a staging folder left)
    for s in SIGNALS:
        signal.signal(s, signal.SIG_IGN)
    raise Interrupted(signum)


@contextlib.contextmanager
def interruptible():
    """SIGINT and SIGTERM raise `Interrupted` inside the block, once (further signals are ignored
    while it unwinds); the previous handlers come back after. Only in the main thread (elsewhere
    signals cannot be handled, and nothing changes)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = {s: signal.signal(s, _raise) for s in SIGNALS}
    try:
        yield
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler)
