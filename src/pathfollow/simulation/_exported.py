"""Closed-loop solves kept on disk as `jax.export` artifacts (`ExportedSolveCache`), so that a
new process runs a solve without tracing it again: a `ProgramCache` (pathfollow._programs: how a
program is found by the digest of its structure, why LAPACK calls are allowed) with the solve's
own entry point.

A new process traces diffrax's whole solve before anything runs (about 2 s for the paper's
case on 2 cores, 20 s for a 7-joint arm); JAX's persistent compilation cache skips only XLA's
compile after that. A run again with other numbers (`--set controller.kp=...`) finds the same
program: the numbers are its inputs."""

from __future__ import annotations

import diffrax
import equinox as eqx
import jax

from .._programs import ProgramCache, Uncacheable, digest
from ._solve import _solve, _solve_impl

_STATS = ("num_steps", "num_accepted_steps", "num_rejected_steps")


def _normalized(out):
    """`_solve`'s outputs with the stats cut to the array counts (diffrax's also hold Python ints)."""
    ts, ys, observed, fired, result, stats = out
    return ts, ys, observed, fired, result, {k: stats[k] for k in _STATS}


class ExportedSolveCache(ProgramCache):
    """A `ProgramCache` with the closed-loop solve's entry point: `solve` takes and returns what
    `simulation._solve` does (stats: the step counts only); a progress bar (a call back into
    Python) is traced, not cached. `call` serves any other module-level function (a sweep's
    chunk, a tune's step)."""

    def solve(self, *args):
        if not isinstance(args[-1], diffrax.NoProgressMeter):  # a progress bar calls back into Python
            return self._traced(args)
        dyn, static = eqx.partition(args, eqx.is_array)
        try:
            key = digest(self.key, dyn, static)
        except Uncacheable:
            return self._traced(args)
        leaves, treedef = jax.tree.flatten(dyn)

        def traced(*values):
            return _normalized(_solve_impl(*eqx.combine(jax.tree.unflatten(treedef, values), static)))

        program = self.program(self.directory / f"solve-{key}.jaxexport", traced, leaves)
        return self._traced(args) if program is None else program(*leaves)

    def _traced(self, args):
        self.counts["traced"] += 1
        return _normalized(_solve(*args))
