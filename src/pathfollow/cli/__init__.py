"""The `pathfollow` command line (Typer): run, reproduce, sweep, study, scenarios."""

from ._xla import use_loop_emitters

use_loop_emitters()  # before JAX starts its backend (cli/_xla.py says why)

from ._main import app  # noqa: E402

__all__ = ["app"]
