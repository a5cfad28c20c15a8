"""Closed-loop solves kept on disk as `jax.export` artifacts, so that a new process runs a solve
without tracing it again.

A new process traces diffrax's whole solve before anything runs (about 2 s for the paper's
case on 2 cores); JAX's persistent compilation cache skips only XLA's compile after that. An
exported solve is the traced and lowered computation itself: deserializing it takes
milliseconds, and its compile is then a hit in the persistent cache.

A solve is found by a digest of its structure, everything that decides the traced program: the
argument tree (its structure and static values, printed exactly: a parsed formula by its
program, numbers in full), the arrays' shapes and dtypes, pathfollow's own source, the platform
(cpu, gpu) and the versions of the libraries that trace it. The numbers - every array of the
loop: gains, masses, points, offsets, the start - are inputs of the exported program, not part
of its digest: a scenario run again with other numbers (`--set controller.kp=...`) finds the
same program. Anything the digest cannot describe for certain (a lambda, an object known by its
address) makes the solve uncacheable: it is solved as usual. A difference is a miss - a new
export - never another structure's solve; an unreadable file is a miss too.

LAPACK calls (a QR in lineax's least squares, say) have no compatibility guarantee across
jaxlib versions, so `jax.export` refuses them by default; the digest holds jaxlib's version and
the platform, so a file is only ever read by the jaxlib that wrote it, and they are allowed."""

from __future__ import annotations

import contextlib
import dataclasses
import hashlib
import os
import re
import sys
import tempfile
import types
from importlib import metadata
from pathlib import Path

import diffrax
import equinox as eqx
import jax
import numpy as np

from ._solve import _solve, _solve_impl

#: the libraries whose versions are part of the digest
LIBRARIES = ("jax", "jaxlib", "diffrax", "equinox", "optimistix", "lineax")
_STATS = ("num_steps", "num_accepted_steps", "num_rejected_steps")
_source_digest: str | None = None


class _Uncacheable(Exception):
    pass


def _pathfollow_source() -> str:
    """A digest of pathfollow's own source files (computed once per process)."""
    global _source_digest
    if _source_digest is None:
        root = Path(__file__).resolve().parent.parent
        h = hashlib.sha256()
        for f in sorted(root.rglob("*.py")):
            h.update(str(f.relative_to(root)).encode())
            h.update(f.read_bytes())
        _source_digest = h.hexdigest()
    return _source_digest


def _describe(x) -> str:
    """A process-independent description of a static leaf, or _Uncacheable."""
    if x is None or isinstance(x, bool | int | float | complex | str | bytes | np.generic):
        return f"{type(x).__name__}:{x!r}"
    if isinstance(x, type | types.FunctionType | types.BuiltinFunctionType):
        name = f"{x.__module__}.{x.__qualname__}"
        if "<" in name:  # a lambda or a local function: its name does not say what it computes
            raise _Uncacheable(name)
        return name
    if isinstance(x, tuple | list):
        return f"{type(x).__name__}[{', '.join(_describe(v) for v in x)}]"
    if dataclasses.is_dataclass(x) and not isinstance(x, type) and type(x).__dataclass_params__.frozen:
        # a frozen dataclass (a tuned parameter, an objective): its class and its fields, by value
        fields = ", ".join(f"{f.name}={_describe(getattr(x, f.name))}" for f in dataclasses.fields(x))
        return f"{_describe(type(x))}({fields})"
    raise _Uncacheable(type(x).__name__)


def _digest(key: str, dyn, static) -> str:
    leaves, treedef = jax.tree.flatten(dyn)
    with np.printoptions(threshold=sys.maxsize, floatmode="unique"):  # a static array in full, exactly
        text, static_tree = str(treedef), str(jax.tree.structure(static))
    if " at 0x" in text:  # a static field shown by its address
        raise _Uncacheable("an object in the tree is known by its address only")
    if " at 0x" in static_tree:
        raise _Uncacheable("an object in the tree is known by its address only")
    parts = [key, text, static_tree, *(_describe(s) for s in jax.tree.leaves(static)),
             *(f"{x.dtype}{x.shape}" for x in leaves), _pathfollow_source(), jax.default_backend(),
             *(f"{name}={metadata.version(name)}" for name in LIBRARIES)]
    return hashlib.sha256("\n".join(parts).encode()).hexdigest()[:32]


def _normalized(out):
    """`_solve`'s outputs with the stats cut to the array counts (diffrax's also hold Python ints)."""
    ts, ys, observed, fired, result, stats = out
    return ts, ys, observed, fired, result, {k: stats[k] for k in _STATS}


def _export_allowing_lapack(fn, shapes, attempts: int = 4):
    """`jax.export.export(fn)(*shapes)`, with the LAPACK calls that its error names allowed (see
    the module's docstring; an error may name only some of them, so up to `attempts` rounds)."""
    targets: set[str] = set()
    for _ in range(attempts):
        checks = [jax.export.DisabledSafetyCheck.custom_call(t) for t in sorted(targets)]
        try:
            return jax.export.export(fn, disabled_checks=checks)(*shapes)
        except ValueError as err:
            more = set(re.findall(r"custom_call @(lapack_\w+)", str(err))) - targets
            if not more:
                raise
            targets |= more
    raise ValueError(f"custom calls still refused after allowing {sorted(targets)}")


