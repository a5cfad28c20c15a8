"""The kinds a scenario chooses from - `[robot] model` (`ARMS`), `[path] frame` (`FRAMES`),
`[plant] engine` (`PLANTS`) - with the built-in ones declared here: their names, keys, defaults
and options, and their factories by name (`Lazy`: imported when a scenario is built). A leaf
module, importing no layer, so that the scenario's schema validates a file without JAX (a
bad-input error or `--help` in a fraction of a second, issue 21). The layers re-export the
registries (`robots.ARMS`, `geometry.FRAMES`, `plants.PLANTS`) and their `register` functions,
and hold the factories (`robots/_registry.py`, `geometry/_registry.py`, `plants/_registry.py`).

Also the paper's RTR numbers (section 5) and gravity, written once: the RTR's defaults, the
schema's, the MJCF model's and the report's."""

from __future__ import annotations

import importlib

from ._registry import Registry

#: gravitational acceleration [m/s^2] (along -z) of the RTR and a DH table
GRAVITY = 9.81
#: the paper's RTR (section 5): link lengths l2, l3 [m], masses m2, m3 [kg], gravity g [m/s^2]
PAPER_RTR = {"l2": 0.9, "l3": 1.0, "m2": 20.0, "m3": 20.0, "g": GRAVITY}


class Lazy:
    """A factory known by its module and name, imported on its first call."""

    def __init__(self, module: str, name: str):
        self.module, self.name, self._fn = module, name, None

    def __call__(self, *args, **kwargs):
        if self._fn is None:
            self._fn = getattr(importlib.import_module(self.module), self.name)
        return self._fn(*args, **kwargs)

    def __repr__(self) -> str:
        return f"{self.module}.{self.name}"


#: `[robot] model` -> its kind
ARMS = Registry("robot.model")
#: `[path] frame` -> its kind
FRAMES = Registry("path.frame")
#: `[plant] engine` -> its kind
PLANTS = Registry("plant.engine")

_ARM = "pathfollow.robots._registry"
_NOT_ON_FILES = {"tool_rotation": "not used with model = \"{}\" (a DH table's; an arm file's tool has its end_effector's "
                                  "axes: name a link, body or site with the tool's)"}
ARMS.register("rtr", Lazy(_ARM, "_rtr"), defaults={"variant": "physical", **PAPER_RTR}, doc="the paper's RTR (section 5)")
for _kind, _what in (("urdf", "URDF"), ("mjcf", "MJCF")):
    ARMS.register(_kind, Lazy(_ARM, f"_{_kind}"), keys=("tool_offset", "locked"), defaults={"balance_inertia": False},
                  required=("file", "end_effector"), doc=f"an arm from a {_what} file",
                  refuses={k: v.format(_kind) for k, v in _NOT_ON_FILES.items()})
ARMS.register("dh", Lazy(_ARM, "_dh"), keys=("tool_offset", "tool_rotation"),
              defaults={"convention": "standard", "g": GRAVITY}, required=("joints",),
              doc="an arm from a Denavit-Hartenberg table")
for _name in ("panda", "ur5", "xarm7"):
    ARMS.register(_name, Lazy(_ARM, f"_{_name}"), keys=("tool_offset",), doc=f"the bundled {_name}")
ARMS.register("tiago", Lazy(_ARM, "_tiago"), keys=("tool_offset",),
              doc='the bundled TIAGo\'s torso and arm (8 joints); on its wheels with base = "differential-drive"')

_FRAME = "pathfollow.geometry._registry"
FRAMES.register("frenet", Lazy(_FRAME, "_frenet"), doc="the Serret-Frenet frame (3)-(6), the paper's")
FRAMES.register("rotation-minimizing", Lazy(_FRAME, "_rotation_minimizing"), keys=("normal",),
                doc="the rotation-minimizing frame, transported (exists where kappa = 0)")

_PLANT = "pathfollow.plants._registry"
PLANTS.register("jax", Lazy(_PLANT, "_rigid_body"), keys=("damping",), doc="the arm's own equations of motion (1)")
PLANTS.register("mujoco", Lazy(_PLANT, "_mujoco"), keys=("timestep", "integrator"), defaults={"integrator": "RK4"},
                batched=False, sampled=True, doc="the arm's file simulated by MuJoCo (a mobile base: on its wheels, on a floor)",
                refuses={"damping": 'MuJoCo simulates the arm file\'s own joint damping; "damping" is for engine = "jax"'})
