"""Option errors of the command line (`--samples many`, `--iterations 1.5`, an unknown option, a
missing one) in the form of every other bad input: one `error:` line on stderr naming the option
and what is valid, exit 2 - not click's usage box."""

from __future__ import annotations

import typer
from typer.core import TyperGroup

try:  # typer >= 0.2x carries its own copy of click
    from typer._click import echo
    from typer._click import exceptions as click_exceptions
except ImportError:  # pragma: no cover - an older typer uses click itself
    from click import echo
    from click import exceptions as click_exceptions

from .._exit import EXIT_BAD_INPUT


def _one_line(err, group_ctx=None):
    ctx = getattr(err, "ctx", None)
    if ctx is not None:
        command = ctx.command_path
    elif group_ctx is not None:  # an error click raised without its command's context: the group's and the command's names
        command = " ".join(x for x in (group_ctx.command_path, getattr(group_ctx, "invoked_subcommand", None)) if x)
    else:
        command = "pathfollow"
    message = " ".join(err.format_message().split())
    echo(f"error: {command}: {message} (see {command} --help)", err=True)
    raise typer.Exit(EXIT_BAD_INPUT)


class OneLineUsageErrors(TyperGroup):
    """The `pathfollow` group: click's usage errors of the group and of every command as one line."""

    def make_context(self, info_name, args, parent=None, **extra):
        try:
            return super().make_context(info_name, args, parent=parent, **extra)
        except click_exceptions.NoArgsIsHelpError:
            raise
        except click_exceptions.ClickException as err:
            _one_line(err)

    def invoke(self, ctx):
        try:
            return super().invoke(ctx)
        except click_exceptions.NoArgsIsHelpError:
            raise
        except click_exceptions.ClickException as err:
            _one_line(err, ctx)
