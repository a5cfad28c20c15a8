"""JAX as pathfollow computes with it: 64-bit floats. Importing this module imports JAX and
enables x64 (`jax_enable_x64`); every layer that computes imports it first (its `__init__.py`,
or, in a layer whose cheap part must stay free of JAX, the module that computes, through a layer
that does), so that no array of pathfollow's is ever made in 32 bits
(tests/test_cli_startup.py checks the rule on every module).

`import pathfollow` itself does not import JAX: the command line's help, `pathfollow scenarios`
and a bad-input error need none of it (issue 21), and its XLA settings (`_xla.py`) are
environment variables, read when JAX starts its backend."""

import jax
import jax.numpy as jnp
import numpy as np

jax.config.update("jax_enable_x64", True)


def device_array(x, dtype=None) -> jax.Array:
    """A host value (a number, a NumPy array, nested lists) as a JAX array, made without compiling:
    outside a trace `jnp.asarray` runs a small JAX program (`stage`, or `convert_element_type` with
    a dtype), compiled once per shape and dtype in every new process (10-25 ms each, JAX 0.10; a
    warm `pathfollow run` made a dozen); `jax.device_put` only copies. The same dtype and weak type
    as `jnp.asarray` (a Python number stays weakly typed). A tracer is passed to `jnp.asarray`."""
    if isinstance(x, jax.core.Tracer):
        return jnp.asarray(x, dtype=dtype)
    if dtype is not None or isinstance(x, list | tuple):
        x = np.asarray(x, dtype=dtype)
    return jax.device_put(x)


__all__ = ["device_array", "jax", "jnp"]
