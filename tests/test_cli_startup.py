"""Issue 21: the command line's help, `pathfollow scenarios` and a bad-input error do not import
JAX (nor the layers that compute, nor matplotlib): each runs in a fresh process and the test
reads that process's sys.modules (not its timing). And every numeric use still has 64-bit floats:
the rule of pathfollow/_jax.py, checked on every module, and in fresh processes."""

import ast
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1] / "src" / "pathfollow"
#: what a cheap command must not import
HEAVY = ("jax", "jaxlib", "equinox", "diffrax", "optimistix", "lineax", "jaxtyping", "matplotlib", "mujoco", "scipy",
         "pyarrow", "dask", "pinocchio")
#: pathfollow's layers that compute, and the parts of the others that do
NUMERIC = ("geometry", "robots", "plants", "control", "simulation", "io", "plots", "view", "paper", "studies", "tuning",
           "scenario._build", "sweep._run", "_jax")
#: the scenario schema and its loader (pydantic models, 0.2 s): only where a scenario is read
SCHEMA = ("scenario._schema", "scenario._load")
#: JAX and the libraries on it: a module importing one at its top computes with JAX
JAX_FAMILY = {"jax", "jaxlib", "equinox", "diffrax", "optimistix", "lineax", "jaxtyping"}

_COMMAND = """
import json, sys
args, report = json.loads(sys.argv[1]), sys.argv[2]
code = None
try:
    from pathfollow.cli import app
    app(args, prog_name="pathfollow")
except SystemExit as exit:
    code = exit.code
heavy = sorted(m for m in json.loads(sys.argv[3]) if m in sys.modules)
layers = sorted(m for m in json.loads(sys.argv[4]) if "pathfollow." + m in sys.modules)
with open(report, "w") as f:
    json.dump({"code": code, "heavy": heavy, "layers": layers}, f)
"""


def _command(args, tmp_path, env=None, layers=NUMERIC):
    report = tmp_path / "report.json"
    res = subprocess.run([sys.executable, "-c", _COMMAND, json.dumps(args), str(report), json.dumps(HEAVY),
                          json.dumps(layers)], capture_output=True, text=True, timeout=120, env=env)
    assert report.exists(), res.stderr
    return json.loads(report.read_text()), res


def _subcommands():
    from pathfollow.cli import app

    return [c.name or c.callback.__name__ for c in app.registered_commands]


@pytest.mark.parametrize("args", [["--help"], ["--version"], ["scenarios"], ["scenarios", "paper-linear"],
                                  *([name, "--help"] for name in _subcommands())],
                         ids=lambda a: " ".join(a))
def test_help_and_scenarios_import_no_jax(tmp_path, args):
    """Neither JAX, nor the layers that compute, nor the scenario schema (the --grid help's key list,
    scenario._numbers, is declared without it)."""
    report, res = _command(args, tmp_path, layers=NUMERIC + SCHEMA)
    assert report["code"] in (0, None), res.stderr
    assert res.stdout.strip()
    assert report["heavy"] == [] and report["layers"] == [], f"pathfollow {' '.join(args)} imported {report}"


BAD = 'name = "bad"\n[robot]\nnosuch = 1\n'


@pytest.mark.parametrize("args, words", [
    (["run", "nosuch", "--out", "OUT"], "nosuch: no such file or bundled scenario"),
    (["run", "BAD", "--out", "OUT"], "[robot] nosuch: unknown key"),
    (["run", "paper-linear", "--out", "OUT", "--set", "reference.s_d='foo(t)'"], "[reference] s_d: a call to 'foo' is not allowed"),
    (["run", "paper-linear", "--out", "OUT", "--set", "controller.kd=-1"], "[controller] kd"),
    (["scenarios", "nosuch"], "no such bundled scenario"),
    (["sweep", "BAD", "--out", "OUT", "--grid", "controller.kp=0.1:0.2:3"], "[robot] nosuch: unknown key"),
    (["sweep", "paper-linear", "--out", "OUT", "--grid", "controller.nosuch=1"], "--grid"),
    (["tune", "BAD", "--out", "OUT", "--param", "controller.kp"], "[robot] nosuch: unknown key"),
    (["view", "OUT"], "no such directory"),
], ids=["no such scenario", "unknown key", "bad formula", "bad value", "no such bundled", "sweep: unknown key",
        "sweep: bad grid", "tune: unknown key", "view: no folder"])
def test_bad_input_imports_no_jax(tmp_path, args, words):
    (tmp_path / "bad.toml").write_text(BAD)
    args = [{"OUT": str(tmp_path / "out"), "BAD": str(tmp_path / "bad.toml")}.get(a, a) for a in args]
    report, res = _command(args, tmp_path)
    assert report["code"] == 2, res.stderr
    assert res.stderr.startswith("error: ") and words in res.stderr, res.stderr
    assert not (tmp_path / "out").exists()
    light = {"view"} if args[0] == "view" else set()  # the view layer's package: its folder check, no JAX
    assert report["heavy"] == [] and set(report["layers"]) <= light, f"pathfollow {' '.join(args)} imported {report}"


