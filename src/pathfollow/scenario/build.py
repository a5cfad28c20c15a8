"""From a validated Scenario to the objects of the lower layers: curve, arm, reference,
controllers, closed loop, limits and the checked initial state."""

from __future__ import annotations

import dataclasses

import jax.numpy as jnp
import numpy as np

from ..control import DynamicController, Expression, KinematicController, Quadratic, Reference
from ..geometry import Curve, Helix, ParametricCurve
from ..robots import RTR
from ..simulation import ClosedLoop, InitialStateError, Limits, initial_state
from .expressions import parse_expression
from .load import ScenarioError
from .schema import Scenario


@dataclasses.dataclass
class Built:
    """Everything `simulate` needs, built from one scenario."""

    scenario: Scenario
    loop: ClosedLoop
    y0: np.ndarray
    limits: Limits

    def simulate_kwargs(self) -> dict:
        sim = self.scenario.simulation
        return dict(
            t_end=sim.t_end, output_dt=sim.output_dt, rtol=sim.rtol, atol=sim.atol, limits=self.limits,
            max_steps=sim.max_steps, near_path=self.scenario.controller.near_path,
        )


def _num(x) -> jnp.ndarray:
    """Numbers enter the modules as arrays, so that scenarios differing only in numbers share
    one compiled solve (Python floats would be compile-time constants)."""
    return jnp.asarray(float(x))


def make_curve(path) -> Curve:
    if path.type == "helix":
        return Helix(radius=_num(path.radius), rise=_num(path.rise))
    return ParametricCurve(
        x=parse_expression(path.x, "u"), y=parse_expression(path.y, "u"), z=parse_expression(path.z, "u")
    )


def make_reference(ref) -> Reference:
    if ref.s_d == "linear":
        # as a quadratic with c2 = 0, so that linear and quadratic cases batch together
        s_d = Quadratic(c0=_num(0.0), c1=_num(ref.rate), c2=_num(0.0))
    elif ref.s_d == "quadratic":
        s_d = Quadratic(c0=_num(ref.c0), c1=_num(ref.c1), c2=_num(ref.c2))
    else:
        s_d = Expression(function=parse_expression(ref.s_d, "t"), text=ref.s_d)
    return Reference(s_d=s_d, q2d=_num(ref.q2d), q3d=_num(ref.q3d))


def build(scenario: Scenario, label: str) -> Built:
    """Raises ScenarioError (naming `label` and the key) for starts that cannot be simulated."""
    rb = scenario.robot
    arm = RTR(variant=rb.variant, l2=_num(rb.l2), l3=_num(rb.l3), m2=_num(rb.m2), m3=_num(rb.m3), g=_num(rb.g))
    curve = make_curve(scenario.path)
    reference = make_reference(scenario.reference)
    sim = scenario.simulation
    for t in (0.0, sim.t_end):
        xi, dxi = reference.xi_d_and_rate(t)
        if not (np.all(np.isfinite(np.asarray(xi))) and np.all(np.isfinite(np.asarray(dxi)))):
            raise ScenarioError(label, "[reference] s_d", f"s_d or its rate is not finite at t = {t:g} s")
    ctl = scenario.controller
    limits = Limits(
        singular_margin=_num(sim.singular_margin),
        tube=_num(sim.tube),
        kappa_min=_num(sim.kappa_min),
        q2_switch=_num(ctl.q2_switch),
    )
    kinematic = KinematicController(
        arm=arm, curve=curve, reference=reference, kp=jnp.asarray(ctl.kp), formulation=ctl.formulation
    )
    model = arm if ctl.model_variant in (None, rb.variant) else dataclasses.replace(arm, variant=ctl.model_variant)
    loop = ClosedLoop(plant=arm, controller=DynamicController(kinematic=kinematic, model=model, kd=jnp.asarray(ctl.kd)))
    ini = scenario.initial
    u0 = scenario.path.u0 if scenario.path.type == "parametric" else 0.0
    try:
        r0 = np.asarray(curve.position(jnp.asarray(u0)))
        if not np.all(np.isfinite(r0)):
            raise InitialStateError("path", f"r(u) is not finite at u0 = {u0:g}")
        y0 = initial_state(
            curve,
            arm,
            s0=ini.s0,
            u0=u0,
            offset=ini.offset,
            theta=ini.theta,
            dtheta=ini.dtheta,
            elbow=ini.elbow,
            limits=limits,
        )
    except InitialStateError as err:
        section, _, key = err.key.partition(".")
        raise ScenarioError(label, f"[{section}]" + (f" {key}" if key else ""), str(err)) from None
    if not np.all(np.isfinite(y0)):
        raise ScenarioError(label, "[initial]", "the initial state is not finite")
    return Built(scenario=scenario, loop=loop, y0=y0, limits=limits)
