"""One run of a case as a differentiable function of its numbers: the closed loop integrated with
the run's integral objectives as extra states (so they are exact to the solver's tolerance), its
errors and torques sampled on the output grid (for the peak constraints and the true metrics).

Continuous control: diffrax with `RecursiveCheckpointAdjoint` (reverse mode through the solve,
online checkpointing: O(log max_steps) stored states, the steps between them recomputed; one
backward pass for any number of parameters; the gradient is that of the discretised solve, the
step sizes taken as given - exact where the continuous adjoint would only approximate it).
Sampled control: a `jax.lax.scan` over the periods, each a checkpointed (`jax.checkpoint`)
period of the plant's fixed-step RK4 and the robot's step (`simulation.controller_step`, as
`simulate_sampled`): exactly differentiable. No events: the stop conditions are checked on
the samples afterwards (a run that would have stopped is flagged, not cut short: a shorter
integral must not look better)."""

from __future__ import annotations

import dataclasses

import diffrax
import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jax.flatten_util import ravel_pytree
from jaxtyping import Array

from ..simulation import (
    ClosedLoop,
    LoopState,
    code_of,
    controller_state,
    controller_step,
    default_solver,
    measured,
    output_times,
)
from ..sweep import Template, apply_case, case_start

#: the integrals carried as states, in this order (see `integrands`)
INTEGRALS = ("ise", "itae", "time-to")


class Run(eqx.Module):
    """What the objectives and constraints read: the integrals (`INTEGRALS`), the errors e_xi and
    the torques at the samples t, `valid` where a sample was reached, and how the run ended
    (a `simulation.RESULTS` code: `completed`, the first stop condition crossed, or the solver's
    failure)."""

    integrals: Array
    t: Array
    e: Array
    torque: Array
    valid: Array
    outcome: Array


def integrands(t, e, tol, width):
    """d/dt of the integrals: |e|^2 (ISE), t |e| (ITAE), and the soft indicator of being outside
    the tolerance, 1 - prod_j (1 - sigmoid(log(|e_j| / tol) / width)) (time-to TOL: its integral
    is the time spent with some |e_j| >= tol, smoothed over |e_j| within a factor exp(+-width) of
    tol; for an error decaying exponentially through tol it equals the crossing time)."""
    norm2 = e @ e
    a = jnp.sqrt(e * e + (1e-6 * tol) ** 2)
    inside = jnp.prod(jax.nn.sigmoid(-jnp.log(a / tol) / width))
    return jnp.stack([norm2, t * jnp.sqrt(norm2 + 1e-30), 1.0 - inside])


def _error(loop: ClosedLoop, t, state: LoopState):
    k = loop.kinematics(state)
    return jnp.stack([state.s, k.q[1], k.q[2]]) - loop.controller.kinematic.reference.xi_d(t)


def _outcome(loop: ClosedLoop, state0, states_t, states, valid, failed):
    """The RESULTS code: the first real stop condition whose sign changed from the start on a
    reached sample (boolean ones, a profile's arrival, do not count), or the solver's failure."""
    conds = loop.stop_conditions(state0.u)
    g0 = [jnp.asarray(v) for v in loop.condition_values(conds, jnp.asarray(0.0), state0)]
    g_t = jax.vmap(lambda t, s: loop.condition_values(conds, t, s))(states_t, states)
    first, code = jnp.inf, jnp.asarray(code_of("completed"))
    for (name, _, _), v0, v in zip(conds, g0, g_t):
        if jnp.issubdtype(v0.dtype, jnp.bool_):
            continue
        crossed = valid & (jnp.sign(v) != jnp.sign(v0))
        t_cross = jnp.min(jnp.where(crossed, states_t, jnp.inf))
        code = jnp.where(t_cross < first, code_of(name), code)
        first = jnp.minimum(first, t_cross)
    return jnp.where(failed, code_of("solver_failed"), code)


def run_case(tpl: Template, numbers: dict, t_end, ts, max_steps: int, tol, width) -> Run:
    """The case `numbers` (sweepable keys -> values) of the template, run to t_end, sampled at ts
    (`sample_times`). Traceable and differentiable in the numbers."""
    case = apply_case(tpl, numbers)
    loop, (state0, ok) = case["loop"], case_start(tpl, case)
    run = _continuous(loop, state0, case, tpl, t_end, ts, max_steps, tol, width) if tpl.period is None else _sampled(
        loop, state0, tpl.period, ts.shape[0], tpl.substeps, tol, width)
    return dataclasses.replace(run, outcome=jnp.where(ok, run.outcome, code_of("invalid_start")))