def test_the_compilation_cache_is_set_for_a_jax_imported_later(tmp_path):
    """The command line's cache settings (cli/_cache.py) reach JAX though it is imported after them."""
    code = ("import sys; from pathfollow.cli._cache import enable_compilation_cache; path = enable_compilation_cache(); "
            "assert 'jax' not in sys.modules; import jax; c = jax.config; "
            "print(path, c.jax_compilation_cache_dir, c.jax_persistent_cache_min_compile_time_secs, "
            "c.jax_persistent_cache_min_entry_size_bytes)")
    env = {k: v for k, v in os.environ.items() if not k.startswith(("JAX_", "PATHFOLLOW_"))}
    env["PATHFOLLOW_CACHE_DIR"] = str(tmp_path / "cache")
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120, env=env)
    assert res.stdout.split() == [str(tmp_path / "cache")] * 2 + ["0.0", "0"], res.stderr


@pytest.mark.parametrize("entry", ["import pathfollow.geometry", "from pathfollow.scenario import build",
                                   "from pathfollow.sweep import run_sweep", "import pathfollow.robots"])
def test_every_numeric_entry_computes_in_64_bits(entry):
    """The first import of JAX by pathfollow enables x64, before JAX starts its backend with
    pathfollow's XLA flags (pathfollow/_xla.py)."""
    code = (f"import os; {entry}; import jax, jax.numpy as jnp; from pathfollow import _xla; "
            "flags = os.environ.get('XLA_FLAGS', ''); "
            "print(jax.config.jax_enable_x64, jnp.ones(1).dtype, jnp.asarray(0.1).dtype, "
            "all((f'{k}={v}' in flags) == on for (k, v), on in zip(_xla.FLAGS.items(), _xla.set_cpu_flags().values())))")
    env = {k: v for k, v in os.environ.items() if k not in ("XLA_FLAGS", "JAX_ENABLE_X64")}
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300, env=env)
    assert res.stdout.split() == ["True", "float64", "float64", "True"], res.stderr


def _top_imports(tree: ast.Module):
    """(module names imported, relative ImportFrom nodes) at module level, outside `if TYPE_CHECKING:`."""
    names, relative = set(), []
    for node in tree.body:
        if isinstance(node, ast.Import):
            names |= {a.name.split(".")[0] for a in node.names}
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                relative.append(node)
            else:
                names.add(node.module.split(".")[0])
    return names, relative


def _imports_jax_module(tree: ast.Module) -> bool:
    return any(isinstance(node, ast.ImportFrom) and node.level == 2 and node.module is None
               and any(a.name == "_jax" for a in node.names) for node in ast.walk(tree))


def test_every_module_that_computes_gets_64_bits_first():
    """pathfollow/_jax.py's rule: a module that imports JAX (or a library on it) at its top is in a
    layer whose __init__ imports _jax before anything else, or in a layer whose cheap part stays free
    of JAX: then the layer's `__getattr__` imports _jax before it, and none of the modules its
    __init__ imports (they, and what they import of the layer, at their top) imports JAX."""
    assert "jax" not in _top_imports(ast.parse((SRC / "__init__.py").read_text()))[0]
    for init in sorted(SRC.glob("*/__init__.py")):
        layer = init.parent
        tree = ast.parse(init.read_text())
        modules = {p.stem: ast.parse(p.read_text()) for p in layer.glob("_*.py") if p.name != "__init__.py"}
        computing = {m for m, t in modules.items() if _top_imports(t)[0] & JAX_FAMILY}
        first = next((n for n in tree.body if isinstance(n, ast.Import | ast.ImportFrom)
                      and not (isinstance(n, ast.ImportFrom) and n.module in ("__future__", "typing"))), None)
        if isinstance(first, ast.ImportFrom) and first.level == 2 and [a.name for a in first.names] == ["_jax"]:
            continue  # the whole layer computes in 64 bits
        eager, todo = set(), [tree]
        while todo:
            for node in _top_imports(todo.pop())[1]:
                if node.level == 1 and node.module in modules and node.module not in eager:
                    eager.add(node.module)
                    todo.append(modules[node.module])
        assert not eager & computing, f"{layer.name}/__init__.py imports {sorted(eager & computing)} (JAX) before _jax"
        if computing:
            getattr_ = next((n for n in tree.body if isinstance(n, ast.FunctionDef) and n.name == "__getattr__"), None)
            assert getattr_ is not None and _imports_jax_module(getattr_), \
                f"{layer.name}: {sorted(computing)} import JAX, but nothing imports _jax before them"


def test_python_dash_m_pathfollow_is_the_command():
    """`python -m pathfollow ...` runs the command line (src/pathfollow/__main__.py), as `pathfollow ...`."""
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(SRC.parent), os.environ.get("PYTHONPATH", "")])}
    done = subprocess.run([sys.executable, "-m", "pathfollow", "--version"], capture_output=True, text=True, env=env,
                          timeout=120)
    assert done.returncode == 0 and done.stdout.startswith("pathfollow "), done.stderr
