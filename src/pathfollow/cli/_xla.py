"""XLA's CPU compiler settings for the command line's own process.

XLA's CPU fusion emitters (its default in jaxlib 0.10) compile pathfollow's closed-loop solves
about a third slower than its older loop emitters, for the same run time: measured on 2 cores,
the tests against the independent solutions took 61 s of CPU with them and 40 s without, and a
warm paper-linear run 0.11 s either way. The command line turns them off for its process,
through XLA_FLAGS before JAX starts its backend. XLA aborts the process on a flag it does not
know, so this is done only on the jaxlib versions where the flag was checked, and never when
XLA_FLAGS already names it (the user's choice wins). The Python package imposes nothing."""

from __future__ import annotations

import os
from importlib import metadata

FLAG = "--xla_cpu_use_fusion_emitters"
#: jaxlib versions (major, minor) on which FLAG was checked to exist
CHECKED = ((0, 10),)


def use_loop_emitters() -> bool:
    """Add `FLAG=false` to XLA_FLAGS where it is safe; whether it is in effect."""
    flags = os.environ.get("XLA_FLAGS", "")
    if FLAG in flags:
        return f"{FLAG}=false" in flags
    try:
        version = tuple(int(x) for x in metadata.version("jaxlib").split(".")[:2])
    except (metadata.PackageNotFoundError, ValueError):
        return False
    if version not in CHECKED:
        return False
    os.environ["XLA_FLAGS"] = f"{flags} {FLAG}=false".strip()
    return True
