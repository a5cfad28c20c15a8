"""Extension by a new class only (docs/design.md, "How to add an arm, a frame, a plant, a law").

A toy arm, a toy path frame and a toy plant, written here, outside the package, are registered
through the public registries (`robots.register`, `geometry.register_frame`, `plants.register`),
and a scenario that names them is validated, run (Python API and the CLI in process), swept
(two cases) and tuned (one step) - with no edit to any file under src/."""

from __future__ import annotations

import json
from typing import ClassVar

import jax.numpy as jnp
import numpy as np
import pytest
from jaxtyping import Array, Float
from typer.testing import CliRunner

import pathfollow
from pathfollow import geometry, plants, robots
from pathfollow.cli import app
from pathfollow.geometry import AbstractCurve, AbstractPathFrame, PathPoint
from pathfollow.plants import AbstractPlant, JointState
from pathfollow.robots import AbstractArm
from pathfollow.scenario import ScenarioError, build, load_scenario

# -- the toy arm: a gantry, three prismatic joints along x, y, z, closed-form dynamics -----------


class Gantry(AbstractArm):
    """Carriage 1 moves along x and carries carriages 2 (along y) and 3 (along z), each of mass
    `mass` [kg]: M = diag(3m, 2m, m), C = 0, D = (0, 0, m g); p = base + theta."""

    mass: Float[Array, ""]
    g: Float[Array, ""]
    base: Float[Array, "3"]

    @property
    def n_joints(self) -> int:
        return 3

    def fk(self, theta):
        return self.base + theta

    def jacobian(self, theta):
        return jnp.eye(3) + 0.0 * theta[0]

    def mass_matrix(self, theta):
        return jnp.diag(self.mass * jnp.array([3.0, 2.0, 1.0])) + 0.0 * theta[0]

    def coriolis(self, theta, dtheta):
        return jnp.zeros((3, 3)) + 0.0 * theta[0]

    def gravity(self, theta):
        return jnp.array([0.0, 0.0, 1.0]) * self.mass * self.g + 0.0 * theta[0]

    def singularity_margin(self, theta):
        return jnp.asarray(1.0) + 0.0 * theta[0]

    def inverse_kinematics(self, p, elbow="up"):
        return jnp.asarray(p, dtype=float) - self.base, jnp.asarray(True)


def make_gantry(mass, g, base=(0.0, 0.0, 0.0)):
    return Gantry(mass=jnp.asarray(float(mass)), g=jnp.asarray(float(g)), base=jnp.asarray(base, dtype=float))


# -- the toy frame: the Frenet frame turned about T by a fixed angle -----------------------------


class TiltedFrenet(AbstractPathFrame):
    """N1 = cos(a) N + sin(a) B, N2 = -sin(a) N + cos(a) B: an adapted frame with k1 = kappa cos a,
    k2 = -kappa sin a, w = tau (a = 0: Frenet)."""

    name: ClassVar[str] = "toy"
    curve: AbstractCurve
    tube: Float[Array, ""]
    angle: Float[Array, ""]

    def point(self, u, state=None) -> PathPoint:
        f = self.curve.frenet(u)
        c, s = jnp.cos(self.angle), jnp.sin(self.angle)
        return PathPoint(r=f.r, T=f.T, N1=c * f.N + s * f.B, N2=-s * f.N + c * f.B, k1=f.kappa * c,
                         k2=-f.kappa * s, w=f.tau, speed=f.speed)


def make_tilted(curve, tube, u0, kappa_min, angle):
    return TiltedFrenet(curve=curve, tube=tube, angle=jnp.asarray(float(angle)))


# -- the toy plant: the arm's own dynamics behind actuators of a given efficiency -----------------


class WeakActuators(AbstractPlant):
    """The arm's rigid-body dynamics (1) receiving `efficiency` times the commanded torque."""

    arm: AbstractArm
    efficiency: Float[Array, ""]
    torque_limit: Float[Array, " n"] | None = None

    @property
    def n_joints(self) -> int:
        return self.arm.n_joints

    def init(self, theta, dtheta):
        return JointState(theta=theta, dtheta=dtheta)

    def measure(self, state):
        return state.theta, state.dtheta

    def actuate(self, torque):
        return torque if self.torque_limit is None else jnp.clip(torque, -self.torque_limit, self.torque_limit)

    def vector_field(self, t, state, torque):
        ddtheta = self.arm.forward_dynamics(state.theta, state.dtheta, self.efficiency * torque)
        return JointState(theta=state.dtheta, dtheta=ddtheta)


def make_weak(arm, *, torque_limit, efficiency, **_):
    return WeakActuators(arm=arm, efficiency=jnp.asarray(float(efficiency)), torque_limit=torque_limit)


SCENARIO = """
name = "toy"
description = "a gantry, a tilted Frenet frame and weak actuators, all registered from outside the package"

[robot]
model = "toy"
mass = 2.0

[path]
type = "helix"
radius = 0.5
rise = 0.3
frame = "toy"
angle = 0.3

[plant]
engine = "toy"
efficiency = 0.98

[controller]
kp = 1.0
kd = 200.0

[initial]
offset = [0.05, 0.02]

[simulation]
t_end = 2.0
output_dt = 0.1
"""


