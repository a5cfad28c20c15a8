"""XLA's CPU settings for pathfollow's process, applied at `import pathfollow` through XLA_FLAGS
(read when JAX starts its backend, at its first computation: importing pathfollow after that
leaves them off).

Measured on 2 cores (bench/RESULTS.md, and the tests' compile times):
- `--xla_cpu_use_fusion_emitters=false`: XLA's older loop emitters compile the closed-loop solves
  about a third faster than its fusion emitters (jaxlib 0.10's default), for the same run time
  (tests/test_against_oracle.py: 61 s of CPU with them, 40 s without).
- `--xla_cpu_enable_concurrency_optimized_scheduler=false`: XLA's CPU runtime otherwise orders a
  solve's many small kernels for running side by side on its thread pool, and hands them between
  threads; for one state they are too small for that, and the paper case's warm solve takes
  about 1.7x as long (50 ms against 29 ms).

XLA aborts the process on a flag it does not know, so they are set only on the jaxlib versions
where they were checked, and never where XLA_FLAGS already names one (the user's choice wins)."""

from __future__ import annotations

import os
import re
from importlib.util import find_spec
from pathlib import Path

#: flag -> value set
FLAGS = {"--xla_cpu_use_fusion_emitters": "false", "--xla_cpu_enable_concurrency_optimized_scheduler": "false"}
#: jaxlib versions (major, minor) on which FLAGS were checked to exist
CHECKED = ((0, 10),)


def jaxlib_version() -> tuple[int, int] | None:
    """The installed jaxlib's (major, minor), None where it cannot be told: from the name of its
    `jaxlib-X.Y.Z.dist-info` beside the package, found without importing jaxlib or
    importlib.metadata (whose import alone is 45 ms of every command, `pathfollow --help` too)."""
    spec = find_spec("jaxlib")
    if spec is None or spec.origin is None:
        return None
    for info in Path(spec.origin).parent.parent.glob("jaxlib-*.dist-info"):
        m = re.match(r"jaxlib-(\d+)\.(\d+)\.", info.name)
        if m:
            return int(m.group(1)), int(m.group(2))
    return None


def set_cpu_flags() -> dict[str, bool]:
    """Add FLAGS to XLA_FLAGS where it is safe; for each flag, whether its value is in effect."""
    flags = os.environ.get("XLA_FLAGS", "")
    version = jaxlib_version()
    effect, added = {}, []
    for flag, value in FLAGS.items():
        if flag in flags:  # the user's own setting
            effect[flag] = f"{flag}={value}" in flags
        elif version in CHECKED:
            added.append(f"{flag}={value}")
            effect[flag] = True
        else:
            effect[flag] = False
    if added:
        os.environ["XLA_FLAGS"] = " ".join([flags, *added]).strip()
    return effect
