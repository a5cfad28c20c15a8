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

jax.config.update("jax_enable_x64", True)

__all__ = ["jax", "jnp"]
