"""The closed loop (1) + (36) + (37), its events, the ODE solve and the Result."""

from .closed_loop import ClosedLoop
from .events import Limits
from .initial import InitialStateError, initial_state
from .result import Result
from .solve import simulate, simulate_batch, stack

__all__ = ["ClosedLoop", "InitialStateError", "Limits", "Result", "initial_state", "simulate", "simulate_batch", "stack"]
