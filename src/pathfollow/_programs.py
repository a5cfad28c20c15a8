"""Compiled programs kept on disk as `jax.export` artifacts, found by the digest of their
structure, so that a new process runs them without tracing them again (a leaf: any layer may
use it).

A new process traces each jitted function before it runs; JAX's persistent compilation cache
skips only XLA's compile after that. An exported program is the traced and lowered computation
itself: deserializing it takes milliseconds, and its compile is then a hit in the persistent
cache.

A program is found by a digest of its structure, everything that decides the traced program:
the function (by its qualified name), the argument tree (its structure and static values,
printed exactly: a parsed formula by its program, numbers in full), the arrays' shapes and
dtypes, pathfollow's own source, the platform (cpu, gpu) and the versions of the libraries that
trace it. The numbers - every array argument: gains, masses, points, offsets, the start - are
inputs of the exported program, not part of its digest: a scenario run again with other numbers
(`--set controller.kp=...`) finds the same program. Anything the digest cannot describe for
certain (a lambda, an object known by its address) makes a call uncacheable: it is traced as
usual. A difference is a miss - a new export - never another structure's program; an unreadable
file is a miss too.

LAPACK calls (a QR in lineax's least squares, say) have no compatibility guarantee across
jaxlib versions, so `jax.export` refuses them by default; the digest holds jaxlib's version and
the platform, so a file is only ever read by the jaxlib that wrote it, and they are allowed.

`ProgramCache(directory).call(fn, jitted, *args)` runs one function through the cache;
`cached_program` makes a function that does so through the process's active cache (`use`: the
command line's, `cli._cache`; none in a library user's process unless set, where it is
`eqx.filter_jit`)."""

from __future__ import annotations

import contextlib
import dataclasses
import functools
import hashlib
import io
import os
import pickle
import re
import sys
import tempfile
import types
from importlib import metadata
from pathlib import Path

import equinox as eqx
import numpy as np

from ._jax import jax  # 64-bit floats first (pathfollow/_jax.py)

try:  # the sentinel equinox's modules flatten into their treedefs, compared by identity
    from equinox._module._flatten import MISSING as _EQX_MISSING
except ImportError:  # another equinox: no such sentinel to keep
    _EQX_MISSING = object()

#: the libraries whose versions are part of the digest
LIBRARIES = ("jax", "jaxlib", "diffrax", "equinox", "optimistix", "lineax")
_source_digest: str | None = None
_active: ProgramCache | None = None


class Uncacheable(Exception):
    """A call whose structure the digest cannot describe for certain."""


def _pathfollow_source() -> str:
    """A digest of pathfollow's own source files (computed once per process)."""
    global _source_digest
    if _source_digest is None:
        root = Path(__file__).resolve().parent
        h = hashlib.sha256()
        for f in sorted(root.rglob("*.py")):
            h.update(str(f.relative_to(root)).encode())
            h.update(f.read_bytes())
        _source_digest = h.hexdigest()
    return _source_digest


def describe(x) -> str:
    """A process-independent description of a static leaf, or Uncacheable."""
    if x is None or isinstance(x, bool | int | float | complex | str | bytes | np.generic):
        return f"{type(x).__name__}:{x!r}"
    if isinstance(x, type | types.FunctionType | types.BuiltinFunctionType):
        name = f"{x.__module__}.{x.__qualname__}"
        if "<" in name:  # a lambda or a local function: its name does not say what it computes
            raise Uncacheable(name)
        return name
    if isinstance(x, tuple | list):
        return f"{type(x).__name__}[{', '.join(describe(v) for v in x)}]"
    if dataclasses.is_dataclass(x) and not isinstance(x, type) and type(x).__dataclass_params__.frozen:
        # a frozen dataclass (a tuned parameter, an objective): its class and its fields, by value
        fields = ", ".join(f"{f.name}={describe(getattr(x, f.name))}" for f in dataclasses.fields(x))
        return f"{describe(type(x))}({fields})"
    raise Uncacheable(type(x).__name__)


