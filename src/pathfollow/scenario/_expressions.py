"""Expressions from scenario files, parsed by a whitelist over Python's `ast` - never evaluated.

Allowed: numbers, the one variable (t or u), pi, + - * / ** (and unary + -), and the functions
sin cos tan exp log sqrt abs of one argument. Anything else (names, attributes, subscripts,
keywords, comparisons, lambdas, ...) is an `ExpressionError` that says what is allowed.

Size limits, so that every expression gives a result or an `ExpressionError`: at most
`MAX_LENGTH` characters, and at most `MAX_DEPTH` levels of nesting, where a chain of + and -
(or of * and /) counts as one level however long it is. A long sum is split at its top-level
+ and - (and each term at its top-level * and /) by Python's `tokenize` before `ast` parses the
pieces, and evaluated by a loop: a sum of thousands of terms is fine, where one `ast` tree of
it would exceed Python's recursion limit."""

from __future__ import annotations

import ast
import io
import operator
import tokenize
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
#: the longest expression accepted (characters)
MAX_LENGTH = 50_000
#: the deepest nesting accepted (parentheses, function calls, powers, unary signs; a chain of
#: + - or of * / is one level)
MAX_DEPTH = 100
_BINARY = {
    ast.Add: operator.add,
    ast.Sub: operator.sub,
    ast.Mult: operator.mul,
    ast.Div: operator.truediv,
    ast.Pow: operator.pow,
}
_UNARY = {ast.UAdd: operator.pos, ast.USub: operator.neg}
_CHAINS = ({ast.Add, ast.Sub}, {ast.Mult, ast.Div})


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
    text = " ".join(text.split("\n")).strip()
    if len(text) > MAX_LENGTH:
        raise ExpressionError(f"the expression is {len(text)} characters long; at most {MAX_LENGTH} are allowed")
    return _Parser(text, variable).sum(text)


class _Parser:
    """`parse_expression`'s pieces: a sum of terms, a term of factors, a factor by `ast`."""

    def __init__(self, text: str, variable: str):
        self.text, self.variable = text, variable

    def fail(self, why: str):
        raise ExpressionError(f"{_short(self.text)} is not a valid expression ({why}); allowed: {allowed(self.variable)}")

    def sum(self, text: str) -> Callable:
        return self._chain(text, {"+": operator.add, "-": operator.sub}, self.term)

    def term(self, text: str) -> Callable:
        return self._chain(text, {"*": operator.mul, "/": operator.truediv}, self.factor)

    def _chain(self, text: str, ops: dict, part: Callable) -> Callable:
        pieces = self._split(text, ops)
        if len(pieces) == 1:
            return part(pieces[0][1])
        return _fold(part(pieces[0][1]), [(ops[op], part(piece)) for op, piece in pieces[1:]])

    def _split(self, text: str, ops: dict) -> list[tuple[str | None, str]]:
        """`text` cut at its binary operators in `ops` outside parentheses: [(None, first), (op, next), ...]."""
        try:
            tokens = list(tokenize.generate_tokens(io.StringIO(text).readline))
        except (tokenize.TokenError, SyntaxError) as err:
            self.fail(str(err.args[0]) if err.args else "unbalanced")
        cuts, depth, previous = [], 0, None
        for tok in tokens:
            if tok.type == tokenize.OP and tok.string in "([{":
                depth += 1
            elif tok.type == tokenize.OP and tok.string in ")]}":
                depth -= 1
            elif (depth == 0 and tok.type == tokenize.OP and tok.string in ops and previous is not None
                  and (previous.type in (tokenize.NUMBER, tokenize.NAME) or previous.string in ")]}")):
                cuts.append((tok.string, tok.start[1], tok.end[1]))  # binary: it follows an operand
            if tok.type not in (tokenize.NEWLINE, tokenize.NL, tokenize.ENDMARKER, tokenize.COMMENT):
                previous = tok
        pieces, start, op = [], 0, None
        for string, a, b in cuts:
            pieces.append((op, text[start:a]))
            op, start = string, b
        pieces.append((op, text[start:]))
        for _, piece in pieces:
            if not piece.strip():
                self.fail("an operator without its operand")
        return pieces

    def factor(self, text: str) -> Callable:
        try:
            tree = ast.parse(text.strip(), mode="eval")
        except SyntaxError as err:
            self.fail(err.msg)
        except (RecursionError, MemoryError):
            raise ExpressionError(f"{_short(self.text)} is nested too deeply to parse "
                                  f"(at most {MAX_DEPTH} levels)") from None
        if _depth(tree.body) > MAX_DEPTH:
            raise ExpressionError(f"{_short(self.text)} is nested more than {MAX_DEPTH} levels deep, the most "
                                  "allowed (a chain of + - or of * / counts as one level)")
        return _compiler(self.variable, self.text)(tree.body)


def _fold(first: Callable, rest: list[tuple[Callable, Callable]]) -> Callable:
    """x -> first(x) op1 f1(x) op2 f2(x) ..., left to right, by a loop (no recursion over the chain)."""

    def fold(x):
        value = first(x)
        for op, f in rest:
            value = op(value, f(x))
        return value

    return fold


def _short(text: str) -> str:
    """The expression as quoted in an error: whole when short, its start and end otherwise."""
    return repr(text) if len(text) <= 80 else repr(text[:40] + " ... " + text[-30:])


def _chain(node):
    """The operands and operators of a left-associated chain of + - (or * /) ending at `node`:
    [first, (op, operand), ...], found by a loop; None when `node` is not such a chain."""
    if not isinstance(node, ast.BinOp):
        return None
    kinds = next((k for k in _CHAINS if type(node.op) in k), None)
    if kinds is None:
        return None
    rest = []
    while isinstance(node, ast.BinOp) and type(node.op) in kinds:
        rest.append((type(node.op), node.right))
        node = node.left
    return [node, *reversed(rest)]


def _children(node) -> list:
    """The sub-expressions one level of nesting below `node` (a chain's operands)."""
    chain = _chain(node)
    if chain is not None:
        return [chain[0], *(operand for _, operand in chain[1:])]
    return list(ast.iter_child_nodes(node))


def _depth(root) -> int:
    """The nesting depth of an expression, by an explicit stack (no recursion)."""
    deepest, stack = 0, [(root, 1)]
    while stack:
        node, depth = stack.pop()
        deepest = max(deepest, depth)
        if depth <= MAX_DEPTH:  # past the limit the answer is known
            stack.extend((child, depth + 1) for child in _children(node) if isinstance(child, ast.expr))
    return deepest


def _compiler(variable: str, text: str):
    def fail(what: str):
        raise ExpressionError(f"{what} is not allowed in {_short(text)}; allowed: {allowed(variable)}")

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
        chain = _chain(node)
        if chain is not None:
            return _fold(build(chain[0]), [(_BINARY[op], build(operand)) for op, operand in chain[1:]])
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
