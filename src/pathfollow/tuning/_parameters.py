"""What is tuned: scenario keys with bounds. A parameter is one of the scenario's numbers
(`scenario.NUMBERS`: an input of the compiled program, so every iterate runs the same compiled,
differentiated solve) that is a number of the problem (`Number.tunable`); the numerical choices
(`simulation.*`) and the noise's seed (an integer) are not. The optimizer works in an unbounded coordinate z: x = lo (hi/lo)^sigmoid(z)
for bounds lo > 0 (gains, masses: steps are relative), x = lo + (hi - lo) sigmoid(z) otherwise,
so every iterate is strictly inside its bounds."""

from __future__ import annotations

import dataclasses
import math
import re

import jax
import jax.numpy as jnp
from pydantic import BaseModel

from .._errors import PathfollowError
from ..scenario import NUMBERS, Scenario, expand

_KEY = re.compile(r"^(?P<path>[a-z_0-9]+(\.[a-z_0-9]+)+)(\[(?P<index>\d+)\])?$")


class TuneError(PathfollowError, ValueError):
    """Bad input to the tuner: `str(err)` is one line naming the option and what would be valid."""


@dataclasses.dataclass(frozen=True)
class Parameter:
    """A tuned key within [lo, hi] (lo < hi), searched on a log scale when lo > 0."""

    key: str
    lo: float
    hi: float

    @property
    def log(self) -> bool:
        return self.lo > 0

    def value(self, z):
        """x(z), traceable."""
        w = jax.nn.sigmoid(z)
        x = self.lo * (self.hi / self.lo) ** w if self.log else self.lo + (self.hi - self.lo) * w
        return jnp.clip(x, self.lo, self.hi)  # rounding at |z| >> 1

    def unbounded(self, x: float) -> float:
        """z(x) for x strictly inside the bounds (x is moved 1e-3 of the range inside first)."""
        a, b, v = (math.log(self.lo), math.log(self.hi), math.log(x)) if self.log and x > 0 else (self.lo, self.hi, x)
        w = min(max((v - a) / (b - a), 1e-3), 1 - 1e-3)
        return math.log(w / (1 - w))


def tunable_keys(n_joints: int) -> list[str]:
    """Every key that can be tuned for an arm of n_joints joints: the sweep names of the tunable
    numbers (`scenario.NUMBERS`)."""
    return [key for number in NUMBERS if number.tunable for name in number.names() for key, _ in expand(name, n_joints)]


def parse_parameter(item: str) -> tuple[str, float | None, float | None]:
    """KEY or KEY=LO:HI -> (key, lo, hi) (None: the default bounds)."""
    key, sep, bounds = item.partition("=")
    key = key.strip()
    if not sep:
        return key, None, None
    parts = bounds.split(":")
    if len(parts) != 2 or not all(p.strip() for p in parts):
        raise TuneError(f"--param {item}: bounds are LO:HI, e.g. {key}=0.01:1")
    try:
        lo, hi = (float(p) for p in parts)
    except ValueError:
        raise TuneError(f"--param {item}: the bounds {bounds!r} are not numbers") from None
    if not (math.isfinite(lo) and math.isfinite(hi)):
        raise TuneError(f"--param {item}: the bounds must be finite")
    if not lo < hi:
        raise TuneError(f"--param {item}: empty bounds (LO must be below HI)")
    return key, lo, hi


def _field(scenario: Scenario, key: str):
    """The scenario's value at `key` (a number, a list or a table), or raise KeyError."""
    m = _KEY.match(key)
    if not m:
        raise KeyError(key)
    value = scenario
    for name in m.group("path").split("."):
        if isinstance(value, BaseModel) and name in type(value).model_fields:
            value = getattr(value, name)
        else:
            raise KeyError(key)
    return value, m.group("index")


def base_value(scenario: Scenario, key: str) -> float | None:
    """The resolved scenario's number at a tunable key (a list key without an index: its first
    entry); None where the scenario leaves it unset."""
    value, index = _field(scenario, key)
    if isinstance(value, list | tuple):
        return float(value[int(index) if index is not None else 0])
    return None if value is None else float(value)


def resolve_parameters(items: list[str], scenario: Scenario, n_joints: int) -> list[Parameter]:
    """--param items checked against the (resolved) scenario: a tunable key, given once, with
    bounds (default: a decade either side of a positive value)."""
    keys = tunable_keys(n_joints)
    listing = ", ".join(keys)
    if not items:
        raise TuneError(f"--param: give at least one parameter, e.g. --param controller.kp=0.01:1; tunable keys: {listing}")
    params = []
    for item in items:
        key, lo, hi = parse_parameter(item)
        if key not in keys:
            try:
                value, _ = _field(scenario, key)
                known = True
            except KeyError:
                known = False
            untunable = {number.key for number in NUMBERS if not number.tunable}
            why = ("is not a number that can be tuned" if known and (not isinstance(value, int | float)
                                                                       or key.split("[")[0] in untunable)
                   else "is not a tunable key here" if known else "is not a scenario key")
            raise TuneError(f"--param {key}: {why}; tunable keys: {listing}")
        base = key.split("[")[0]
        if any(p.key == key or p.key.split("[")[0] == base and (p.key == base or key == base) for p in params):
            raise TuneError(f"--param {key}: given twice (or with and without an index)")
        if lo is None:
            v = base_value(scenario, key)
            if v is None or v <= 0:
                raise TuneError(f"--param {key}: give bounds, {key}=LO:HI (the scenario's value is {v}; default bounds "
                                "are a decade either side of a positive value)")
            lo, hi = v / 10, v * 10
        params.append(Parameter(key, lo, hi))
    return params


def start_point(params: list[Parameter], scenario: Scenario) -> jnp.ndarray:
    """z of the scenario's own values (the middle of the bounds where it has none)."""
    zs = []
    for p in params:
        v = base_value(scenario, p.key)
        zs.append(0.0 if v is None else p.unbounded(v))
    return jnp.asarray(zs)
