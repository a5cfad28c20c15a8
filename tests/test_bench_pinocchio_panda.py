"""The Pinocchio + SciPy anchor of bench/arm.py (issue 21): bench/pinocchio_closed_loop.py, the
panda-helix loop written by hand, is pathfollow's loop - its start, its right-hand side against the
native C (itself the JAX vector field to 1e-10, tests/test_bench_native_panda.py), with the damped
pseudo-inverse's damping active too, and (long tier) its whole 30 s trajectory against `simulate`
to 1e-8."""

import dataclasses
import shutil
import sys
from pathlib import Path

import equinox as eqx
import jax.numpy as jnp
import numpy as np
import pytest
from jax.flatten_util import ravel_pytree

from pathfollow.scenario import build, load_scenario

BENCH = Path(__file__).resolve().parent.parent / "bench"
sys.path.insert(0, str(BENCH))

import native_tree  # noqa: E402
import pinocchio_closed_loop as by_hand  # noqa: E402

needs_gcc = pytest.mark.skipif(shutil.which("gcc") is None, reason="gcc is not installed: the C cannot be compiled")
RHS_REL = 1e-12  # by hand against the C, relative to max |f|


@pytest.fixture(scope="module")
def built():
    return build(*load_scenario("panda-helix"))


def states(y0):
    rng = np.random.default_rng(5)
    return [(0.0, y0)] + [(t, native_tree.perturbed(y0, rng, 7)) for t in (0.7, 4.0, 19.0)]


def test_numbers_and_start_are_the_scenarios(built):
    n = by_hand.numbers()
    k = built.loop.controller.kinematic
    assert np.allclose(n.kp, np.asarray(k.kp), rtol=0, atol=0) and np.array_equal(n.kd, np.asarray(built.loop.controller.kd))
    assert (n.threshold, n.max_damping, n.gain) == (float(k.inverse.threshold), float(k.inverse.max_damping),
                                                    float(k.secondary.gain))
    y0 = by_hand.Loop(n).y0()
    assert np.max(np.abs(y0 - np.asarray(ravel_pytree(built.state0)[0]))) < 1e-12


@needs_gcc
@pytest.mark.parametrize("damped", [False, True])
def test_rhs_is_the_native_loop(built, tmp_path, damped):
    """Damped: a threshold above sigma_min^2 ~ 0.08, so lambda^2 > 0 and its derivative enter theta''_ref."""
    lib = native_tree.tree_library(tmp_path, 7)
    loop, n = built.loop, by_hand.numbers()
    if damped:
        loop = eqx.tree_at(lambda l: (l.controller.kinematic.inverse.threshold, l.controller.kinematic.inverse.max_damping),
                           loop, (jnp.asarray(0.5), jnp.asarray(0.2)))
        n = dataclasses.replace(n, threshold=0.5, max_damping=0.2)
    params = native_tree.tree_params(loop)
    ours = by_hand.Loop(n)
    for t, y in states(ours.y0()):
        want = native_tree.native_rhs(lib, params, t, y)
        assert np.max(np.abs(ours.rhs(t, y) - want)) / np.max(np.abs(want)) < RHS_REL, (t, damped)


def test_refuses_what_it_does_not_model():
    with pytest.raises(ValueError, match="nullspace|posture|joint-limits"):
        by_hand.numbers(["controller.nullspace=posture"])


@pytest.mark.long
def test_trajectory_is_pathfollows():
    """The whole 30 s run: theta(t) and e(t) on the output grid against pathfollow's simulate."""
    diff = by_hand.check()
    assert max(diff["theta"], diff["e"]) < by_hand.AGREE, diff
    assert diff["theta0"] < 1e-12, diff
