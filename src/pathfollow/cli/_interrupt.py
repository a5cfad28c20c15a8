"""Ctrl-C (SIGINT) and SIGTERM (a batch scheduler's) stop a command cleanly: the handlers raise
`Interrupted`, which unwinds like any exception (staging folders and temporary files go, a
sweep's finished chunks stay) and is turned into one line and exit 130 / 143 (128 + the signal's
number) at the top. Python runs a handler only between bytecodes: a compiled JAX call (a chunk
of a sweep, a run's solve, a compilation) finishes first; and where the exception would be
swallowed (JAX's garbage-collector callback, a `__del__`) it is raised at the next `check`
instead (between a sweep's chunks, after a run's solve)."""

from __future__ import annotations

import contextlib
import gc
import signal
import threading

SIGNALS = (signal.SIGINT, signal.SIGTERM)
#: what exit 128 + a signal means (Markdown; docs/reference/outcomes.md is generated from this)
SIGNAL_MEANINGS = {
    signal.SIGINT: "interrupted by SIGINT (Ctrl-C), `run` and `sweep`: one `interrupted:` line on stderr; a run writes "
                   "nothing, a sweep keeps its finished chunks and the line gives the command that resumes it; no "
                   "staging folder stays. The signal takes effect when Python regains control: a compiled solve (a "
                   "sweep's chunk) finishes first (and where Python would swallow the exception, inside a "
                   "garbage-collector callback, at the next chunk)",
    signal.SIGTERM: "interrupted by SIGTERM (a batch scheduler's): as SIGINT",
}


class Interrupted(BaseException):
    """A signal stopped the command; `note` says what it leaves behind. A BaseException, like
    KeyboardInterrupt, so that no `except Exception` takes it for a failure."""

    def __init__(self, signum: int, note: str = "nothing written"):
        super().__init__(signum, note)
        self.signum, self.note = signum, note

    @property
    def exit_code(self) -> int:
        return 128 + self.signum


_received: list[int] = []  # the signals that came, in order
_raised: list[int] = []  # the one raised (at most one: a second Ctrl-C while unwinding would cut the clean-up short)


def _swallowed(frame) -> bool:
    """Whether an exception raised in `frame` would be ignored: inside a garbage-collector
    callback (JAX has one) or a `__del__`, Python prints it and carries on."""
    callbacks = {getattr(cb, "__code__", None) for cb in gc.callbacks}
    while frame is not None:
        if frame.f_code.co_name == "__del__" or frame.f_code in callbacks:
            return True
        frame = frame.f_back
    return False


def _handle(signum, frame):
    _received.append(signum)
    if not _raised and not _swallowed(frame):
        _raised.append(signum)
        raise Interrupted(_received[0])


def check() -> None:
    """At a safe point (between chunks, after a solve): raise `Interrupted` if a signal came that
    the handler could not raise where it came, or whose exception was swallowed there."""
    if _received:
        raise Interrupted(_received[0])


@contextlib.contextmanager
def interruptible():
    """SIGINT and SIGTERM raise `Interrupted` inside the block, once (further signals are only
    recorded): where they come or, where it would be swallowed, at the next `check`. The previous
    handlers come back after. Only in the main thread (elsewhere signals cannot be handled, and
    nothing changes)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    _received.clear()
    _raised.clear()
    previous = {s: signal.signal(s, _handle) for s in SIGNALS}
    try:
        yield
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler)
