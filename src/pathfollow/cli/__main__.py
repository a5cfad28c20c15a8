"""`python -m pathfollow.cli ...` is `pathfollow ...`."""

from ._main import app

app()
