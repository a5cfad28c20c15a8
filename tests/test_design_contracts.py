"""docs/reference/ states the contracts others rely on, generated from the code by `make docs`
(docs/generate.py); these tests check that the committed files equal a fresh generation, byte for
byte, and that the tables the generator reads are the ones the code implements (no simulation, no
compilation): scenario keys, trajectory columns, summary.json, metrics.parquet, outcomes and exit
codes, sweepable keys. Adding a key, a column or an outcome to the code without its words (or the
other way round), or without `make docs`, fails here."""

from __future__ import annotations

import ast
import importlib.util
import re
import types
from pathlib import Path

import numpy as np
import pytest
from pydantic import BaseModel

ROOT = Path(__file__).resolve().parents[1]
REFERENCE = ROOT / "docs" / "reference"
TICKED = re.compile(r"^`([^`]+)`$")


def generator():
    """docs/generate.py as a module."""
    spec = importlib.util.spec_from_file_location("pathfollow_docs_generate", ROOT / "docs" / "generate.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def section(name: str) -> str:
    """The text of one committed file of docs/reference/."""
    return (REFERENCE / name).read_text(encoding="utf-8")


# -- the committed files are a fresh generation ------------------------------------------------
def test_reference_is_a_fresh_generation():
    files = generator().render()
    committed = {p.name for p in REFERENCE.glob("*.md")}
    assert committed == set(files), (
        f"docs/reference/: stale {sorted(committed - set(files))}, missing {sorted(set(files) - committed)}; run make docs")
    for name, text in files.items():
        assert (REFERENCE / name).read_bytes() == text.encode("utf-8"), (
            f"docs/reference/{name} differs from a fresh generation: run make docs")


def test_design_is_a_design():
    design = ROOT / "docs" / "design.md"
    size = design.stat().st_size
    assert size <= 25_000, f"docs/design.md is {size} bytes: keep it a design (<= 25 KB), tables go to docs/reference/"


def test_links_to_design_sections_resolve():
    """Every link to a section of design.md (`design.md`, `#`, the anchor) in docs/, README.md, src/
    and tests/ names a heading of design.md
    (GitHub's anchors: lower case, punctuation dropped, spaces as hyphens)."""
    text = (ROOT / "docs" / "design.md").read_text(encoding="utf-8")
    anchors = {re.sub(r"[^\w\- ]", "", h.strip().lower()).replace(" ", "-")
               for h in re.findall(r"^#+ (.+)$", text, flags=re.M)}
    files = [ROOT / "README.md", *(ROOT / "docs").rglob("*.md"), *(ROOT / "src").rglob("*.py"),
             *(ROOT / "tests").rglob("*.py")]
    for f in files:
        for anchor in re.findall(r"design\.md#([\w\-]+)", f.read_text(encoding="utf-8")):
            assert anchor in anchors, f"{f.relative_to(ROOT)} links to design.md#{anchor}, which is no heading"


def split_row(line: str) -> list[str]:
    """The cells of a Markdown table row (escaped pipes `\\|` stay inside a cell)."""
    inner = line.strip()[1:-1] if line.strip().endswith("|") else line.strip()[1:]
    return [c.strip().replace("\\|", "|") for c in re.split(r"(?<!\\)\|", inner)]


def tables(text: str) -> list[tuple[list[str], list[list[str]]]]:
    """Every Markdown table in `text` as (header cells, body rows)."""
    found, current = [], None
    for line in text.splitlines():
        if line.strip().startswith("|"):
            cells = split_row(line)
            if current is None:
                current = (cells, [])
                found.append(current)
            elif not all(re.fullmatch(r":?-+:?", c) for c in cells):
                current[1].append(cells)
        else:
            current = None
    return found


def ticked_rows(text: str) -> list[tuple[str, list[str], list[str]]]:
    """(name, header, row) for every table row whose first cell is one backticked name."""
    out = []
    for header, rows in tables(text):
        for row in rows:
            m = TICKED.match(row[0])
            if m:
                out.append((m.group(1), header, row))
    return out


def cell(header: list[str], row: list[str], name: str) -> str:
    lowered = [h.lower() for h in header]
    assert name in lowered, f"a table needs a '{name}' column, has {header}"
    return row[lowered.index(name)].strip()


# -- (a) scenario keys ----------------------------------------------------------------------------
def schema_keys() -> set[str]:
    """Every key of the scenario file: `section.key` for the fields of each section model, the
    plain name for top-level scalars (name, description)."""
    from pathfollow.scenario import Scenario

    keys = set()
    for name, field in Scenario.model_fields.items():
        annotation = field.annotation
        if isinstance(annotation, type) and issubclass(annotation, BaseModel):
            keys.update(f"{name}.{k}" for k in annotation.model_fields)
        else:
            keys.add(name)
    return keys


def test_scenario_keys_are_the_schema():
    names = [name for name, _, _ in ticked_rows(section("scenario-keys.md"))]
    assert len(names) == len(set(names)), f"keys listed twice: {sorted({n for n in names if names.count(n) > 1})}"
    documented, implemented = set(names), schema_keys()
    assert documented == implemented, (
        f"docs/reference/scenario-keys.md vs pathfollow.scenario.Scenario: "
        f"undocumented {sorted(implemented - documented)}, not in the schema {sorted(documented - implemented)}"
    )


def test_schema_walk_sees_sections_and_top_level_keys():
    # the walk above must not be vacuous: sections expand, scalars stay plain
    keys = schema_keys()
    assert {"name", "description", "robot.model", "controller.kd", "initial.theta"} <= keys
    assert "robot" not in keys and not any(k.count(".") > 1 for k in keys)


# -- (b) trajectory columns ---------------------------------------------------------------------
def column_lines() -> list[str]:
    """The lines of trajectory-columns.md that are one backticked comma-separated list."""
    lines = []
    for line in section("trajectory-columns.md").splitlines():
        m = TICKED.match(line.strip())
        if m and "," in m.group(1):
            lines.append(m.group(1))
    return lines


def test_trajectory_columns_are_the_code():
    from pathfollow.io import contract_columns, more_columns

    lines = column_lines()
    assert len(lines) == 2, f"trajectory-columns.md needs two backticked column lines (contract, more), found {len(lines)}"
    assert lines[0] == ",".join(contract_columns(3)), "the contract columns (n = 3) differ from io.contract_columns(3)"
    assert lines[1] == ",".join(more_columns(3)), "the further columns (n = 3) differ from io.more_columns(3)"


def test_trajectory_contract_is_the_brief():
    # the column contract of the original design (more columns may follow, never before these)
    from pathfollow.io import contract_columns

    assert ",".join(contract_columns(3)) == "t,theta1,theta2,theta3,dtheta1,dtheta2,dtheta3,s,s_d,e_s,e_2,e_3,x,y,z,u1,u2,u3"


# -- (c) outcomes and exit codes ----------------------------------------------------------------
def test_outcomes_are_the_enumeration():
    from pathfollow.simulation import KINDS, RESULTS

    rows = ticked_rows(section("outcomes.md"))
    names = [name for name, _, _ in rows]
    assert len(names) == len(set(names)), "an outcome is listed twice"
    members = set(RESULTS._name_to_item)
    assert set(KINDS) == members, "simulation.KINDS and simulation.RESULTS disagree"
    assert set(names) == members, (
        f"outcomes.md vs simulation.RESULTS: undocumented {sorted(members - set(names))}, "
        f"not members {sorted(set(names) - members)}"
    )
    for name, header, row in rows:
        kind = KINDS[name]
        code = cell(header, row, "exit code")
        assert code.isdigit() and int(code) == kind.exit_code, f"{name}: exit code {code!r}, the code says {kind.exit_code}"
        assert cell(header, row, "status").strip("`") == kind.status, f"{name}: status differs from KINDS"
        event = cell(header, row, "event").strip("`")
        assert event == (kind.event if kind.event is not None else "—"), f"{name}: event {event!r}, KINDS has {kind.event!r}"


def test_command_line_exit_codes():
    from pathfollow.cli._interrupt import SIGNALS
    from pathfollow.simulation import EXIT_BAD_INPUT, EXIT_DONE, EXIT_ENVIRONMENT, EXIT_INTERNAL, EXIT_STOPPED, KINDS

    codes = set()
    for header, rows in tables(section("outcomes.md")):
        if header and header[0].lower() == "exit code":
            codes.update(int(r[0]) for r in rows)
    expected = {EXIT_DONE, EXIT_INTERNAL, EXIT_BAD_INPUT, EXIT_STOPPED, EXIT_ENVIRONMENT} | {k.exit_code for k in KINDS.values()}
    expected |= {128 + s for s in SIGNALS}  # interrupted
    assert codes == expected, f"the exit codes in docs/reference/outcomes.md {sorted(codes)} vs the code {sorted(expected)}"


# -- (d) sweepable keys -------------------------------------------------------------------------
# Convention (stated in docs/reference/sweepable-keys.md): `key[i]` is one key per joint, key[0] .. key[n-1];
# `key[a..b]` the indices a to b inclusive; `key[k]` that one index.
INDEXED = re.compile(r"^(?P<base>[a-z_0-9]+(\.[a-z_0-9]+)+)\[(?P<index>i|\d+|\d+\.\.\d+)\]$")


def expand(written: str, n_joints: int) -> list[str]:
    m = INDEXED.match(written)
    if not m:
        assert "[" not in written, f"{written!r}: write an index as [i], [k] or [a..b]"
        return [written]
    base, index = m.group("base"), m.group("index")
    if index == "i":
        indices = range(n_joints)
    elif ".." in index:
        a, b = map(int, index.split(".."))
        indices = range(a, b + 1)
    else:
        indices = [int(index)]
    return [f"{base}[{k}]" for k in indices]


def documented_sweep_rows():
    return ticked_rows(section("sweepable-keys.md"))


@pytest.mark.parametrize("n_joints", [1, 3, 6])
def test_sweepable_keys_are_the_code(n_joints):
    from pathfollow.scenario import sweepable_keys

    documented = [key for written, _, _ in documented_sweep_rows() for key in expand(written, n_joints)]
    assert len(documented) == len(set(documented)), "a sweepable key is listed twice"
    implemented = set(sweepable_keys(n_joints))
    assert set(documented) == implemented, (
        f"sweepable-keys.md (n = {n_joints}) vs sweep.sweepable_keys: undocumented "
        f"{sorted(implemented - set(documented))}, not sweepable {sorted(set(documented) - implemented)}"
    )


def test_sweepable_key_requirements_are_the_code():
    from pathfollow.scenario import sweepable_keys

    keys = sweepable_keys(3)
    for written, header, row in documented_sweep_rows():
        needs = cell(header, row, "needs")
        for key in expand(written, 3):
            assert needs == keys[key].needs, f"{key}: needs {needs!r} in sweepable-keys.md, {keys[key].needs!r} in the code"


def test_a_number_is_present_where_its_needs_say():
    """`Number.present` (the built loop's types and the scenario's kinds) agrees with `needs` in words:
    the paper's RTR (linear s_d, helix, computed law, no noise) has exactly the numbers that need
    nothing, the RTR, a helix, a linear s_d or an offset start, and the Frenet frame's (its frame)."""
    from pathfollow.scenario import NUMBERS, build_loop, load_scenario, numbers_of

    resolved, loop = build_loop(*load_scenario("paper-linear"))
    have = set(numbers_of(resolved, loop))
    words = ("—", 'robot.model = "rtr"', 'path.type = "helix"', 'reference.s_d = "linear"',
             "an offset start (initial.offset)", f'path.frame = "{resolved.path.frame}"')
    assert have == {number.key for number in NUMBERS if number.needs in words}


def test_index_convention():
    assert expand("controller.kd[i]", 3) == ["controller.kd[0]", "controller.kd[1]", "controller.kd[2]"]
    assert expand("controller.kp[0..2]", 5) == ["controller.kp[0]", "controller.kp[1]", "controller.kp[2]"]
    assert expand("initial.offset[1]", 3) == ["initial.offset[1]"]
    assert expand("robot.l2", 3) == ["robot.l2"]


# -- (e) the words' tables are the code's ---------------------------------------------------------
def written(names: str, n: int) -> list[str]:
    """The columns that "a, b" or "theta1..n" / "dtheta1_ref..n" stand for with n joints."""
    out = []
    for name in names.split(", "):
        m = re.fullmatch(r"(?P<stem>[a-z_]+)1(?P<tail>[a-z_]*)\.\.n", name)
        out += [f"{m['stem']}{i}{m['tail']}" for i in range(1, n + 1)] if m else [name]
    return out


# only with a torque limit, a mobile base, an orientation task
OPTIONAL_COLUMNS = ["saturated1..n", "x_base, y_base, phi_base", "v_base, omega_base", "psi_R, psi_L, dpsi_R, dpsi_L",
                    "constraint_residual", "lateral_slip", "e_rot"]


def test_column_words_are_the_columns():
    from pathfollow.io import CONTRACT_DOCS, MORE_DOCS, contract_columns, more_columns

    for n in (1, 3, 7):
        assert [c for d in CONTRACT_DOCS for c in written(d.names, n)] == contract_columns(n)
        assert [c for d in MORE_DOCS if d.names not in OPTIONAL_COLUMNS for c in written(d.names, n)] == more_columns(n)
    assert [d.names for d in MORE_DOCS if d.names in OPTIONAL_COLUMNS] == OPTIONAL_COLUMNS
    assert written("dtheta1_ref..n", 2) == ["dtheta1_ref", "dtheta2_ref"]


def summary_keys_in_code() -> set[str]:
    """The keys `io.summarize` and `describe_path` write: the string keys of the dict literal
    assigned to `summary` or returned by describe_path, and `summary["key"] = ...`."""
    tree = ast.parse((ROOT / "src" / "pathfollow" / "io" / "_summary.py").read_text(encoding="utf-8"))
    keys = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Assign) and any(isinstance(t, ast.Name) and t.id == "summary" for t in node.targets):
            keys |= {k.value for k in node.value.keys if isinstance(k, ast.Constant)}
        if isinstance(node, ast.Assign) and isinstance(node.targets[0], ast.Subscript):
            target = node.targets[0]
            if isinstance(target.value, ast.Name) and target.value.id == "summary" and isinstance(target.slice,
                                                                                                ast.Constant):
                keys.add(target.slice.value)
        if isinstance(node, ast.FunctionDef) and node.name == "describe_path":
            ret = [r for r in ast.walk(node) if isinstance(r, ast.Return)][-1].value
            keys |= {k.value for k in ret.keys if isinstance(k, ast.Constant)}
    return keys