def digest(key: str, dyn, static) -> str:
    """The digest of a call's structure: `key` (the function, a namespace), the arrays' tree,
    shapes and dtypes (`dyn`), the static leaves by value, the source and the libraries."""
    leaves, treedef = jax.tree.flatten(dyn)
    with np.printoptions(threshold=sys.maxsize, floatmode="unique"):  # a static array in full, exactly
        text, static_tree = str(treedef), str(jax.tree.structure(static))
    if " at 0x" in text or " at 0x" in static_tree:  # a static field shown by its address
        raise Uncacheable("an object in the tree is known by its address only")
    parts = [key, text, static_tree, *(describe(s) for s in jax.tree.leaves(static)),
             *(f"{x.dtype}{x.shape}" for x in leaves), _pathfollow_source(), jax.default_backend(),
             *(f"{name}={metadata.version(name)}" for name in LIBRARIES)]
    return hashlib.sha256("\n".join(parts).encode()).hexdigest()[:32]


def export_allowing_lapack(fn, shapes, attempts: int = 4):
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


class ProgramCache:
    """Exported programs in `directory`, found by the digest of their structure (and `key`, a
    namespace: "" for pathfollow's own). `counts` says how each call was served: "hit" (read,
    not traced), "exported" (traced and written), "traced" (not cacheable: a lambda, a program
    that cannot be exported)."""

    def __init__(self, directory: str | os.PathLike, key: str = ""):
        self.directory = Path(directory)
        self.key = key
        self.counts = {"hit": 0, "exported": 0, "traced": 0}
        self._loaded: dict[Path, tuple] = {}

    def call(self, fn, jitted, *args, kwargs=None):
        """`jitted(*args, **kwargs)` (the compiled form of `fn`, a module-level function), taken
        from the exported program of `fn` for the structure of the arguments where there is one
        (and exported where there is none)."""
        kwargs = kwargs or {}
        dyn, static = eqx.partition((args, kwargs), eqx.is_array)
        try:
            key = digest(f"{self.key}\n{describe(fn)}", dyn, static)
        except Uncacheable:
            self.counts["traced"] += 1
            return jitted(*args, **kwargs)
        leaves, treedef = jax.tree.flatten(dyn)

        def traced(*values):
            a, k = eqx.combine(jax.tree.unflatten(treedef, values), static)
            return fn(*a, **k)

        program = self.program(self.directory / f"{fn.__name__.strip('_')}-{key}.jaxexport", traced, leaves)
        if program is None:
            self.counts["traced"] += 1
            return jitted(*args, **kwargs)
        return program(*leaves)

    def program(self, path: Path, fn, leaves):
        """A function running the exported program of `fn` (of arrays like `leaves`, its output
        any pytree) with its outputs structured as fn's: read from `path` (a hit) or traced,
        exported and written there; None where fn cannot be exported. The file holds the output
        tree's structure beside the program, so that a hit traces nothing (`_pack`)."""
        found = self._read(path)
        if found is not None:
            self.counts["hit"] += 1
        else:
            found = self._export(path, fn, leaves)
            if found is None:
                return None
            self.counts["exported"] += 1
        exported, out_tree = found
        return lambda *values: jax.tree.unflatten(out_tree, exported.call(*values))

    def _export(self, path: Path, fn, leaves):
        """(exported, its output tree) of `fn`, written to `path`; None where it cannot be exported."""
        out_trees = []

        def flat(*values):
            out = fn(*values)
            out_trees.append(jax.tree.structure(out))
            return jax.tree.leaves(out)

        try:
            exported = export_allowing_lapack(jax.jit(flat), [jax.ShapeDtypeStruct(x.shape, x.dtype) for x in leaves])
            data = _pack(out_trees[-1], exported.serialize())
        except (ValueError, TypeError, NotImplementedError, ImportError, AttributeError, pickle.PicklingError):
            return None  # host callbacks, an output tree that does not pickle (a local class)
        self._write(path, data)
        found = (exported, out_trees[-1])
        with contextlib.suppress(OSError):
            stat = path.stat()
            self._loaded[path] = ((stat.st_size, stat.st_mtime_ns), found)
        return found

    def _write(self, path: Path, data: bytes) -> None:
        """`data` into `path`, whole or not at all (an unwritable cache is no reason to fail)."""
        tmp = None
        try:
            self.directory.mkdir(parents=True, exist_ok=True)
            fd, tmp = tempfile.mkstemp(dir=self.directory, prefix=".program-", suffix=".tmp")
            with os.fdopen(fd, "wb") as f:
                f.write(data)
            os.replace(tmp, path)
        except OSError:
            if tmp is not None:
                with contextlib.suppress(OSError):
                    os.unlink(tmp)

    def _read(self, path: Path):
        """(the exported program at `path`, its output tree), or None; read once per process
        while the file is unchanged (its size and modification time)."""
        try:
            stat = path.stat()
            mark = (stat.st_size, stat.st_mtime_ns)
            if path in self._loaded and self._loaded[path][0] == mark:
                return self._loaded[path][1]
            found = _unpack(path.read_bytes())
        except Exception:  # missing, truncated, from elsewhere: any unreadable file is a miss  # noqa: BLE001
            return None
        self._loaded[path] = (mark, found)
        return found