class ExportedSolveCache:
    """Exported closed-loop solves in `directory`, found by the digest of their structure (and
    `key`, a namespace: "" for pathfollow's own solves). `solve` takes and returns what
    `simulation._solve` does (stats: the step counts only). `counts` says how each solve was
    served: "hit" (read, not traced), "exported" (traced and written), "traced" (not cacheable:
    a progress bar, a lambda, a program that cannot be exported)."""

    def __init__(self, directory: str | os.PathLike, key: str = ""):
        self.directory = Path(directory)
        self.key = key
        self.counts = {"hit": 0, "exported": 0, "traced": 0}

    def solve(self, *args):
        if not isinstance(args[-1], diffrax.NoProgressMeter):  # a progress bar calls back into Python
            return self._traced(args)
        dyn, static = eqx.partition(args, eqx.is_array)
        try:
            digest = _digest(self.key, dyn, static)
        except _Uncacheable:
            return self._traced(args)
        leaves, treedef = jax.tree.flatten(dyn)
        path = self.directory / f"solve-{digest}.jaxexport"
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

    def call(self, fn, jitted, *args, out_tree=None):
        """`jitted(*args)` (the compiled form of `fn`, a module-level function), taken from the
        exported program of `fn` for the structure of `args` where there is one (and exported
        where there is none). `fn`'s outputs are dicts, lists and tuples of arrays (what
        `jax.export` rebuilds by itself, e.g. a sweep chunk's metrics), or anything of the
        structure `out_tree` (a treedef made without tracing `fn`; checked against the traced
        one before a file is written)."""
        dyn, static = eqx.partition(args, eqx.is_array)
        try:
            digest = _digest(f"{self.key}\n{_describe(fn)}", dyn, static)
        except _Uncacheable:
            self.counts["traced"] += 1
            return jitted(*args)
        leaves, treedef = jax.tree.flatten(dyn)
        path = self.directory / f"{fn.__name__.strip('_')}-{digest}.jaxexport"
        rebuild = (lambda out: out) if out_tree is None else (lambda out: jax.tree.unflatten(out_tree, out))
        exported = self._read(path)
        if exported is not None and (out_tree is None or len(exported.out_avals) == out_tree.num_leaves):
            self.counts["hit"] += 1
            return rebuild(exported.call(*leaves))
        traced = []

        def flat(*values):
            out = fn(*eqx.combine(jax.tree.unflatten(treedef, values), static))
            traced.append(jax.tree.structure(out))
            return out if out_tree is None else jax.tree.leaves(out)

        try:
            exported = _export_allowing_lapack(jax.jit(flat), [jax.ShapeDtypeStruct(x.shape, x.dtype) for x in leaves])
            data = exported.serialize()
        except (ValueError, TypeError, NotImplementedError, ImportError):  # e.g. host callbacks
            exported = None
        if exported is None or (out_tree is not None and traced[-1] != out_tree):
            self.counts["traced"] += 1
            return jitted(*args)
        self._write(path, data)
        self.counts["exported"] += 1
        return rebuild(exported.call(*leaves))

    def _write(self, path: Path, data: bytes) -> None:
        """`data` into `path`, whole or not at all (an unwritable cache is no reason to fail)."""
        tmp = None
        try:
            self.directory.mkdir(parents=True, exist_ok=True)
            fd, tmp = tempfile.mkstemp(dir=self.directory, prefix=".solve-", suffix=".tmp")
            with os.fdopen(fd, "wb") as f:
                f.write(data)
            os.replace(tmp, path)
        except OSError:
            if tmp is not None:
                with contextlib.suppress(OSError):
                    os.unlink(tmp)

    @staticmethod
    def _out_tree(args):
        """The structure of `_solve`'s normalized outputs, from the loop's signals alone (tracing
        them is fast; tracing the solve is what the cache avoids). `_export` checks it against
        the traced solve's before anything is written."""
        loop, state0, t0 = args[0], args[1], args[3]
        signals = jax.eval_shape(loop.signals, t0, state0)
        like = ([0, 0], [state0, state0], signals, 0, diffrax.RESULTS.successful, {k: 0 for k in _STATS})
        return jax.tree.structure(like)

    def _read(self, path: Path):
        try:
            return jax.export.deserialize(bytearray(path.read_bytes()))
        except Exception:  # missing, truncated, from elsewhere: any unreadable file is a miss  # noqa: BLE001
            return None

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
            exported = _export_allowing_lapack(jax.jit(flat), shapes)
            data = exported.serialize()
        except (ValueError, TypeError, NotImplementedError, ImportError):  # e.g. host callbacks
            return None
        if traced[-1] != out_tree:
            return None
        self._write(path, data)
        return exported