@pytest.fixture(scope="module")
def toy(tmp_path_factory):
    """The three registrations (undone afterwards) and the scenario file naming them."""
    robots.register("toy", make_gantry, keys=("mass", "base"), defaults={"g": robots.GRAVITY}, required=("mass",),
                    doc="a three-axis gantry")
    geometry.register_frame("toy", make_tilted, defaults={"angle": 0.0}, doc="the Frenet frame turned about T")
    plants.register("toy", make_weak, defaults={"efficiency": 1.0}, doc="actuators of a given efficiency")
    path = tmp_path_factory.mktemp("toy") / "toy.toml"
    path.write_text(SCENARIO, encoding="utf-8")
    yield str(path)
    robots.ARMS.unregister("toy")
    geometry.FRAMES.unregister("toy")
    plants.PLANTS.unregister("toy")


def test_the_schema_accepts_registered_names_and_their_keys(toy):
    scenario, _ = load_scenario(toy)
    assert (scenario.robot.model, scenario.path.frame, scenario.plant.engine) == ("toy", "toy", "toy")
    # the kinds' own keys, their defaults filled in (g is a schema key the toy arm takes)
    assert scenario.robot.model_extra == {"mass": 2.0} and scenario.robot.g == robots.GRAVITY
    assert scenario.path.model_extra == {"angle": 0.3} and scenario.plant.model_extra == {"efficiency": 0.98}
    built = build(scenario, "toy")
    assert isinstance(built.loop.controller.model, Gantry) and isinstance(built.loop.frame, TiltedFrenet)
    assert isinstance(built.loop.plant, WeakActuators) and float(built.loop.plant.efficiency) == 0.98


@pytest.mark.parametrize("override, key, words", [
    ("robot.model=nope", "[robot] model", "'toy'"),  # the valid names list the registered ones
    ("path.frame=nope", "[path] frame", "'toy'"),
    ("plant.engine=nope", "[plant] engine", "'toy'"),
    ("robot.masss=1", "[robot] masss", "unknown key; valid here:"),
    ("robot.l2=1", "[robot] l2", 'not used with model = "toy"'),
    ("robot.mass=inf", "[robot] mass", "finite"),
    ("path.normal=[0, 0, 1]", "[path] normal", 'only with frame = "rotation-minimizing"'),
    ("plant.timestep=1e-3", "[plant] timestep", 'only with engine = "mujoco"'),
])
def test_bad_keys_of_registered_kinds_are_one_line_errors(toy, override, key, words):
    with pytest.raises(ScenarioError) as err:
        load_scenario(toy, [override])
    assert err.value.key == key and words in err.value.message and "\n" not in str(err.value)


def test_the_required_key_of_a_registered_arm(toy, tmp_path):
    text = SCENARIO.replace("mass = 2.0\n", "")
    path = tmp_path / "no-mass.toml"
    path.write_text(text, encoding="utf-8")
    with pytest.raises(ScenarioError, match=r"\[robot\] mass: model = \"toy\" needs mass"):
        load_scenario(str(path))


def test_run_through_the_api_and_the_cli(toy, tmp_path):
    scenario, label = load_scenario(toy)
    result = build(scenario, label).simulate()
    assert result.status == "done"
    out = tmp_path / "run"
    res = CliRunner().invoke(app, ["run", toy, "--out", str(out)])
    assert res.exit_code == 0, res.output
    assert "view.html not written" not in res.output and (out / "view.html").stat().st_size > 10_000  # its tool shown
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "done"
    rows = np.genfromtxt(out / "trajectory.csv", delimiter=",", names=True)
    e = np.hypot(rows["e_2"], rows["e_3"])
    assert e[-1] < 0.5 * e[0]  # the law (36)-(37) pulls the gantry onto the path in the tilted frame
    resolved = (out / "scenario.toml").read_text()
    assert 'model = "toy"' in resolved and "angle = 0.3" in resolved and "efficiency = 0.98" in resolved


def test_a_two_case_sweep(toy):
    table = pathfollow.sweep.run_sweep(toy, {"controller.kp[0]": [0.5, 1.0]}, chunk_size=2)
    assert len(table["status"]) == 2 and list(table["status"]) == ["done", "done"]


def test_one_tune_step(toy):
    result = pathfollow.tune(toy, ["controller.kp=0.5:2"], iterations=1)
    assert result.scenario.robot.model == "toy" and len(result.history["controller.kp"]) >= 1


def test_a_set_of_the_kind_clears_the_old_kinds_own_keys(toy):
    """`--set robot.model=rtr` on the toy scenario drops the toy arm's own `mass` (as it drops a
    file arm's keys), and `--set path.frame=frenet` the toy frame's `angle`; a key the new kind
    takes too is kept."""
    scenario, _ = load_scenario(toy, ["robot.model=rtr", "path.frame=frenet", "plant.engine=jax"])
    assert scenario.robot.model == "rtr" and not scenario.robot.model_extra
    assert scenario.path.frame == "frenet" and not scenario.path.model_extra
    assert scenario.plant.engine == "jax" and not scenario.plant.model_extra
