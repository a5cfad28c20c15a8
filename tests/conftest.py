"""Settings of the test session, before any test module imports JAX or equinox.

- EQX_ON_ERROR=nan, as the command line sets it: equinox's runtime checks become NaNs (which
  the solver reports as `solver_failed`) instead of host callbacks inside every compiled solve.
  Without callbacks the solves compile and run faster, and can be cached on disk.
- JAX's persistent compilation cache under .pytest_cache/jax: the two xdist workers share
  compiled solves of the same structure (a cold cache in CI; later local runs reuse it).
XLA's CPU settings are pathfollow's own (pathfollow/_xla.py, applied at `import pathfollow`), and
so are its 64-bit floats (pathfollow/_jax.py, imported here as the layers that compute do, so that
a test's own arrays are 64-bit whatever it imports first).
All are defaults: a variable already set in the environment wins."""

import os
from pathlib import Path

os.environ.setdefault("EQX_ON_ERROR", "nan")
os.environ.setdefault("JAX_COMPILATION_CACHE_DIR", str(Path(__file__).resolve().parent.parent / ".pytest_cache" / "jax"))
os.environ.setdefault("JAX_PERSISTENT_CACHE_MIN_COMPILE_TIME_SECS", "1")


import pathfollow  # noqa: E402, F401  (its XLA settings, before any test starts JAX's backend)
import pathfollow._jax  # noqa: E402, F401  (JAX with 64-bit floats)