def test_summary_words_are_the_summary():
    from pathfollow.io import SUMMARY_DOCS

    code, words = summary_keys_in_code(), set(SUMMARY_DOCS)
    assert {"scenario", "status", "solver", "versions", "path", "law", "estimate", "wall_s"} <= code
    assert words == code, f"io.SUMMARY_DOCS vs io.summarize: undocumented {sorted(code - words)}, not written {sorted(words - code)}"


def test_metric_words_are_the_metrics_table():
    """`sweep.METRIC_DOCS` in the order of the table a sweep writes (its `_table` on two cases)."""
    from pathfollow.scenario import Scenario
    from pathfollow.simulation import code_of
    from pathfollow.sweep import METRIC_DOCS
    from pathfollow.sweep._run import _table

    n_joints, swept = 3, ["controller.kp", "initial.offset[0]"]
    order = [f"{w}_{e}" for w in ("final", "peak", "t_tol") for e in ("e_s", "e_2", "e_3")]
    metrics = {k: np.zeros(2) for k in order + [f"peak_u{i}" for i in range(1, n_joints + 1)] + ["t_final"]}
    metrics |= {"num_steps": np.zeros(2, int), "num_rejected_steps": np.zeros(2, int),
                "outcome": np.array([code_of("completed"), code_of("tube")])}
    sweep = types.SimpleNamespace(n_cases=2, cases={k: np.zeros(2) for k in swept}, scenario=Scenario())
    table = _table(sweep, [metrics])
    expected = [c for names, _ in METRIC_DOCS for c in (swept if names == "<key>" else written(names, n_joints))]
    assert list(table) == expected


def test_grid_help_and_error_name_every_sweepable_key():
    """One list (`scenario.NUMBERS`): the --grid help and the error for an unknown key name all of it."""
    from typer.testing import CliRunner

    from pathfollow.cli import app
    from pathfollow.sweep import GridError, key_names, parse_grid

    text = CliRunner().invoke(app, ["sweep", "--help"], terminal_width=200).stdout
    flat = re.sub(r"[\s│]+", " ", text)
    for name in key_names():
        assert f" {name}," in flat or f" {name}." in flat, f"sweep --help does not name {name}"
    with pytest.raises(GridError) as err:
        parse_grid("controller.nope=1")
    assert all(name in str(err.value) for name in key_names())
    assert {"plant.payload.mass", "controller.gamma", "plant.seed"} <= set(key_names())
