"""Desired motion along the path: xi_d(t) = (s_d(t), q2d, q3d) (43), (44)."""

from __future__ import annotations

from collections.abc import Callable
from typing import ClassVar

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, Float


def _numbers(s_d, names) -> dict:
    """The scalar numbers `names` of s_d as host floats (summary.json)."""
    return {k: float(np.asarray(getattr(s_d, k))) for k in names if np.ndim(getattr(s_d, k)) == 0}


class AbstractDesiredMotion(eqx.Module):
    """s_d(t), the desired arc length along the path (`__call__`). `kind`: its name in words;
    `arrives`: it comes to rest at `t_final` and the run ends completed once |e| < `tolerance`
    there (else it ends when s_d passes the end of an open path); `switching_times()`: where
    s_d'' jumps (the solver's step points); `describe()`: its numbers for summary.json's
    `reference`; `plan()`: a planned s_d's own summary (None: not planned)."""

    kind: ClassVar[str] = ""
    arrives: ClassVar[bool] = False

    def switching_times(self) -> list[float]:
        return []

    def describe(self) -> dict:
        return {}

    def plan(self) -> dict | None:
        return None


class Linear(AbstractDesiredMotion):
    """s_d(t) = rate t; the paper's (43) is rate = 0.1 m/s."""

    kind: ClassVar[str] = "linear"
    rate: float = 0.1

    def describe(self) -> dict:
        return _numbers(self, ("rate",))

    def __call__(self, t):
        return self.rate * t


class Quadratic(AbstractDesiredMotion):
    """s_d(t) = c0 + c1 t + c2 t^2; the paper's (44) is c0 = 0, c1 = 0.1, c2 = -0.0001."""

    kind: ClassVar[str] = "quadratic"
    c0: float = 0.0
    c1: float = 0.1
    c2: float = -0.0001

    def describe(self) -> dict:
        return _numbers(self, ("c0", "c1", "c2"))

    def __call__(self, t):
        return self.c0 + self.c1 * t + self.c2 * t**2


class Expression(AbstractDesiredMotion):
    """s_d(t) given by any JAX-traceable function of t (e.g. a parsed expression); its `kind` is
    the formula's text."""

    function: Callable = eqx.field(static=True)
    text: str = eqx.field(static=True, default="")

    @property
    def kind(self) -> str:  # noqa: D102  (the formula's text, as the scenario writes it)
        return self.text or "expression"

    def __call__(self, t):
        return jnp.asarray(self.function(t), dtype=float) + 0.0 * t


class Profile(AbstractDesiredMotion):
    """s_d(t) from s0 to s1 starting and ending at rest: a trapezoidal velocity profile (constant
    acceleration a_max, cruise at v_max, constant deceleration a_max; a triangle when the distance
    is too short to reach v_max). s_d, s_d' are continuous, s_d'' is piecewise constant: its jumps
    (`switching_times`) are given to the step-size controller as step points. After `t_final`
    s_d = s1; the run ends completed once |e| < `tolerance` [m] there."""

    kind: ClassVar[str] = "profile"
    arrives: ClassVar[bool] = True
    s0: Float[Array, ""]
    s1: Float[Array, ""]
    v_max: Float[Array, ""]
    a_max: Float[Array, ""]
    tolerance: Float[Array, ""] = 1e-6

    def describe(self) -> dict:
        return {**_numbers(self, ("s0", "s1", "v_max", "a_max", "tolerance")), "t_final": float(self.t_final)}

    def __check_init__(self):
        for name in ("v_max", "a_max"):
            value = getattr(self, name)
            if isinstance(value, int | float | np.ndarray | np.floating) and not float(value) > 0:
                raise ValueError(f"{name} must be > 0 (m/s, m/s^2), got {float(value):g}")

    def _times(self):
        """(t_a, t_c, peak speed): acceleration time, cruise time, the speed reached."""
        d = jnp.abs(self.s1 - self.s0)
        full = d >= self.v_max**2 / self.a_max
        t_a = jnp.where(full, self.v_max / self.a_max, jnp.sqrt(d / self.a_max))
        t_c = jnp.where(full, d / self.v_max - self.v_max / self.a_max, 0.0)
        return t_a, t_c, self.a_max * t_a

    @property
    def t_final(self):
        """When s_d reaches s1 (and stays)."""
        t_a, t_c, _ = self._times()
        return 2 * t_a + t_c

    def switching_times(self) -> list[float]:
        """The times where s_d'' jumps (host floats, for the solver's step points)."""
        t_a, t_c, _ = (float(x) for x in self._times())
        return sorted({t_a, t_a + t_c, 2 * t_a + t_c} - {0.0})

    def __call__(self, t):
        t_a, t_c, v = self._times()
        t_f, a = 2 * t_a + t_c, self.a_max
        d = jnp.abs(self.s1 - self.s0)
        tt = jnp.clip(t, 0.0, t_f)
        covered = jnp.where(tt < t_a, 0.5 * a * tt**2,
                            jnp.where(tt < t_a + t_c, 0.5 * a * t_a**2 + v * (tt - t_a), d - 0.5 * a * (t_f - tt) ** 2))
        return self.s0 + jnp.sign(self.s1 - self.s0) * covered


class Reference(eqx.Module):
    """xi_d(t) and its time derivative; q2d, q3d are constant offsets from the path (usually 0).
    `s_d`: an `AbstractDesiredMotion` (a bare function of t is taken as an `Expression`).
    `s_end`: the arc length where an open path ends (None: no end; `simulation.prepared` fills it
    in from the curve): a run whose s_d passes it stops there."""

    s_d: AbstractDesiredMotion = eqx.field(converter=lambda f: f if isinstance(f, AbstractDesiredMotion) else Expression(f))
    q2d: float = 0.0
    q3d: float = 0.0
    s_end: Float[Array, ""] | None = None

    def xi_d(self, t):
        return jnp.stack([jnp.asarray(self.s_d(t), dtype=float), self.q2d + 0.0 * t, self.q3d + 0.0 * t])

    def xi_d_and_rate(self, t):
        """(xi_d(t), dxi_d/dt) by forward-mode differentiation of s_d."""
        t = jnp.asarray(t, dtype=float)
        return jax.jvp(self.xi_d, (t,), (jnp.ones_like(t),))
