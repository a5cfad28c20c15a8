"""Scenario files: the whitelist parser, validation with one-line errors naming file and key,
defaults, --set overrides and the resolved-scenario round trip."""

import math
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import pathfollow.scenario
from pathfollow.scenario import (
    MAX_NODES,
    ExpressionError,
    Scenario,
    ScenarioError,
    build,
    load_scenario,
    parse_expression,
    resolve,
    to_toml,
)


@pytest.mark.parametrize(
    "text, x, expected",
    [
        ("0.1*t - 0.0001*t**2", 100.0, 0.1 * 100 - 0.0001 * 100**2),
        ("sin(t) + cos(2*t) - tan(t/3)", 0.7, math.sin(0.7) + math.cos(1.4) - math.tan(0.7 / 3)),
        ("exp(-t) * log(1 + t) / sqrt(abs(-t))", 2.5, math.exp(-2.5) * math.log(3.5) / math.sqrt(2.5)),
        ("-t + +2 - pi", 1.0, -1 + 2 - math.pi),
        ("2**-1", 0.0, 0.5),
    ],
)
def test_expressions_compute_what_they_say(text, x, expected):
    assert float(parse_expression(text, "t")(jnp.asarray(x))) == pytest.approx(expected, rel=1e-14)


@pytest.mark.parametrize(
    "text",
    [
        "__import__('os').system('true')",
        "t.real",
        "foo(t)",
        "sin(t, t)",
        "sin(x=t)",
        "u",  # the wrong variable
        "t if t else 1",
        "[t]",
        "t < 1",
        "lambda: 1",
        "'a'",
        "True",
        "1j",
        "t +",
        "",
        "open",
        "(lambda: 0)()",
        "t[0]",
        "t // 2",
    ],
)
def test_expressions_outside_the_whitelist_are_refused(text):
    with pytest.raises(ExpressionError, match="allowed|expected an expression"):
        parse_expression(text, "t")


def test_sums_up_to_the_node_limit_are_evaluated_and_match_their_closed_form():
    """250 terms (999 nodes, the limit is 1000) and mixed chains, evaluated by a loop over the
    postfix program in the text's order."""
    text = " + ".join(f"{i}*t" for i in range(250))
    assert len(parse_expression(text, "t").program) == 999 <= MAX_NODES
    assert float(parse_expression(text, "t")(jnp.asarray(2.0))) == 2.0 * sum(range(250))
    mixed = "1 - t*2/4*3 - 5 + t**2 - -t"
    assert float(parse_expression(mixed, "t")(jnp.asarray(2.0))) == 1 - 2 * 2 / 4 * 3 - 5 + 2**2 + 2


@pytest.mark.parametrize("text", [" + ".join(["t"] * 501), " + ".join(["t"] * 10_000), "t" + "*t" * 600,
                                  "sin(" * 50 + " + ".join(["t"] * 600) + ")" * 50])
def test_what_is_compiled_is_bounded_by_the_node_limit(text):
    """issue 25, class 1: ~10 000 terms under the character limit made XLA's compile crash the
    process; the bound is on what is compiled, and the error says it."""
    with pytest.raises(ExpressionError, match=f"at most {MAX_NODES} are allowed") as err:
        parse_expression(text, "t")
    assert len(str(err.value)) < 300


@pytest.mark.parametrize("text, words", [
    ("1/0", "division by zero"),
    ("t + 1/(2 - 2)", "division by zero"),
    ("10.0**400", "overflow"),
    ("2**2**2**2**2**2", "overflow"),
    ("exp(1000) * t", "overflow"),
    ("1e400 * t", "larger than"),
    ("1" + "0" * 400 + " * t", "larger than"),
    ("9" * 5000, "larger than"),
    ("(-8)**(1/3) * t", "negative number to a fractional power"),
    ("log(0) + t", "log of 0 is outside its domain"),
    ("sqrt(-1) * t", "sqrt of -1 is outside its domain"),
])
def test_constant_parts_are_checked_when_parsed(text, words):
    """issue 25, class 3: constant parts were evaluated as Python floats inside the build
    (ZeroDivisionError, OverflowError: exit 1) or silently became a complex number's real part."""
    with pytest.raises(ExpressionError, match=words) as err:
        parse_expression(text, "t")
    assert len(str(err.value)) < 300


