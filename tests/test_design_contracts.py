"""docs/design.md states the contracts others rely on; these tests check that they are the ones
the code implements (no simulation, no compilation): scenario keys, trajectory columns, outcomes
and exit codes, sweepable keys. Adding a key, a column or an outcome to the code without the
document (or the other way round) fails here."""

from __future__ import annotations

import re
from pathlib import Path

import pytest
from pydantic import BaseModel

DESIGN = Path(__file__).resolve().parents[1] / "docs" / "design.md"
TICKED = re.compile(r"^`([^`]+)`$")


def section(title: str) -> str:
    """The text under `## title` up to the next level-2 heading."""
    lines = DESIGN.read_text(encoding="utf-8").splitlines()
    starts = [i for i, line in enumerate(lines) if line.strip() == f"## {title}"]
    assert len(starts) == 1, f"docs/design.md needs exactly one '## {title}' heading, found {len(starts)}"
    body = []
    for line in lines[starts[0] + 1:]:
        if line.startswith("## "):
            break
        body.append(line)
    return "\n".join(body)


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
    names = [name for name, _, _ in ticked_rows(section("Scenario keys"))]
    assert len(names) == len(set(names)), f"keys listed twice: {sorted({n for n in names if names.count(n) > 1})}"
    documented, implemented = set(names), schema_keys()
    assert documented == implemented, (
        f"docs/design.md '## Scenario keys' vs pathfollow.scenario.Scenario: "
        f"undocumented {sorted(implemented - documented)}, not in the schema {sorted(documented - implemented)}"
    )


def test_schema_walk_sees_sections_and_top_level_keys():
    # the walk above must not be vacuous: sections expand, scalars stay plain
    keys = schema_keys()
    assert {"name", "description", "robot.model", "controller.kd", "initial.theta"} <= keys
    assert "robot" not in keys and not any(k.count(".") > 1 for k in keys)


# -- (b) trajectory columns ---------------------------------------------------------------------
def column_lines() -> list[str]:
    """The lines of `## Trajectory columns` that are one backticked comma-separated list."""
    lines = []
    for line in section("Trajectory columns").splitlines():
        m = TICKED.match(line.strip())
        if m and "," in m.group(1):
            lines.append(m.group(1))
    return lines


def test_trajectory_columns_are_the_code():
    from pathfollow.io import contract_columns, more_columns

    lines = column_lines()
    assert len(lines) == 2, f"'## Trajectory columns' needs two backticked column lines (contract, more), found {len(lines)}"
    assert lines[0] == ",".join(contract_columns(3)), "the contract columns (n = 3) differ from io.contract_columns(3)"
    assert lines[1] == ",".join(more_columns(3)), "the further columns (n = 3) differ from io.more_columns(3)"


def test_trajectory_contract_is_the_brief():
    # the column contract of the original design (more columns may follow, never before these)
    from pathfollow.io import contract_columns

    assert ",".join(contract_columns(3)) == "t,theta1,theta2,theta3,dtheta1,dtheta2,dtheta3,s,s_d,e_s,e_2,e_3,x,y,z,u1,u2,u3"


# -- (c) outcomes and exit codes ----------------------------------------------------------------
def test_outcomes_are_the_enumeration():
    from pathfollow.simulation import KINDS, RESULTS

    rows = ticked_rows(section("Outcomes and exit codes"))
    names = [name for name, _, _ in rows]
    assert len(names) == len(set(names)), "an outcome is listed twice"
    members = set(RESULTS._name_to_item)
    assert set(KINDS) == members, "simulation.KINDS and simulation.RESULTS disagree"
    assert set(names) == members, (
        f"'## Outcomes and exit codes' vs simulation.RESULTS: undocumented {sorted(members - set(names))}, "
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
    for header, rows in tables(section("Outcomes and exit codes")):
        if header and header[0].lower() == "exit code":
            codes.update(int(r[0]) for r in rows)
    expected = {EXIT_DONE, EXIT_INTERNAL, EXIT_BAD_INPUT, EXIT_STOPPED, EXIT_ENVIRONMENT} | {k.exit_code for k in KINDS.values()}
    expected |= {128 + s for s in SIGNALS}  # interrupted
    assert codes == expected, f"the command line's exit codes in docs/design.md {sorted(codes)} vs the code {sorted(expected)}"


# -- (d) sweepable keys -------------------------------------------------------------------------
# Convention (stated in docs/design.md): `key[i]` is one key per joint, key[0] .. key[n-1];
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
    return ticked_rows(section("Sweepable keys"))


@pytest.mark.parametrize("n_joints", [1, 3, 6])
def test_sweepable_keys_are_the_code(n_joints):
    from pathfollow.sweep import sweepable_keys

    documented = [key for written, _, _ in documented_sweep_rows() for key in expand(written, n_joints)]
    assert len(documented) == len(set(documented)), "a sweepable key is listed twice"
    implemented = set(sweepable_keys(n_joints))
    assert set(documented) == implemented, (
        f"'## Sweepable keys' (n = {n_joints}) vs sweep.sweepable_keys: undocumented "
        f"{sorted(implemented - set(documented))}, not sweepable {sorted(set(documented) - implemented)}"
    )


def test_sweepable_key_requirements_are_the_code():
    from pathfollow.sweep import sweepable_keys

    keys = sweepable_keys(3)
    for written, header, row in documented_sweep_rows():
        needs = cell(header, row, "needs")
        for key in expand(written, 3):
            k = keys[key]
            assert (needs == "—") == (k.needs == "any") and (k.needs == "any" or k.needs in needs), (
                f"{key}: needs {needs!r} in docs/design.md, {k.needs!r} in the code")


def test_index_convention():
    assert expand("controller.kd[i]", 3) == ["controller.kd[0]", "controller.kd[1]", "controller.kd[2]"]
    assert expand("controller.kp[0..2]", 5) == ["controller.kp[0]", "controller.kp[1]", "controller.kp[2]"]
    assert expand("initial.offset[1]", 3) == ["initial.offset[1]"]
    assert expand("robot.l2", 3) == ["robot.l2"]
