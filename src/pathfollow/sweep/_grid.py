"""--grid KEY=VALUES: a list `0.02,0.05,0.1` or a range `lo:hi:n` (n points, ends included);
several grids form their product, or `--samples N` draws N cases uniformly from the ranges
(and uniformly among the values of lists)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from .._errors import PathfollowError
from .._limits import MAX_CASES, MAX_SEED
from ..scenario import KEY_HELP, KEY_PATTERN


class GridError(PathfollowError, ValueError):
    """A bad --grid: `str(err)` names the --grid item and what would be valid."""


@dataclasses.dataclass(frozen=True)
class GridSpec:
    key: str
    values: tuple[float, ...] | None = None  # a list
    lo: float | None = None  # or a range
    hi: float | None = None
    n: int | None = None

    def points(self) -> np.ndarray:
        return np.asarray(self.values, float) if self.values is not None else np.linspace(self.lo, self.hi, self.n)

    def to_check(self) -> list[float]:
        """Values that, if valid, make every value of this spec valid (bounds are intervals)."""
        return list(self.values) if self.values is not None else [self.lo, self.hi]


def _number(text: str, item: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise GridError(f"--grid {item}: {text!r} is not a number") from None
    if not math.isfinite(v):
        raise GridError(f"--grid {item}: {text!r} is not a finite number")
    return v


def parse_grid(item: str) -> GridSpec:
    key, sep, values = item.partition("=")
    key, values = key.strip(), values.strip()
    if not sep or not key or not values:
        raise GridError(f"--grid {item}: expected KEY=VALUES, e.g. controller.kp=0.02,0.05,0.1 or controller.kp=0.02:0.1:64")
    if not KEY_PATTERN.match(key):
        raise GridError(f"--grid {item}: {key} cannot be swept; sweepable keys: {KEY_HELP}")
    if ":" in values:
        parts = values.split(":")
        if len(parts) != 3:
            raise GridError(f"--grid {item}: a range is lo:hi:n, e.g. 0.02:0.1:64")
        lo, hi = _number(parts[0], item), _number(parts[1], item)
        try:
            n = int(parts[2])
        except ValueError:
            raise GridError(f"--grid {item}: the number of points {parts[2]!r} is not an integer") from None
        if n < 1 or n > MAX_CASES:
            raise GridError(f"--grid {item}: the number of points must be between 1 and {MAX_CASES} (MAX_CASES), got {n}")
        if n > 1 and not lo < hi:
            raise GridError(f"--grid {item}: a range needs lo < hi, got {lo:g}:{hi:g}")
        return GridSpec(key, lo=lo, hi=hi, n=n)
    vals = tuple(_number(v.strip(), item) for v in values.split(",") if v.strip())
    if not vals:
        raise GridError(f"--grid {item}: no values")
    return GridSpec(key, values=vals)


def cases_from_specs(specs: list[GridSpec], samples: int | None = None, seed: int = 0) -> dict[str, np.ndarray]:
    """One array per key, one entry per case: the product of the grids, or `samples` random draws."""
    keys = [s.key for s in specs]
    if len(set(keys)) != len(keys):
        dup = next(k for k in keys if keys.count(k) > 1)
        raise GridError(f"--grid {dup}: given twice")
    for k in keys:  # controller.kp and controller.kp[0] both set kp[0]: the same key twice
        whole = k.partition("[")[0]
        if whole != k and whole in keys:
            raise GridError(f"--grid {k}: --grid {whole} already sets every entry of {whole}; give one of them")
    if not 0 <= seed <= MAX_SEED:
        raise GridError(f"--seed {seed}: must be between 0 and {MAX_SEED} (MAX_SEED)")
    if samples is not None:
        if not 1 <= samples <= MAX_CASES:
            raise GridError(f"--samples {samples}: must be between 1 and {MAX_CASES} (MAX_CASES)")
        rng = np.random.default_rng(seed)
        return {
            s.key: (rng.choice(np.asarray(s.values, float), samples) if s.values is not None
                    else rng.uniform(s.lo, s.hi, samples))
            for s in specs
        }
    n = math.prod(len(s.values) if s.values is not None else s.n for s in specs)
    if n > MAX_CASES:
        raise GridError(f"--grid: the product has {n} cases, more than the limit of {MAX_CASES} (MAX_CASES); use "
                        "--samples or coarser grids")
    mesh = np.meshgrid(*[s.points() for s in specs], indexing="ij")
    return {k: m.reshape(-1) for k, m in zip(keys, mesh)}