def test_a_formula_is_its_parsed_tree_compared_and_shown_by_value():
    """The program cache finds a solve by what its static parts print: a formula must print the
    same in every process (no address) and compare equal however its text is spaced."""
    a, b, c = parse_expression("0.1*u + sin(2*u)", "u"), parse_expression(" 0.1 * u+sin( 2*u ) ", "u"), \
        parse_expression("0.1*u + sin(3*u)", "u")
    assert a == b and hash(a) == hash(b) and repr(a) == repr(b) and a != c
    assert " at 0x" not in repr(a) and "0.1" in repr(a)
    assert float(a(jnp.asarray(0.3))) == pytest.approx(0.03 + math.sin(0.6), rel=1e-15)


@pytest.mark.parametrize("text, words", [
    (" + ".join(["t"] * 200_000), "characters long; at most 50000"),
    ("sin(" * 120 + "t" + ")" * 120, "nested more than 100 levels"),
    ("-" * 5000 + "t", "nested too deeply"),
    ("2**" * 3000 + "t", "nested too deeply"),
    ("(" * 300 + "t" + ")" * 300, "not a valid expression"),
])
def test_every_expression_size_is_a_result_or_a_clear_error(text, words):
    with pytest.raises(ExpressionError, match=words) as err:
        parse_expression(text, "t")
    assert len(str(err.value)) < 300  # the expression is quoted by its ends


