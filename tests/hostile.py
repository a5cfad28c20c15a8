"""Helpers of the hostile-input tests (issue 25): the command line run in a subprocess under a
time and a memory limit (resource.setrlimit), and the one-line bad-input contract checked on
what it printed."""

from __future__ import annotations

import json
import resource
import subprocess
import sys

#: runs each argument list through the CLI in one process (one import of JAX for them all)
_DRIVER = r"""
import json, sys
from typer.testing import CliRunner
from pathfollow.cli import app
runner = CliRunner()
results = []
for args in json.loads(sys.argv[1]):
    res = runner.invoke(app, args)
    results.append({"code": res.exit_code, "stderr": res.stderr, "stdout": res.stdout})
print("RESULTS " + json.dumps(results))
"""


def cli_bounded(cases: list[list[str]], timeout: float = 300, memory: int = 3 * 2**30) -> list[dict]:
    """Each case's {code, stderr, stdout}, run in a subprocess limited to `memory` bytes of address
    space and `timeout` seconds: an input that reads or allocates without bound fails the test
    instead of the machine."""
    def limit():
        resource.setrlimit(resource.RLIMIT_AS, (memory, memory))

    proc = subprocess.run([sys.executable, "-c", _DRIVER, json.dumps(cases)], capture_output=True, text=True,
                          timeout=timeout, preexec_fn=limit)
    assert proc.returncode == 0, proc.stderr[-3000:]
    line = next(x for x in proc.stdout.splitlines() if x.startswith("RESULTS "))
    return json.loads(line[len("RESULTS "):])


def one_line(result: dict, *words, code: int = 2, after_progress: bool = False) -> str:
    """`result` (of `cli_bounded`, or a CliRunner result) exited `code` with exactly one `error:`
    line on stderr, no traceback, holding every one of `words`. `after_progress`: a failure while
    a sweep ran, whose progress lines come before the error line (which is then the last)."""
    if not isinstance(result, dict):
        result = {"code": result.exit_code, "stderr": result.stderr}
    assert result["code"] == code, result
    assert "Traceback" not in result["stderr"], result["stderr"]
    lines = result["stderr"].strip().splitlines()
    if after_progress:
        assert sum(x.startswith("error: ") for x in lines) == 1, result["stderr"]
        lines = lines[-1:]
    assert len(lines) == 1 and lines[0].startswith("error: "), result["stderr"]
    for w in words:
        assert w in lines[0], lines[0]
    return lines[0]
