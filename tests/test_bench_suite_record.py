"""Issue 21's test-suite target in bench/RESULTS-arms.md: tests/conftest.py records a whole tier's run
(the Makefile's command: no file, -k or test named) in pytest's cache, and bench/arm.py's report
reads it back. Checked on a small suite in a temporary checkout that uses this conftest."""

import json
import shutil
import subprocess
import sys
from pathlib import Path

TESTS = Path(__file__).resolve().parent
RECORD = Path(".pytest_cache") / "v" / "pathfollow" / "suite"


def _checkout(tmp_path: Path) -> Path:
    (tmp_path / "tests").mkdir()
    shutil.copy(TESTS / "conftest.py", tmp_path / "tests" / "conftest.py")
    (tmp_path / "pyproject.toml").write_text('[tool.pytest.ini_options]\ntestpaths = ["tests"]\n'
                                             'markers = ["long: the long tier"]\n')
    (tmp_path / "tests" / "test_small.py").write_text(
        "import pytest\n\ndef test_one():\n    pass\n\ndef test_two():\n    pass\n\n"
        "@pytest.mark.long\ndef test_long():\n    pass\n")
    return tmp_path


def _pytest(root: Path, *args: str) -> None:
    done = subprocess.run([sys.executable, "-m", "pytest", "-p", "no:xdist", "-q", *args], cwd=root,
                          capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stdout + done.stderr


def test_a_whole_tier_is_recorded_and_reported(tmp_path):
    root = _checkout(tmp_path)
    _pytest(root, "-m", "not long", "-k", "one")  # a selection: not the tier
    _pytest(root, "-m", "not long", "tests/test_small.py")  # a file named: not the tier
    assert not (root / RECORD).exists()
    _pytest(root, "-m", "not long")
    record = json.loads((root / RECORD / "test").read_text())
    assert record["passed"] == 2 and 0 < record["session_s"] < 300 and record["compile_s"] >= 0
    assert not (root / RECORD / "test-long").exists()
    _pytest(root, "-m", "long")
    assert json.loads((root / RECORD / "test-long").read_text())["passed"] == 1

    sys.path.insert(0, str(TESTS.parent / "bench"))
    try:
        import arm
    finally:
        sys.path.remove(str(TESTS.parent / "bench"))
    records = arm.suite_records(root)
    assert set(records) == {"test", "test-long"}
    report = "\n".join(arm.suite_report({"suite": records, "suite_from": "the temporary checkout"}))
    assert "| `make test` |" in report and "2 passed" in report and "**met**" in report  # seconds, not 4 minutes
    assert "`.ci/run` runs both tiers" in report
    records["test"]["session_s"] = 241.0
    assert "missed" in "\n".join(arm.suite_report({"suite": records}))