def test_a_formula_of_200000_terms_is_bad_input_not_an_internal_failure(tmp_path):
    """issue 12, item 5: it was "internal failure: RecursionError", exit 1."""
    import subprocess
    import sys

    path = tmp_path / "long.toml"
    path.write_text('[reference]\ns_d = "' + " + ".join(["0.001*t"] * 200_000) + '"\n')
    proc = subprocess.run([sys.executable, "-m", "pathfollow.cli", "run", str(path), "--out", str(tmp_path / "o")],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2, proc.stderr
    assert proc.stderr.count("\n") == 1 and proc.stderr.startswith("error: ") and "[reference] s_d" in proc.stderr
    assert "at most 50000" in proc.stderr and not (tmp_path / "o").exists()


def test_defaults_are_the_papers_values():
    s = Scenario()
    assert (s.robot.l2, s.robot.l3, s.robot.m2, s.robot.m3, s.robot.g) == (0.9, 1.0, 20.0, 20.0, 9.81)
    assert s.robot.variant == "physical" and s.controller.formulation == "consistent"
    assert s.path.type == "helix" and (s.path.radius, s.path.rise) == (1.0, 1.0)
    # K_d: one number per joint, broadcast to the built arm's joints; left out, the RTR's is the paper's 50
    assert s.controller.kd is None and s.controller.kp == [0.05] * 3
    assert resolve(s, 3, "defaults").controller.kd == [50.0] * 3 and resolve(s, 3, "d").initial.dtheta == [0.0] * 3
    assert s.initial.offset == [0.1, 0.1]


def test_bundled_scenarios_are_the_paper():
    lin, _ = load_scenario("paper-linear")
    quad, _ = load_scenario("paper-quadratic")
    assert lin.reference.s_d == "linear" and lin.reference.rate == 0.1
    assert (quad.reference.c0, quad.reference.c1, quad.reference.c2) == (0.0, 0.1, -0.0001)
    for s in (lin, quad):
        assert s.simulation.t_end == 300 and s.controller.kp == [0.05] * 3
        assert resolve(s, 3, "bundled").controller.kd == [50.0] * 3


def test_resolved_scenario_round_trips(tmp_path):
    s, _ = load_scenario("paper-quadratic", ["controller.kp=[0.1, 0.2, 0.3]", "reference.q2d=0.01"])
    f = tmp_path / "resolved.toml"
    f.write_text(to_toml(s))
    again, _ = load_scenario(str(f))
    assert again == s


def test_set_overrides_and_kind_switch():
    s, label = load_scenario("paper-linear", ["reference.s_d=0.05*t + 0.01*sin(t)", "controller.kd=30"])
    assert s.reference.s_d == "0.05*t + 0.01*sin(t)" and s.reference.rate is None
    assert s.controller.kd == [30.0] and resolve(s, 3, label).controller.kd == [30.0] * 3 and "--set" in label
    s, _ = load_scenario("paper-linear", ["path.type=parametric", "path.x=cos(u)", "path.y=sin(u)", "path.z=0.2*u"])
    assert s.path.radius is None and s.path.u0 == 0.0
    s, _ = load_scenario("paper-linear", ["initial.theta=[0.1, -0.9, 1.5]"])
    assert s.initial.offset is None


def write(tmp_path, text, name="bad.toml"):
    f = tmp_path / name
    f.write_text(text)
    return str(f)


BAD = [
    # (scenario text, key that must be named, words of the message)
    ("[controller]\nkd = 0\n", "[controller] kd", "> 0"),
    ("[controller]\nkd = -5\n", "[controller] kd", "> 0"),
    ("[controller]\nkp = [1, 2]\n", "[controller] kp", "3 numbers"),
    ("[controller]\nkp = nan\n", "[controller] kp", "finite"),
    ("[simulation]\nt_end = inf\n", "[simulation] t_end", "finite"),
    ("[robot]\nl2 = nan\n", "[robot] l2", "finite"),
    ("[controller]\nkpp = 1\n", "[controller] kpp", "unknown key; valid here: formulation, kp, kd"),
    ("[controler]\nkp = 1\n", "controler", "unknown section"),
    ("[robot]\nmodel = \"scara\"\n", "[robot] model", "rtr"),
    ("[robot]\nvariant = \"printed\"\n", "[robot] variant", "physical"),
    ("[controller]\nformulation = \"fast\"\n", "[controller] formulation", "consistent"),
    ("[reference]\ns_d = \"__import__('os').getcwd()\"\n", "[reference] s_d", "not allowed"),
    ("[reference]\ns_d = \"t.real\"\n", "[reference] s_d", "not allowed"),
    ("[reference]\ns_d = \"gamma(t)\"\n", "[reference] s_d", "not allowed"),
    ("[path]\ntype = \"parametric\"\nx = \"cos(u)\"\ny = \"sin(u)\"\n", "[path] z", "x, y and z"),
    ("[path]\ntype = \"parametric\"\nx = \"cos(u)\"\ny = \"sin(u)\"\nz = \"os.system(u)\"\n", "[path] z", "not allowed"),
    ("[path]\nradius = 1\nx = \"u\"\n", "[path] x", "not used with type = \"helix\""),
    ("[reference]\ns_d = \"quadratic\"\nrate = 1\n", "[reference] rate", "not used"),
    ("[initial]\noffset = [0.1, 0.1]\ntheta = [0, 0, 1]\n", "[initial] offset, theta", "one of"),
    ("[initial]\nelbow = \"sideways\"\n", "[initial] elbow", "up"),
    ("[simulation]\noutput_dt = 500\n", "[simulation] output_dt", "t_end"),
    ("[simulation]\ntube = 1.5\n", "[simulation] tube", "less than 1"),
    ("[initial]\ns0 = \"zero\"\n", "[initial] s0", "number"),
    ("[controller]\nkd = true\n", "[controller] kd", "number"),
    ("kp = 1\n", "kp", "unknown"),
    ("[controller\nkp = 1\n", None, "TOML syntax error"),
    # paths, their end, the orientation task (issue 9)
    ('[path]\ntype = "line"\nstart = [1, 0, 0]\nend = [1, 0, 0]\n', "[path] end", "coincide"),
    ('[path]\ntype = "line"\nstart = [1, 0, 0]\n', "[path] end", "needs start and end"),
    ('[path]\ntype = "waypoints"\npoints = [[1, 0, 0]]\n', "[path] points", "at least 2"),
    ('[path]\ntype = "waypoints"\nclosed = true\npoints = [[1, 0, 0], [0, 1, 0], [-1, 0, 0]]\n', "[path] points", "4"),
    ('[path]\ntype = "waypoints"\npoints = [[1, 0, 0], [1, 0, 0], [0, 1, 0]]\n', "[path] points", "repeats"),
    ('[path]\ntype = "segments"\nstart = [1.2, 0, 0]\nmove = [{kind = "line", to = [1.2, 0.5, 0]}, '
     '{kind = "line", to = [1.2, 0.5, 0.5]}]\n', "[path] move", "blend"),
    ('[path]\ntype = "segments"\nstart = [1.2, 0, 0]\nmove = [{kind = "arc", via = [1.2, 0.5, 0], to = [1.2, 1, 0]}]\n',
     "[path] move", "collinear"),
    ('[path]\ntype = "segments"\nstart = [1.2, 0, 0]\nblend = 0.4\nmove = [{kind = "line", to = [1.2, 0.5, 0]}, '
     '{kind = "line", to = [1.2, 0.5, 0.5]}]\n', "[path] move", "half"),
    ('[path]\ntype = "segments"\nstart = [1.2, 0, 0]\nmove = [{kind = "arc", to = [1.2, 1, 0]}]\n', "[path] move", "via"),
    ('[path]\ntype = "line"\nstart = [1.2, 0, 0]\nend = [1.2, 1, 0]\nframe = "frenet"\n', "[path]", "rotation-minimizing"),
    ('[path]\nnormal = [0, 0, 1]\n', "[path] normal", "rotation-minimizing"),
    ('[path]\ntype = "line"\nstart = [1.2, 0, 0]\nend = [1.2, 0, 1]\nnormal = [0, 0, 1]\n', "[path] normal", "parallel"),
    ('[task]\norientation = "path"\n', "[task] orientation", "at least 6 joints"),
    ('[task]\ntool_rotation = [0, 0, 0]\n', "[task] tool_rotation", "orientation"),
    ('[reference]\ns_d = "profile"\nv_max = 0\na_max = 1\n', "[reference] v_max", "> 0"),
    ('[reference]\ns_d = "profile"\nv_max = 0.1\n', "[reference] a_max", "a_max"),
    ('[reference]\ns_d = "profile"\nv_max = 0.1\na_max = 0.1\n', "[reference] s_d", "no end"),
    ('[path]\ntype = "line"\nstart = [1.2, 0, 0]\nend = [1.2, 1, 0]\n[reference]\ns_d = "profile"\nv_max = 0.1\n'
     'a_max = -1\n', "[reference] a_max", "> 0"),
]


@pytest.mark.parametrize("text, key, words", BAD)
def test_bad_input_names_file_and_key(tmp_path, text, key, words):
    f = write(tmp_path, text)
    with pytest.raises(ScenarioError) as info:
        s, label = load_scenario(f)
        build(s, label)
    msg = str(info.value)
    assert "\n" not in msg
    assert msg.startswith(f + ": "), msg
    if key:
        assert f": {key}:" in msg or f": {key}[" in msg, msg
    assert words in msg, msg


BAD_STARTS = [
    # not regular: r'(0) = 0
    ("[path]\ntype = \"parametric\"\nx = \"u**2\"\ny = \"u**3\"\nz = \"u**2\"\n", "[path]", "not regular"),
    # a line: kappa = 0 at the start
    ("[path]\ntype = \"parametric\"\nx = \"1 + 0*u\"\ny = \"u\"\nz = \"0.5*u\"\n", "[path]", "curvature"),
    # out of reach (l2 + l3 = 1.9 m)
    ("[path]\nradius = 5.0\n", "[initial] offset", "reach"),
    # outside the tube kappa |q| < 0.9
    ("[initial]\noffset = [2.0, 0.0]\n", "[initial] offset", "tube"),
    ("[reference]\ns_d = \"log(t)\"\n", "[reference] s_d", "not finite"),
    ("[initial]\ntheta = [0.0, 0.0, 0.0]\n", "[initial] theta", ""),
    # one entry per joint, checked against the built arm
    ("[controller]\nkd = [30.0, 40.0]\n", "[controller] kd", "needs 1 or 3 entries (the arm has 3 joints), got 2"),
    ("[initial]\ntheta = [0.1, 0.2, 0.3, 0.4]\n", "[initial] theta", "the arm has 3 joints"),
    ("[initial]\ndtheta = [0.0, 0.0]\n", "[initial] dtheta", "the arm has 3 joints"),
]


@pytest.mark.parametrize("text, key, words", BAD_STARTS)
def test_impossible_starts_are_bad_input(tmp_path, text, key, words):
    f = write(tmp_path, text)
    s, label = load_scenario(f)
    with pytest.raises(ScenarioError) as info:
        build(s, label)
    msg = str(info.value)
    assert msg.startswith(f + ": " + key), msg
    assert words in msg and "\n" not in msg, msg


def test_missing_file_and_unknown_name():
    with pytest.raises(ScenarioError, match="no such scenario file"):
        load_scenario("does/not/exist.toml")
    with pytest.raises(ScenarioError) as info:
        load_scenario("paper-linaer")
    listed = str(info.value).split("bundled: ")[1].split(", ")
    assert listed == sorted(p.stem for p in Path(pathfollow.scenario.__file__).parent.joinpath("bundled").glob("*.toml"))
    assert {"paper-linear", "line", "waypoints", "panda-helix"} <= set(listed)


def test_bad_set_syntax():
    with pytest.raises(ScenarioError, match="section.key=value"):
        load_scenario("paper-linear", ["controller.kp"])
    with pytest.raises(ScenarioError, match=r"\[controller\] kd"):
        load_scenario("paper-linear", ["controller.kd=-1"])


def test_set_reaches_a_key_of_a_table_in_a_section():
    """`--set plant.payload.mass=...` (a leaf's name, as rerun commands write it): the table is
    made where the scenario has none (its other keys at their defaults); deeper or through a
    number is one line naming the item."""
    s, _ = load_scenario("ur5-circle", ["plant.payload.mass=0.5"])
    assert s.plant.payload.mass == 0.5 and list(s.plant.payload.com) == [0.0, 0.0, 0.0]
    s, _ = load_scenario("ur5-circle", ["plant.payload.mass=0.5", "plant.payload.com=[0.0, 0.0, 0.1]"])
    assert list(s.plant.payload.com) == [0.0, 0.0, 0.1]
    with pytest.raises(ScenarioError, match=r"--set controller\.kp\.x=1: controller\.kp is not a table"):
        load_scenario("paper-linear", ["controller.kp.x=1"])
    with pytest.raises(ScenarioError, match="section.key=value"):
        load_scenario("paper-linear", ["plant.payload.com.x.y=1"])
    with pytest.raises(ScenarioError, match=r"\[plant\] payload"):
        load_scenario("ur5-circle", ["plant.payload.com=[0.0, 0.0, 0.1]"])  # a payload needs its mass


def test_a_start_from_joint_angles_projects_onto_the_path():
    s, label = load_scenario("paper-linear", ["initial.theta=[0.5, 0.0, 1.4]", "initial.s0=0.7"])
    built = build(s, label)
    theta, s0, u0 = built.state0.plant.theta, float(built.state0.s), float(built.state0.u)
    frame = built.loop.frame.curve.frenet(u0)
    p = np.asarray(built.loop.controller.model.fk(jnp.asarray(theta)))
    assert abs(float(frame.T @ (p - frame.r))) < 1e-12  # (7)
    assert s0 == pytest.approx(u0) and 0 < s0 < 2


def _points_scenario(tmp_path, csv_text, extra=""):
    (tmp_path / "seam.csv").write_text(csv_text)
    f = tmp_path / "points.toml"
    f.write_text(f'[path]\ntype = "points"\nfile = "seam.csv"\n{extra}')
    return str(f)


@pytest.mark.parametrize(("csv_text", "words"), [
    ("", "is empty"),
    ("a,b,c\n1,2,3\n", "must name the columns x, y, z"),
    ("x,y,z\n", "no points"),
    ("x,y,z\n1,2,3\n1,two,3\n", "line 3: x, y, z must be numbers"),
    ("x,y,z\n1,2,3\n1,nan,3\n", "line 3: x, y, z must be finite"),
    ("x,y,z\n1,2,3\n1,2,3\n2,2,3\n", "repeats"),
])
def test_a_bad_points_file_names_the_file_and_the_line(tmp_path, csv_text, words):
    from pathfollow.scenario import make_curve

    scenario, label = load_scenario(_points_scenario(tmp_path, csv_text))
    with pytest.raises(ScenarioError) as info:
        make_curve(scenario.path, label)
    msg = str(info.value)
    assert "\n" not in msg and "[path]" in msg and words in msg, msg
    assert csv_text == "" or "seam.csv" in msg or "repeats" in msg, msg


def test_a_points_file_is_read_relative_to_the_scenario_and_smoothed_within_tolerance(tmp_path):
    from pathfollow.scenario import make_curve

    u = np.linspace(0.0, 2.0, 40)
    rng = np.random.default_rng(0)
    pts = np.stack([0.5 + 0.3 * np.cos(u), 0.3 * np.sin(u), 0.2 + 0.05 * u], axis=1) + 2e-5 * rng.standard_normal((40, 3))
    text = "x,y,z,comment\n" + "".join(f"{float(a)!r},{float(b)!r},{float(c)!r},p{i}\n" for i, (a, b, c) in enumerate(pts))
    scenario, label = load_scenario(_points_scenario(tmp_path, text, "tolerance = 1e-4\n"))
    assert scenario.path.frame == "rotation-minimizing" and scenario.path.file == str(tmp_path / "seam.csv")
    curve = make_curve(scenario.path, label)
    lo, hi = curve.domain()
    dense = np.asarray(jax.vmap(curve.position)(jnp.linspace(lo, hi, 20001)))
    nearest = np.min(np.linalg.norm(pts[:, None, :] - dense[None, :, :], axis=2), axis=1)
    assert nearest.max() < 1e-4 + 1e-6
    with pytest.raises(ScenarioError, match=r"\[path\] file: .*no such file"):
        make_curve(scenario.path.model_copy(update={"file": str(tmp_path / "none.csv")}), label)


@pytest.mark.parametrize(("text", "key", "words"), [
    ("[plant]\ntorque_limit = [10, -1, 10]\n", "[plant] torque_limit", "> 0"),
    ("[plant]\ntorque_limit = [10, 10]\n", "[plant] torque_limit", "3 entries"),
    ('[plant]\ntorque_limit = "model"\n', "[plant] torque_limit", "effort limits"),
    ("[plant]\npayload = {mass = 1.0}\n", "[plant] payload", "mass_scale"),
    ("[plant]\npayload = {mass = -1.0}\n", "[plant] payload.mass", "greater than or equal to 0"),
    ("[plant]\nmass_scale = 0\n", "[plant] mass_scale", "> 0"),
    ('[plant]\nengine = "bullet"\n', "[plant] engine", "jax"),
    ("[plant]\ndamping = [1, -1, 0]\n", "[plant] damping", ">= 0"),
    ('[plant]\ndamping = "model"\n', "[plant] damping", "RTR has no joint damping"),
    ('[plant]\nengine = "mujoco"\ndamping = 0.1\n[control]\nperiod = 1e-3\n', "[plant] damping", "MuJoCo simulates"),
])
def test_bad_plant_keys_name_the_key(tmp_path, text, key, words):
    f = write(tmp_path, text)
    with pytest.raises(ScenarioError) as info:
        build(*load_scenario(f))
    msg = str(info.value)
    assert "\n" not in msg and f": {key}" in msg and words in msg, msg


def test_the_plant_can_differ_from_the_model():
    """[plant] mass_scale changes the simulated arm only; torque_limit is the plant's clip."""
    b = build(*load_scenario("paper-linear", ["plant.mass_scale=[1, 1.2, 0.8]", "plant.torque_limit=[100, 300, 50]"]))
    plant_arm, model = b.loop.plant.arm, b.loop.controller.model
    assert float(plant_arm.m2) == pytest.approx(1.2 * float(model.m2)) and float(plant_arm.m3) == pytest.approx(0.8 * float(model.m3))
    u = jnp.array([500.0, -500.0, 10.0])
    np.testing.assert_array_equal(np.asarray(b.loop.plant.actuate(u)), [100.0, -300.0, 10.0])


@pytest.mark.parametrize(("text", "words"), [
    ("[control]\nperiod = 0\n", "greater than 0"),
    ("[control]\nperiod = 400\n", "must not exceed t_end"),
    ("[control]\nperiod = 0.03\n", "multiple"),
    ('[control]\nperiod = 0.01\n[controller]\nformulation = "paper"\n', "mode switch"),
])
def test_bad_control_periods_name_the_key(tmp_path, text, words):
    f = write(tmp_path, text)
    with pytest.raises(ScenarioError) as info:
        build(*load_scenario(f))
    msg = str(info.value)
    assert "\n" not in msg and ": [control] period" in msg and words in msg, msg


def test_a_formula_evaluates_on_the_host_as_in_jax():
    """`Formula.numpy`: the same program with NumPy's functions (no JAX) agrees with JAX's to 1e-15."""
    f = parse_expression("0.3*cos(u) + exp(-u/4)*sqrt(abs(u)) - tan(u/7)**2 + log(2 + u*u)", "u")
    u = np.linspace(-3, 3, 13)
    np.testing.assert_allclose(f.numpy(u), np.asarray(f(jnp.asarray(u))), rtol=1e-15, atol=1e-15)
