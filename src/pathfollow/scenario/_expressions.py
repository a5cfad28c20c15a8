"""Expressions from scenario files, parsed by a whitelist over Python's `ast` - never evaluated.

Allowed: numbers, the one variable (t or u), pi, + - * / ** (and unary + -), and the functions
sin cos tan exp log sqrt abs of one argument. Anything else (names, attributes, subscripts,
keywords, comparisons, lambdas, ...) is an `ExpressionError` that says what is allowed."""

from __future__ import annotations

import ast
import operator
from collections.abc import Callable

import jax.numpy as jnp

FUNCTIONS: dict[str, Callable] = {
    "sin": jnp.sin,
    "cos": jnp.cos,
    "tan": jnp.tan,
    "exp": jnp.exp,
    "log": jnp.log,
    "sqrt": jnp.sqrt,
    "abs": jnp.abs,
}
CONSTANTS = {"pi": float(jnp.pi)}
_BINARY = {
    ast.Add: operator.add,
    ast.Sub: operator.sub,
    ast.Mult: operator.mul,
    ast.Div: operator.truediv,
    ast.Pow: operator.pow,
}
_UNARY = {ast.UAdd: operator.pos, ast.USub: operator.neg}


class ExpressionError(ValueError):
    """An expression outside the whitelist, or not an expression at all."""


def allowed(variable: str) -> str:
    return (
        f"numbers, {variable}, pi, + - * / **, and {' '.join(FUNCTIONS)} of one argument"
    )


def parse_expression(text: str, variable: str) -> Callable:
    """A JAX-traceable function of `variable` computing `text`."""
    if not isinstance(text, str) or not text.strip():
        raise ExpressionError(f"expected an expression in {variable}, e.g. '0.1*{variable}'")
    try:
        tree = ast.parse(text.strip(), mode="eval")
    except SyntaxError as err:
        raise ExpressionError(f"{text!r} is not a valid expression ({err.msg}); allowed: {allowed(variable)}") from None
    build = _compiler(variable, text)
    return build(tree.body)


def _compiler(variable: str, text: str):
    def fail(what: str):
        raise ExpressionError(f"{what} is not allowed in {text!r}; allowed: {allowed(variable)}")

    def build(node) -> Callable:
        if isinstance(node, ast.Constant):
            if isinstance(node.value, bool) or not isinstance(node.value, int | float):
                fail(f"the constant {node.value!r}")
            value = float(node.value)
            return lambda x: value
        if isinstance(node, ast.Name):
            if node.id == variable:
                return lambda x: x
            if node.id in CONSTANTS:
                value = CONSTANTS[node.id]
                return lambda x: value
            fail(f"the name {node.id!r}")
        if isinstance(node, ast.BinOp) and type(node.op) in _BINARY:
            op, left, right = _BINARY[type(node.op)], build(node.left), build(node.right)
            return lambda x: op(left(x), right(x))
        if isinstance(node, ast.UnaryOp) and type(node.op) in _UNARY:
            op, operand = _UNARY[type(node.op)], build(node.operand)
            return lambda x: op(operand(x))
        if isinstance(node, ast.Call):
            if not isinstance(node.func, ast.Name) or node.func.id not in FUNCTIONS:
                name = node.func.id if isinstance(node.func, ast.Name) else ast.unparse(node.func)
                fail(f"a call to {name!r}")
            if node.keywords or len(node.args) != 1:
                fail(f"{node.func.id} with other than one positional argument")
            f, arg = FUNCTIONS[node.func.id], build(node.args[0])
            return lambda x: f(arg(x))
        fail(f"{type(node).__name__} ({ast.unparse(node)!r})")

    return build
