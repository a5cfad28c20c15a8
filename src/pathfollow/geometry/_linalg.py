"""Small dense linear systems in closed form, for the vector field's 2 x 2 and 3 x 3 solves (the
kinematic law's P̄ J, the RTR's M, the damped pseudo-inverse's A Aᵀ + λ² I).

On a CPU, XLA runs `jnp.linalg.solve` as LAPACK calls (getrf, a pivot loop, two trsm) that
cannot fuse with the arithmetic around them; for a 3 x 3 system that overhead is most of the
vector field's cost (measured on one state of the paper case: 4.3 µs per evaluation with LU,
1.1 µs with these). Cramer's rule is a handful of multiplications that fuse
into the surrounding kernel, batch under `vmap` and differentiate as any expression. Larger
systems go to `jnp.linalg.solve`."""

from __future__ import annotations

import jax.numpy as jnp
from jaxtyping import Array, Float

#: the largest n solved in closed form
CLOSED_FORM_MAX = 3


def _adjugate(A) -> tuple[Array, Array]:
    """(adj A, det A) of a 1 x 1, 2 x 2 or 3 x 3 matrix (A^-1 = adj A / det A)."""
    n = A.shape[-1]
    if n == 1:
        return jnp.ones_like(A), A[0, 0]
    if n == 2:
        (a, b), (c, d) = A[0], A[1]
        return jnp.stack([jnp.stack([d, -b]), jnp.stack([-c, a])]), a * d - b * c
    (a, b, c), (d, e, f), (g, h, i) = A[0], A[1], A[2]
    adj = jnp.stack([
        jnp.stack([e * i - f * h, c * h - b * i, b * f - c * e]),
        jnp.stack([f * g - d * i, a * i - c * g, c * d - a * f]),
        jnp.stack([d * h - e * g, b * g - a * h, a * e - b * d]),
    ])
    return adj, a * adj[0, 0] + b * adj[1, 0] + c * adj[2, 0]


def solve_small(A: Float[Array, "n n"], b: Array) -> Array:
    """x with A x = b (b a vector or a matrix of columns), as `jnp.linalg.solve` (one system, no
    batch axes: vmap for many): by Cramer's rule for n <= `CLOSED_FORM_MAX`, else LU. A singular
    A gives inf/nan, as LU does."""
    n = A.shape[-1]
    if A.ndim != 2 or A.shape[0] != n or b.shape[0] != n:
        raise ValueError(f"solve_small needs a square A (n x n) and b with n rows; got {A.shape} and {b.shape}")
    if n > CLOSED_FORM_MAX:
        return jnp.linalg.solve(A, b)
    adj, det = _adjugate(A)
    # adj @ b as a product and a sum: XLA fuses it (a dot is a call of its own on a CPU)
    x = jnp.sum(adj * b[None, :], axis=1) if b.ndim == 1 else jnp.sum(adj[:, :, None] * b[None], axis=1)
    return x / det


def inverse_small(A: Float[Array, "n n"]) -> Float[Array, "n n"]:
    """A^-1 (closed form for n <= `CLOSED_FORM_MAX`, else LU)."""
    n = A.shape[-1]
    if n > CLOSED_FORM_MAX:
        return jnp.linalg.solve(A, jnp.eye(n, dtype=A.dtype))
    adj, det = _adjugate(A)
    return adj / det


#: the longest contraction `matmul_small` writes out
MATMUL_UNROLL = 8


def matmul_small(a: Array, b: Array) -> Array:
    """a @ b (either may be a vector) with a contraction of at most MATMUL_UNROLL written out as
    products and sums: for the kinematic law's 3 x n products XLA's CPU backend otherwise calls a
    matrix-multiply kernel per product, each a fixed cost per call of the controller's step
    (bench/RESULTS-controller.md, "Levers"); written out they fuse with their neighbours. A
    longer contraction is `a @ b`."""
    a, b = jnp.asarray(a), jnp.asarray(b)
    k = a.shape[-1]
    if k > MATMUL_UNROLL or a.ndim > 2 or b.ndim > 2 or b.shape[0] != k:
        return a @ b
    col = (lambda j: a[j]) if a.ndim == 1 else (lambda j: a[:, j:j + 1] if b.ndim == 2 else a[:, j])
    out = col(0) * b[0]
    for j in range(1, k):
        out = out + col(j) * b[j]
    return out


def dot_small(a: Array, b: Array) -> Array:
    """sum_j a_j b_j over the last axis (a batch of short vectors), written out as `matmul_small`
    for at most MATMUL_UNROLL terms: `jnp.dot` or `jnp.sum` of 3 terms is a reduction, a kernel
    of its own on the CPU."""
    a, b = jnp.asarray(a), jnp.asarray(b)
    k = a.shape[-1]
    if k > MATMUL_UNROLL or b.shape[-1] != k:
        return jnp.sum(a * b, axis=-1)
    out = a[..., 0] * b[..., 0]
    for j in range(1, k):
        out = out + a[..., j] * b[..., j]
    return out