def _continuous(loop: ClosedLoop, state0, case, tpl: Template, t_end, ts, max_steps: int, tol, width) -> Run:
    """The diffrax solve of the loop with the integrals as extra states, saved at ts."""
    controller = diffrax.PIDController(rtol=case["simulation.rtol"], atol=case["simulation.atol"], pcoeff=0.3, icoeff=0.3)
    if tpl.step_points:
        controller = diffrax.ClipStepSizeController(controller, jump_ts=jnp.asarray(tpl.step_points))
    y0, unravel = ravel_pytree((state0, jnp.zeros(len(INTEGRALS))))

    def field(t, y, args):
        state, _ = unravel(y)
        return ravel_pytree((loop(t, state), integrands(t, _error(loop, t, state), tol, width)))[0]

    sol = diffrax.diffeqsolve(
        diffrax.ODETerm(field), default_solver(), 0.0, t_end, None, y0,
        saveat=diffrax.SaveAt(subs=[diffrax.SubSaveAt(ts=ts), diffrax.SubSaveAt(t1=True)]),
        stepsize_controller=controller, max_steps=max_steps,
        adjoint=diffrax.RecursiveCheckpointAdjoint(), throw=False,
    )
    states, _ = jax.vmap(unravel)(sol.ys[0])
    _, integrals = unravel(sol.ys[1][0])
    signals = jax.vmap(loop.signals)(ts, states)
    valid = jnp.isfinite(sol.ts[0])
    failed = sol.result != diffrax.RESULTS.successful
    outcome = _outcome(loop, state0, ts, states, valid, failed | ~jnp.all(jnp.isfinite(integrals)))
    return Run(integrals=integrals, t=ts, e=signals.e, torque=signals.torque, valid=valid, outcome=outcome)


def _sampled(loop: ClosedLoop, state0, period, n_periods: int, substeps: int, tol, width) -> Run:
    """Sampled control as `simulation.simulate_sampled` runs it - the plant integrated over each
    period with the torque held (`AbstractPlant.step`), read at the next sample (its noise drawn),
    and the robot's own step there (`simulation.controller_step`: the foot point advanced from the
    measurements, the law's estimate, the torque, the stop flags) - as a `jax.lax.scan` of
    checkpointed periods (exactly differentiable; not cut short at a stop: the first sample whose
    flags fire gives the outcome). The samples are the periods' starts; the integrals are the
    trapezoidal rule over the samples 0 .. n_periods (the errors are known at the samples only)."""
    m = measured(loop)
    read0 = loop.plant.sample(state0.plant, 0)
    c0 = controller_state(loop, jnp.zeros(()), dataclasses.replace(state0, plant=read0), state0.u)
    torque0, c0, signals0 = controller_step(m, c0, jnp.zeros(()), *loop.plant.measure(read0))
    conds = m.stop_conditions(state0.u)
    boolean = [jnp.issubdtype(jnp.asarray(v).dtype, jnp.bool_) for v in m.condition_values(
        conds, jnp.asarray(0.0), c0.loop_state())]

    @jax.checkpoint
    def one_period(carry, k):
        plant, c, torque = carry
        read = loop.plant.sample(loop.plant.step((k - 1) * period, plant, torque, period, substeps), k)
        torque, c, signals = controller_step(m, c, k * period, *loop.plant.measure(read))
        return (read, c, torque), (signals["e"], torque, signals["stop"])

    ks = jnp.arange(1, n_periods + 1)
    _, (e, torque, stop) = jax.lax.scan(one_period, (read0, c0, torque0), ks)
    e = jnp.concatenate([signals0["e"][None], e])
    torque = jnp.concatenate([torque0[None], torque])
    t = jnp.arange(n_periods + 1) * period
    f = jax.vmap(lambda ti, ei: integrands(ti, ei, tol, width))(t, e)
    integrals = period * (jnp.sum(f, axis=0) - (f[0] + f[-1]) / 2)
    valid = jnp.all(jnp.isfinite(e), axis=1)[:n_periods]
    code, first = jnp.asarray(code_of("completed")), jnp.asarray(n_periods + 1)
    for j, ((name, _, _), is_bool) in enumerate(zip(conds, boolean)):
        if is_bool:  # a profile's arrival: not a stop the objectives must see
            continue
        k_fire = jnp.min(jnp.where(stop[:, j], ks, n_periods + 1))
        code = jnp.where(k_fire < first, code_of(name), code)
        first = jnp.minimum(first, k_fire)
    failed = ~jnp.all(jnp.isfinite(integrals)) | ~jnp.all(valid)
    outcome = jnp.where(failed, code_of("solver_failed"), code)
    return Run(integrals=integrals, t=t[:n_periods], e=e[:n_periods], torque=torque[:n_periods], valid=valid,
               outcome=outcome)


def sample_times(t_end: float, output_dt: float, period: float | None):
    """Where a run is sampled: the output grid (continuous), or every control period's start up
    to the last whole period (sampled: the torque is held from there)."""
    if period is None:
        return jnp.asarray(output_times(t_end, output_dt))
    return jnp.arange(int(np.floor(t_end / period + 1e-9))) * period
