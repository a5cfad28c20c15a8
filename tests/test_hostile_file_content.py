"""Hostile input, errors about a file (issue 25, item 5): a file that a scenario or a command names
may be anything (`[path] file = "/etc/passwd"`); an error about it names the file and the line,
never the file's text. Each case: exit 2, one `error:` line naming the key or file, the secret
nowhere in the output, nothing written, no traceback."""

import json
from pathlib import Path

import pytest
from typer.testing import CliRunner

from pathfollow.cli import app
from pathfollow.scenario import load_scenario, to_toml

from support import one_error_line

runner = CliRunner()

SECRET = "root:x:0:0:SECRET-7f3a:/root:/bin/bash"
POINTS = '[path]\ntype = "points"\nfile = "{file}"\n'
ARM = '[robot]\nmodel = "{model}"\nfile = "{file}"\nend_effector = "tool"\n'

# name: (file name, its bytes, the scenario that names it, what the error line must hold)
CASES = {
    "points: the first line": ("secret.csv", f"{SECRET}\n1,2,3\n".encode(), POINTS, ["[path] file", "secret.csv", "line 1"]),
    "points: a later line": ("p.csv", f"x,y,z\n0,0,0\n\n{SECRET}\n".encode(), POINTS, ["[path] file", "p.csv", "line 4"]),
    "points: a short line": ("p.csv", f"x,y,z\n0,0,0\n{SECRET.split(':')[4]}\n".encode(), POINTS, ["line 3"]),
    "points: binary": ("p.csv", b"x,y,z\n\xff\xfe" + SECRET.encode(), POINTS, ["[path] file", "not UTF-8"]),
    "points: a NUL byte": ("p.csv", f"x,y,z\n1,2,3\0{SECRET}\n".encode(), POINTS, ["[path] file", "line 2"]),
    "points: a folder": ("folder", None, POINTS, ["[path] file", "folder", "is a directory"]),
    "the scenario itself": ("s.toml", f"{SECRET}\n".encode(), None, ["s.toml", "TOML syntax error", "line 1"]),
    "an MJCF arm": ("arm.xml", f"{SECRET}\n".encode(), ARM, ["[robot] file", "arm.xml"]),
    "a URDF arm": ("arm.urdf", f"<robot name='r'>{SECRET}</robt>".encode(), ARM, ["[robot] file", "arm.urdf"]),
}


def _write(folder: Path, name: str, data: bytes | None) -> Path:
    path = folder / name
    if data is None:
        path.mkdir()
    else:
        path.write_bytes(data)
    return path


@pytest.mark.parametrize("name, data, scenario, words", list(CASES.values()), ids=list(CASES))
def test_an_error_about_a_file_never_quotes_it(tmp_path, name, data, scenario, words):
    elsewhere = tmp_path / "elsewhere"  # outside the scenario's folder, as /etc/passwd would be
    elsewhere.mkdir()
    target = _write(elsewhere, name, data)
    folder = tmp_path / "scenario"
    folder.mkdir()
    if scenario is None:
        source = target
    else:
        model = "urdf" if name.endswith(".urdf") else "mjcf"
        source = folder / "s.toml"
        source.write_text(scenario.format(file=target, model=model))
    before = sorted(tmp_path.rglob("*"))
    out = tmp_path / "never"
    res = runner.invoke(app, ["run", str(source), "--out", str(out)])
    one_error_line(res, *words)
    assert "SECRET" not in res.output and "root:" not in res.output and "Traceback" not in res.output
    assert not out.exists() and sorted(tmp_path.rglob("*")) == before


@pytest.mark.skipif(not Path("/etc/passwd").is_file(), reason="no /etc/passwd here")
def test_etc_passwd_as_points_is_named_not_quoted(tmp_path):
    first = Path("/etc/passwd").read_text(errors="replace").splitlines()[0]
    source = tmp_path / "s.toml"
    source.write_text(POINTS.format(file="/etc/passwd"))
    res = runner.invoke(app, ["run", str(source), "--out", str(tmp_path / "never")])
    one_error_line(res, "[path] file", "/etc/passwd", "line 1")
    assert first not in res.output and not (tmp_path / "never").exists()


def test_view_of_a_trajectory_that_is_not_numbers_never_quotes_it(tmp_path):
    """`pathfollow view DIR`: trajectory.csv's bad line is named by its number."""
    scenario, _ = load_scenario("paper-linear")
    (tmp_path / "scenario.toml").write_text(to_toml(scenario))
    (tmp_path / "summary.json").write_text(json.dumps({"status": "done"}))
    (tmp_path / "trajectory.csv").write_text(f"t,x,y,z\n0,0,0,0\n{SECRET}\n")
    before = sorted(tmp_path.iterdir())
    res = runner.invoke(app, ["view", str(tmp_path), "--no-open"])
    one_error_line(res, "trajectory.csv", "line 3")
    assert "SECRET" not in res.output and "Traceback" not in res.output
    assert sorted(tmp_path.iterdir()) == before  # no view.html, no staging folder
