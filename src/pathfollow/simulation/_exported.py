"""Closed-loop solves kept on disk as `jax.export` artifacts (`ExportedSolveCache`), so that a
new process runs a solve without tracing it again: a `ProgramCache` (pathfollow._programs: how a
program is found by the digest of its structure, why LAPACK calls are allowed) with the solve's
own entry point, whose outputs are rebuilt from the loop's signals alone.

A new process traces diffrax's whole solve before anything runs (about 2 s for the paper's
case on 2 cores, 20 s for a 7-joint arm); JAX's persistent compilation cache skips only XLA's
compile after that. A run again with other numbers (`--set controller.kp=...`) finds the same
program: the numbers are its inputs."""

from __future__ import annotations

from pathlib import Path

import diffrax
import equinox as eqx
import jax

from .._programs import ProgramCache, Uncacheable, digest, export_allowing_lapack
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
        path = self.directory / f"solve-{key}.jaxexport"
        out_tree = self._out_tree(args)
        exported = self._read(path)
        if exported is not None and len(exported.out_avals) == out_tree.num_leaves:
            self.counts["hit"] += 1
        else:
            exported = self._export(path, treedef, static, leaves, out_tree)
            if exported is None:
                return self._traced(args)
            self.counts["exported"] += 1
        return jax.tree.unflatten(out_tree, exported.call(*leaves))

    def _traced(self, args):
        self.counts["traced"] += 1
        return _normalized(_solve(*args))

    @staticmethod
    def _out_tree(args):
        """The structure of `_solve`'s normalized outputs, from the loop's signals alone (tracing
        them is fast; tracing the solve is what the cache avoids). `_export` checks it against
        the traced solve's before anything is written."""
        loop, state0, t0 = args[0], args[1], args[3]
        signals = jax.eval_shape(loop.signals, t0, state0)
        like = ([0, 0], [state0, state0], signals, 0, diffrax.RESULTS.successful, {k: 0 for k in _STATS})
        return jax.tree.structure(like)

    def _export(self, path: Path, treedef, static, leaves, out_tree):
        """Trace, lower and write the solve (atomically); None where it cannot be exported or its
        outputs are not structured as `out_tree` says."""
        traced = []

        def flat(*values):
            out = _normalized(_solve_impl(*eqx.combine(jax.tree.unflatten(treedef, values), static)))
            traced.append(jax.tree.structure(out))
            return jax.tree.leaves(out)

        shapes = [jax.ShapeDtypeStruct(x.shape, x.dtype) for x in leaves]
        try:
            exported = export_allowing_lapack(jax.jit(flat), shapes)
            data = exported.serialize()
        except (ValueError, TypeError, NotImplementedError, ImportError):  # e.g. host callbacks
            return None
        if traced[-1] != out_tree:
            return None
        self._write(path, data)
        self._remember(path, exported)
        return exported
