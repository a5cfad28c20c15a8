"""The closed loop: plant (1) driven by the dynamic controller (37), which realises the kinematic
controller (36); the foot point (s, u) moves with the consistent path kinematics of the
controller's frame. One function, `signals`, computes every derived quantity of an instant in
named stages (kinematics -> velocities -> actuation -> energy); the vector field (stages 1-3),
the sampled output, the events (stage 1) and the metrics all read it."""

from __future__ import annotations

import functools
from collections.abc import Callable

import equinox as eqx
import jax.numpy as jnp
from jaxtyping import Array, Float

from ..control import AbstractDynamicController, FreeOrientation, stiffness
from ..geometry import AbstractPathFrame, PathPoint
from ..plants import AbstractPlant
from ._state import LoopState


class Kinematics(eqx.Module):
    """Stage 1, positions: measured joints, the frame at the foot point, the end-effector p and
    its offsets q = Q^T (p - r). The events read this stage only."""

    theta: Float[Array, " n"]
    dtheta: Float[Array, " n"]
    point: PathPoint
    p: Float[Array, "3"]
    q: Float[Array, "3"]


class Signals(eqx.Module):
    """Everything derived at one instant (SI units, the paper's symbols). `torque` is what the
    plant receives (after `AbstractPlant.actuate`); V is the Lyapunov function (39) with the
    controller's model, dV_expected = -e'^T K_d e' its rate by (40)."""

    kinematics: Kinematics
    s_d: Float[Array, ""]
    e: Float[Array, "3"]
    ds: Float[Array, ""]
    du: Float[Array, ""]
    dframe: object  # the frame state's rate (None for a pointwise frame)
    theta_dot_ref: Float[Array, " n"]
    theta_ddot_ref: Float[Array, " n"]
    torque: Float[Array, " n"]
    V: Float[Array, ""]
    dV_expected: Float[Array, ""]
    tube: Float[Array, ""]
    singularity_margin: Float[Array, ""]
    w_nullspace: Float[Array, ""]
    frame_observables: dict
    e_rot: Float[Array, ""] | None  # the tool's orientation error |e_R| [rad] (None: no orientation task)
    saturated: Array | None  # per joint: the plant received less than commanded (None: no torque limit)
    # the model's own signals (a mobile base's pose, speeds, constraint residual): values in the order of the names
    model_observables: tuple = ()
    model_observable_names: tuple[str, ...] = eqx.field(static=True, default=())


