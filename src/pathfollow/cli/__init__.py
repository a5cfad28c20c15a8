"""The `pathfollow` command line (Typer): run, reproduce, sweep, tune, study, scenarios, export-controller, realtime."""

from ._main import app

__all__ = ["app"]
