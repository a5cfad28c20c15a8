"""The plants a scenario's `[plant] engine` names: `PLANTS`, filled with the built-in ones, and
`register` for new ones (docs/design.md, "A plant"; tests/test_extension.py).

A factory is called as `factory(arm, *, model, torque_limit, mass_scale, payload, period,
substeps, **keys)`: `arm` is the plant's arm (the robot's with `[plant] mass_scale` and
`payload` applied: a model error the controller does not know), `model` the robot's arm as
built, `torque_limit` an array per joint or None, `mass_scale` (a list per joint) and `payload`
((mass, com)) as given or None, `period` and `substeps` the [control] section's; then the
[plant] keys its kind takes. It returns an `AbstractPlant`; a ValueError "key: message" is bad
input naming that key. Options: `batched` (default True: a JAX plant that a sweep vmaps and
tune differentiates) and `sampled` (default False: True for an engine that integrates itself
and needs [control] period and its own driver, like MuJoCo)."""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any

from .._kinds import PLANTS
from .._registry import Kind
from ..robots import RTR, DifferentialDrive, TreeArm
from ._mujoco import MuJoCoPlant
from ._plant import AbstractPlant
from ._rigid_body import RigidBodyPlant
from ._wheeled import WheeledMuJoCoPlant


def register(name: str, factory: Callable[..., AbstractPlant], *, keys=(), defaults: Mapping[str, Any] | None = None,
             required=(), doc: str = "", replace: bool = False, batched: bool = True, sampled: bool = False) -> Kind:
    """Make `[plant] engine = name` build `factory(arm, model=, torque_limit=, mass_scale=,
    payload=, period=, substeps=, **keys)`; `keys`, `defaults`, `required` as for
    `robots.register`; `batched`, `sampled` as in the module's docstring."""
    return PLANTS.register(name, factory, keys=keys, defaults=defaults, required=required, doc=doc, replace=replace,
                           batched=batched, sampled=sampled)


def _rigid_body(arm, *, torque_limit, damping=None, **_):
    return RigidBodyPlant(arm, torque_limit=torque_limit, damping=damping)


def _mujoco(arm, *, model, torque_limit, mass_scale, payload, period, substeps, timestep, integrator, **_):
    """The file the robot's arm was read from (`model.source`; the RTR: robots/models/rtr.xml)
    in MuJoCo, the payload and mass scale edited into MuJoCo's model."""
    options = dict(timestep=timestep, integrator=integrator, torque_limit=torque_limit)
    if isinstance(model, DifferentialDrive):  # the base on its wheels, on a floor (the plant's arm: its model errors)
        plant = WheeledMuJoCoPlant.of_drive(arm, **options)
        try:
            plant.steps(period)
        except ValueError:
            raise ValueError(f"timestep: must divide [control] period = {period:g} s into whole steps (e.g. "
                             f"{period / substeps:g} s)") from None
        plant.compile()
        return plant
    if isinstance(model, RTR):
        if model.variant != "physical":
            raise ValueError('"mujoco" simulates the physical RTR (robots/models/rtr.xml); the printed (41) has no '
                             'physical counterpart: use robot.variant = "physical" (controller.model_variant = "paper" '
                             'for a model with the printed (41))')
        plant = MuJoCoPlant.rtr(model, **options)
    elif model.source is None or not isinstance(model, TreeArm):
        what = "a DH table" if isinstance(model, TreeArm) else f"the arm {type(model).__name__}"
        raise ValueError(f'{what} has no file for MuJoCo to simulate: write the arm as a URDF or MJCF (robot.model = '
                         '"urdf" or "mjcf"), or use engine = "jax"')
    else:
        plant = MuJoCoPlant.of_arm(model, model.source.file, kind=model.source.kind, locked=dict(model.source.locked),
                                   balance_inertia=model.source.balance_inertia, **options)
    if mass_scale is not None:
        plant = plant.with_mass_scale(mass_scale)
    if payload is not None:
        plant = plant.with_payload(*payload)
    try:
        plant.steps(period)
    except ValueError:
        raise ValueError(f"timestep: must divide [control] period = {period:g} s into whole steps (e.g. "
                         f"{period / substeps:g} s)") from None
    plant.compile()  # a file MuJoCo cannot simulate is bad input (an ArmFileError)
    return plant


# the built-in kinds are declared, with these factories by name, in pathfollow/_kinds.py
