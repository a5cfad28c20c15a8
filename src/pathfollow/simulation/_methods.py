"""How a closed loop is simulated - the numerical choice of `simulate(..., method=...)`, as
diffrax makes its solver an argument of one entry point:

- `Continuous`: the loop as one ODE integrated by diffrax (solver, step-size controller, root
  finder for the stop conditions, max_steps; None: the defaults of `simulation.simulate`);
- `Sampled`: sampled control, the torque held over each period, RK4 substeps inside it
  (`simulate_sampled`);
- `MuJoCo`: sampled control with MuJoCo as the plant, a Python loop over the periods
  (`simulate_mujoco`).

A method is a static value (an equinox module of choices); `Built.method` is the scenario's."""

from __future__ import annotations

import abc

import diffrax
import equinox as eqx

from ._result import Result
from ._sampled import DEFAULT_SUBSTEPS


class AbstractMethod(eqx.Module):
    """Simulates a loop from state0 over [0, t_end], output every output_dt: `run`."""

    @abc.abstractmethod
    def run(self, loop, state0, t_end: float, output_dt: float, *, progress: bool | None = False,
            exported=None) -> Result:
        """The run's `Result`; `progress`: a progress bar (None: where stderr is a terminal);
        `exported`: an `ExportedSolveCache` where the method can take its program from one."""


class Continuous(AbstractMethod):
    """The loop as one ODE, integrated by diffrax (the default)."""

    solver: diffrax.AbstractSolver | None = None
    stepsize_controller: diffrax.AbstractStepSizeController | None = None
    root_finder: object = None
    max_steps: int = eqx.field(static=True, default=100_000)

    def run(self, loop, state0, t_end, output_dt, *, progress=False, exported=None) -> Result:
        from ._solve import simulate_continuous

        return simulate_continuous(loop, state0, t_end, output_dt, solver=self.solver,
                                   stepsize_controller=self.stepsize_controller, root_finder=self.root_finder,
                                   max_steps=self.max_steps, progress=progress, exported=exported)


class Sampled(AbstractMethod):
    """Sampled control: the torque computed every `period` [s] and held, the plant integrated by
    `substeps` RK4 steps per period (`simulate_sampled`)."""

    period: float = eqx.field(static=True)
    substeps: int = eqx.field(static=True, default=DEFAULT_SUBSTEPS)

    def run(self, loop, state0, t_end, output_dt, *, progress=False, exported=None) -> Result:
        from ._sampled import simulate_sampled

        return simulate_sampled(loop, state0, t_end, output_dt, period=self.period, substeps=self.substeps,
                                exported=exported)


class MuJoCo(AbstractMethod):
    """Sampled control every `period` [s] with MuJoCo as the plant (`simulate_mujoco`; the loop's
    plant a `plants.MuJoCoPlant`)."""

    period: float = eqx.field(static=True)

    def run(self, loop, state0, t_end, output_dt, *, progress=False, exported=None) -> Result:
        from ._mujoco import simulate_mujoco

        return simulate_mujoco(loop, state0, t_end, output_dt, period=self.period, progress=progress)
