"""The outcome of one run: sampled times, states and signals, how it ended, solver statistics."""

from __future__ import annotations

import dataclasses

import numpy as np

from ._closed_loop import Signals
from ._outcome import kind_of, name_of
from ._state import LoopState


@dataclasses.dataclass
class Result:
    """`t`, `states` and `signals` at the output times (NumPy leaves with a leading time axis;
    after a stop the stop itself is the last row). `outcome` is the integer code of a
    `RESULTS` member, `reason` its message with the run's numbers. With the paper's form and
    near_path = "switch", `t_switch` is when the consistent law took over (None if it never
    did). `solver` describes the numerical choices. Column names for files: `io.trajectory_columns`."""

    t: np.ndarray
    states: LoopState
    signals: Signals
    outcome: int
    reason: str | None
    t_final: float
    t_switch: float | None
    stats: dict
    solver: str

    @property
    def outcome_name(self) -> str:
        return name_of(self.outcome)

    @property
    def status(self) -> str:
        """"done", "stopped" or "invalid"."""
        return kind_of(self.outcome).status

    @property
    def event(self) -> str | None:
        return kind_of(self.outcome).event

    @property
    def exit_code(self) -> int:
        return kind_of(self.outcome).exit_code
