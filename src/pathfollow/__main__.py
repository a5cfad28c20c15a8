"""`python -m pathfollow ...` is `pathfollow ...`."""

from .cli._main import app

app(prog_name="pathfollow")