class ClosedLoop(eqx.Module):
    """`plant` is the simulated arm; `controller` carries its own model of the arm and the path
    frame. V, the singularity margin, the tube and the path rates are computed from measured
    theta, theta' with the controller's model - never from the plant's internals."""

    plant: AbstractPlant
    controller: AbstractDynamicController

    @property
    def n(self) -> int:
        return self.plant.n_joints

    @property
    def frame(self) -> AbstractPathFrame:
        return self.controller.kinematic.frame

    # -- the stages -------------------------------------------------------------------------------
    def kinematics(self, state: LoopState) -> Kinematics:
        """Stage 1: positions."""
        theta, dtheta = self.plant.measure(state.plant)
        model, frame = self.controller.model, self.frame
        point = frame.point(state.u, state.frame)
        p = model.fk(theta)
        return Kinematics(theta=theta, dtheta=dtheta, point=point, p=p, q=frame.offsets(point, p))

    def velocities(self, k: Kinematics, state: LoopState, t=None):
        """Stage 2: (s', u', frame state') of the foot point: from the measured joint velocities
        (the orthogonal projection), or by its own law at time t (a free foot point)."""
        kin = self.controller.kinematic
        ds, du = kin.foot_rates(t, state.s, k.point, k.q, self.controller.model.jacobian(k.theta) @ k.dtheta)
        return ds, du, self.frame.state_rate(k.point, state.frame, du)

    def actuation(self, t, state: LoopState):
        """Stages 1-3: positions; velocities (the foot point's rates from the measured joint
        velocities); actuation ((36) differentiated along the motion, then (37), then what the
        plant receives). Returns (kinematics, (s', u', frame state'), theta'_ref, theta''_ref, torque)."""
        k = self.kinematics(state)
        ctrl = self.controller
        rates = self.velocities(k, state, t)
        ref, dref = ctrl.reference(t, k.theta, k.dtheta, state.s, state.u, state.frame, rates)
        torque = self.plant.actuate(ctrl.law(k.theta, k.dtheta, ref, dref, state.controller))
        return k, rates, ref, dref, torque

    def signals(self, t, state: LoopState) -> Signals:
        """Stages 1-4: `actuation`, then energy (39), (40) and the margins."""
        k, (ds, du, dframe), ref, dref, torque = self.actuation(t, state)
        ctrl, frame = self.controller, self.frame
        observed = ctrl.model.observables(k.theta, k.dtheta)
        observed = {**observed, **{k_: v for k_, v in self.plant.observables(state.plant).items() if k_ in observed}}
        limit = getattr(self.plant, "torque_limit", None)
        saturated = None if limit is None else jnp.abs(ctrl.law(k.theta, k.dtheta, ref, dref, state.controller)) > limit
        de = k.dtheta - ref
        xi_d = ctrl.kinematic.reference.xi_d(t)
        e = jnp.stack([state.s, k.q[1], k.q[2]]) - xi_d
        return Signals(
            kinematics=k,
            s_d=state.s - e[0],
            e=e,
            ds=ds,
            du=du,
            dframe=dframe,
            theta_dot_ref=ref,
            theta_ddot_ref=dref,
            torque=torque,
            V=0.5 * de @ ctrl.model.mass_matrix(k.theta) @ de,
            dV_expected=-de @ (ctrl.kd * de),
            tube=frame.tube_measure(k.point, k.q),
            singularity_margin=ctrl.kinematic.orientation.singularity_margin(ctrl.model, k.theta),
            w_nullspace=ctrl.kinematic.secondary.value(ctrl.model, k.theta, k.point),
            frame_observables=frame.observables(k.point, k.q),
            e_rot=None if isinstance(ctrl.kinematic.orientation, FreeOrientation) else jnp.linalg.norm(
                ctrl.kinematic.orientation.error(ctrl.model, k.theta, k.point)),
            saturated=saturated,
            model_observables=tuple(observed.values()),
            model_observable_names=tuple(observed),
        )

    def __call__(self, t, state: LoopState, args=None) -> LoopState:
        """The vector field d(state)/dt (stages 1-3, the plant and the controller's own state)."""
        k, (ds, du, dframe), ref, dref, torque = self.actuation(t, state)
        return LoopState(plant=self.plant.vector_field(t, state.plant, torque), s=ds, u=du, frame=dframe,
                         controller=self.controller.state_rate(k.theta, k.dtheta, ref, dref, state.controller))

    # -- events and modes -------------------------------------------------------------------------
    def stop_conditions(self, u_start) -> list[tuple[str, Callable, dict]]:
        """(name, g(t, k, state) -> real, values) for each condition that ends a run or switches the
        controller's mode, a function of the loop's kinematics k = `kinematics(state)` (computed
        once for all of them by `condition_values`); g > 0 while the run may go on (or a boolean,
        True where it must end); `values` are quoted by the outcome's message. `u_start` is the
        start's curve parameter."""
        ctrl, frame = self.controller, self.frame
        conds = [
            ("singular", lambda t, k, s: ctrl.kinematic.orientation.singularity_margin(ctrl.model, k.theta)
             - ctrl.singular_margin, {}),
        ]
        for name, g in ctrl.kinematic.foot.stop_conditions(frame):  # the tube, for the orthogonal projection
            conds.append((name, lambda t, k, s, g=g: g(k.point, k.q), {}))
        if type(ctrl.model).limited:  # an arm with joint limits (static)
            lo, hi = ctrl.model.joint_limits()
            conds.append(("joint_limit", lambda t, k, s: jnp.min(jnp.minimum(k.theta - lo, hi - k.theta))
                          - ctrl.limit_margin, {}))
            vmax = getattr(ctrl.model, "velocity_limits", None)
            if vmax is not None:
                conds.append(("velocity_limit", lambda t, k, s: jnp.min(vmax - jnp.abs(k.dtheta)), {}))
            base = getattr(ctrl.model, "base_velocity_margin", None)  # a mobile base's speed and yaw-rate limits
            if base is not None:
                conds.append(("velocity_limit", lambda t, k, s: base(k.theta, k.dtheta), {}))
            if getattr(ctrl.model, "has_acceleration_limits", False):  # a mobile base's, on the commanded theta''_ref
                conds.append(("acceleration_limit", self._commanded_acceleration_margin, {}))
        conds += self._end_conditions()
        for name, g, values in frame.stop_conditions(u_start):
            conds.append((name, lambda t, k, s, g=g: g(k.point, s.u), values))
        for name, g in ctrl.kinematic.mode_conditions():
            conds.append((name, lambda t, k, s, g=g: g(k.q), {}))
        return conds

    def _commanded_acceleration_margin(self, t, k: Kinematics, state: LoopState):
        """The model's `base_acceleration_margin` at the accelerations the law commands here,
        theta''_ref of (36) differentiated along the motion (`AbstractDynamicController.reference`)."""
        ctrl = self.controller
        rates = self.velocities(k, state, t)
        _, dref = ctrl.reference(t, k.theta, k.dtheta, state.s, state.u, state.frame, rates)
        return ctrl.model.base_acceleration_margin(dref)

    def condition_values(self, conds, t, state: LoopState) -> list:
        """The values of `conds` (from `stop_conditions`) at (t, state), on one evaluation of the
        loop's kinematics."""
        k = self.kinematics(state)
        return [g(t, k, state) for _, g, _ in conds]

    def _end_conditions(self) -> list[tuple[str, Callable, dict]]:
        """The end of the path: with an s_d that arrives (`Profile`, `TimeOptimal`) the run ends completed once s_d has come
        to rest and |e| < its tolerance; any other s_d stops when it passes the reference's
        `s_end` (the end of an open path, where the foot point would leave it)."""
        reference = self.controller.kinematic.reference
        if reference.s_d.arrives:
            profile = reference.s_d

            def arrived(t, k, y):
                # a boolean condition: the run ends at the end of the first step where it holds
                # (|e| ~ 1e-6 changes too slowly against rounding for a root-find to 1e-12 s)
                # t_final is a step point: the step onto it may end a rounding before it (s_d is at
                # rest there, so s_d is s1 to far below the tolerance)
                e = jnp.stack([y.s, k.q[1], k.q[2]]) - reference.xi_d(t)
                end = profile.t_final * (1 - 1e-12)
                return (t >= end) & (self.controller.kinematic.foot.error_norm(e, k.q) < profile.tolerance)

            return [("completed", arrived, {})]
        if reference.s_end is None:
            return []
        s_end = reference.s_end
        return [("path_end", lambda t, k, y: s_end - reference.xi_d(t)[0], {"length": s_end})]

    def switched(self) -> ClosedLoop:
        """The loop after a mode switch of its controller."""
        return eqx.tree_at(lambda l: l.controller, self, self.controller.switched())

    def limit_values(self) -> dict:
        """The limits that outcome messages quote."""
        ctrl = self.controller
        return {"singular_margin": float(ctrl.singular_margin), "q2_switch": float(ctrl.kinematic.q2_switch),
                "limit_margin": float(ctrl.limit_margin), **self.frame.limit_values(),
                # K_d against M, for a max_steps stop's likely cause (computed only for that message)
                "stiffness": functools.partial(stiffness, ctrl.model, ctrl.kd)}