_MAGIC = b"pathfollow-program-1\n"


class _TreePickler(pickle.Pickler):
    """Pickles a treedef; equinox's MISSING sentinel (compared by identity) by name."""

    def persistent_id(self, obj):
        return "equinox.MISSING" if obj is _EQX_MISSING else None


class _TreeUnpickler(pickle.Unpickler):
    def persistent_load(self, pid):
        if pid != "equinox.MISSING":
            raise pickle.UnpicklingError(f"unknown persistent id {pid!r}")
        return _EQX_MISSING


def _pack(out_tree, exported: bytes) -> bytes:
    """One file: a magic line, the length of the pickled output tree, it, the serialized export.
    The output tree (equinox modules' treedefs) is read back only by the source and libraries
    that wrote it: both are in the file's name (`digest`)."""
    buffer = io.BytesIO()
    _TreePickler(buffer, protocol=pickle.HIGHEST_PROTOCOL).dump(out_tree)
    tree = buffer.getvalue()
    return _MAGIC + len(tree).to_bytes(8, "little") + tree + exported


def _unpack(data: bytes):
    """`_pack`'s (exported, out_tree); ValueError where the file is not one."""
    if not data.startswith(_MAGIC):
        raise ValueError("not a pathfollow program")
    at = len(_MAGIC)
    n = int.from_bytes(data[at:at + 8], "little")
    out_tree = _TreeUnpickler(io.BytesIO(data[at + 8:at + 8 + n])).load()
    exported = jax.export.deserialize(bytearray(data[at + 8 + n:]))
    if len(exported.out_avals) != out_tree.num_leaves:
        raise ValueError("the output tree does not fit the program")
    return exported, out_tree


def use(cache: ProgramCache | None) -> None:
    """Make `cache` the process's active program cache (None: none), for `cached_program`."""
    global _active
    _active = cache


def active() -> ProgramCache | None:
    """The process's active program cache, or None."""
    return _active


def cached_program(fn):
    """`eqx.filter_jit(fn)`, whose program is taken from the active cache (`use`) where there is
    one and the call is not inside a trace."""
    jitted = eqx.filter_jit(fn)

    @functools.wraps(fn)
    def wrapper(*args, **kwargs):
        cache = _active
        if cache is None or any(isinstance(x, jax.core.Tracer) for x in jax.tree.leaves((args, kwargs))):
            return jitted(*args, **kwargs)
        return cache.call(fn, jitted, *args, kwargs=kwargs)

    return wrapper


@cached_program
def mapped(obj, method: str, *arrays):
    """`jax.vmap(getattr(obj, method))(*arrays)`: a module's method over the leading axis of its
    arguments in one compiled program - taken from the active cache, so that the host code of a
    page or a figure (the arm's poses along a run, the frame along the path) does not trace it
    again in a new process."""
    return jax.vmap(getattr(obj, method))(*arrays)
