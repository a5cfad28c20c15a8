"""Hostile input, terminal safety (issue 25, item 5): text the user supplied - a key, a path, a
value - reaches the terminal literally and on one line. Rich markup (`[bold]`), emoji codes
(`:b:`), ANSI escapes, newlines and other control characters in it are printed as text or as
their escapes, in the one place the command line prints errors and warnings (`cli._main._say`).
Each case: exit 2, one `error:` line naming the key or file, nothing written, no traceback."""

import subprocess
import sys

import pytest
from typer.testing import CliRunner

from pathfollow.cli import app
from pathfollow.cli._main import one_line

from support import one_error_line

runner = CliRunner()

ESC = "\x1b"

# (the argument after `run`, the --set items, what the error line must hold)
CASES = {
    "emoji code in a key": ("paper-linear", ["controller.:b:=1"], ["[controller] :b:", "unknown key"]),
    "markup in a key": ("paper-linear", ["controller.[bold]kp[/bold]=1"], ["[controller] [bold]kp[/bold]", "unknown key"]),
    "markup in a value": ("paper-linear", ['controller.law="[red]x[/red]:b:"'], ["[controller] law", "[red]x[/red]:b:"]),
    "ANSI escape in a key": ("paper-linear", [f"controller.k{ESC}[31mred{ESC}[0m=1"], [r"k\x1b[31mred\x1b[0m"]),
    "newline in a key": ("paper-linear", ["controller.a\nerror: forged=1"], [r"a\nerror: forged", "unknown key"]),
    "carriage return and bidi override in a key": ("paper-linear", ["controller.a\r\u202eb=1"], [r"a\r\u202eb"]),
    "control characters in a file name": (f"no/such{ESC}[2J\n\t.toml", [], [r"no/such\x1b[2J\n\t.toml", "no such"]),
}


@pytest.mark.parametrize("source, overrides, words", list(CASES.values()), ids=list(CASES))
def test_user_text_is_printed_literally_on_one_line(tmp_path, source, overrides, words):
    out = tmp_path / "never"
    sets = [a for item in overrides for a in ("--set", item)]
    res = runner.invoke(app, ["run", source, "--out", str(out), *sets])
    line = one_error_line(res, *words)
    assert ESC not in res.stderr and "\r" not in res.stderr and "\u202e" not in res.stderr
    assert "\N{NEGATIVE SQUARED LATIN CAPITAL LETTER B}" not in res.stderr and "Traceback" not in res.output
    assert line.count("error:") == 1 or "forged" in line  # the forged second line stays inside the first
    assert not out.exists() and list(tmp_path.iterdir()) == []


def test_one_line_escapes_only_what_is_not_printable():
    assert one_line("plain [bold] :b: ünïcode π") == "plain [bold] :b: ünïcode π"
    assert one_line("a\nb\tc\x1b[0m\x00\u2028\u202e") == r"a\nb\tc\x1b[0m\x00\u2028\u202e"


def test_a_real_process_prints_no_escape_and_one_line(tmp_path):
    """Outside the test runner: the real stderr of the installed entry point."""
    proc = subprocess.run(
        [sys.executable, "-m", "pathfollow.cli", "run", "paper-linear", "--out", str(tmp_path / "o"),
         "--set", f"controller.x{ESC}]0;title\x07\n:b:[bold]=1"],
        capture_output=True, text=True, timeout=120,
    )
    assert proc.returncode == 2 and proc.stderr.count("\n") == 1 and proc.stderr.startswith("error: ")
    assert ESC not in proc.stderr and "\x07" not in proc.stderr and r"x\x1b]0;title\x07\n:b:[bold]" in proc.stderr
    assert "Traceback" not in proc.stderr and not (tmp_path / "o").exists()
