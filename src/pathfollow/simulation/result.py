"""The outcome of one run: sampled states, derived signals, status and solver statistics."""

from __future__ import annotations

import dataclasses

import numpy as np

#: The trajectory-file contract (DESIGN.md section 3); more columns follow these.
CONTRACT_COLUMNS = (
    "t theta1 theta2 theta3 dtheta1 dtheta2 dtheta3 s s_d e_s e_2 e_3 x y z u1 u2 u3".split()
)


@dataclasses.dataclass
class Result:
    """`columns` maps a column name to its samples at `t`, contract columns first. `status` is
    "done" (reached t_end) or "stopped" (an event ended the run; `reason` says which). In
    formulation "paper", `t_switch` is when the consistent law took over (None if it never did)."""

    columns: dict[str, np.ndarray]
    status: str
    reason: str | None
    event: str | None
    t_final: float
    t_switch: float | None
    stats: dict

    @property
    def t(self) -> np.ndarray:
        return self.columns["t"]

    def __getitem__(self, name: str) -> np.ndarray:
        return self.columns[name]

    def final(self, name: str) -> float:
        return float(self.columns[name][-1])

    def peak(self, name: str) -> float:
        return float(np.max(np.abs(self.columns[name])))
