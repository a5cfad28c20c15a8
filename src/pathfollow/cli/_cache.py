"""The persistent JAX compilation cache, on by default for the command line: compiled solves are
kept in the user's cache directory, so a second call does not compile again; beside it, in
exported/, the traced solves of `pathfollow run` (`simulation.ExportedSolveCache`), so that it
does not trace them again either. PATHFOLLOW_CACHE_DIR=DIR puts the compiled solves in DIR (and
the traced ones in DIR/exported); PATHFOLLOW_NO_CACHE=1 turns both off."""

from __future__ import annotations

import os
import sys
from pathlib import Path

_enabled: Path | None = None


def exported_dir() -> Path | None:
    """Where `pathfollow run` keeps its exported solves (None: the cache is off)."""
    return None if _enabled is None else _enabled / "exported"


_programs = None


def exported_solves():
    """The exported programs of this process's command (`simulation.ExportedSolveCache`, one per
    process, made the active program cache: the build's own programs - the start check, the
    frame's preparation - are served by it too), or None where the cache is off."""
    global _programs
    directory = exported_dir()
    if directory is None:
        return None
    if _programs is None:
        from .._programs import use
        from ..simulation import ExportedSolveCache

        _programs = ExportedSolveCache(directory)
        use(_programs)
    return _programs


def enable_compilation_cache() -> Path | None:
    global _enabled
    if os.environ.get("PATHFOLLOW_NO_CACHE"):
        return None
    import platformdirs

    path = Path(os.environ.get("PATHFOLLOW_CACHE_DIR") or Path(platformdirs.user_cache_dir("pathfollow")) / "jax")
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError:
        return None  # an unwritable cache is no reason to fail; we compile instead
    settings = {"jax_compilation_cache_dir": str(path), "jax_persistent_cache_min_compile_time_secs": 0.0,
                "jax_persistent_cache_min_entry_size_bytes": 0}
    if "jax" in sys.modules:  # in a process that already has JAX (tests, a notebook)
        import jax

        for name, value in settings.items():
            jax.config.update(name, value)
    else:  # without importing it (a command's --help needs no JAX): JAX reads them when it is imported
        for name, value in settings.items():
            os.environ[name.upper()] = str(value)
    _enabled = path
    return path
