"""Expressions from scenario files, parsed by a whitelist over Python's `ast` - never evaluated.

Allowed: numbers, the one variable (t or u), pi, + - * / ** (and unary + -), and the functions
sin cos tan exp log sqrt abs of one argument. Anything else (names, attributes, subscripts,
keywords, comparisons, lambdas, ...) is an `ExpressionError` that says what is allowed.

Size limits, so that every expression gives a result or an `ExpressionError`: at most
`MAX_LENGTH` characters, and at most `MAX_DEPTH` levels of nesting, where a chain of + and -
(or of * and /) counts as one level however long it is. A long sum is split at its top-level
+ and - (and each term at its top-level * and /) by Python's `tokenize` before `ast` parses the
pieces, and evaluated by a loop: a sum of thousands of terms is fine, where one `ast` tree of
it would exceed Python's recursion limit. At most `MAX_NODES` numbers, variables, operators and
calls in all: what is compiled is bounded, not only what is read (a sum of ~10 000 terms made
XLA's compile of the closed loop crash the process).

A parsed expression is a `Formula`: its postfix program, compared and hashed by value and shown
by value, so that two runs of one formula (in one process or two) are one compiled program
(`simulation.ExportedSolveCache` finds a solve by what its static parts print). Its constant
parts are checked when it is parsed: a division by zero, an overflow, a negative base to a
fractional power or a function outside its domain is an `ExpressionError`, not a failure
later."""

from __future__ import annotations

import ast
import dataclasses
import io
import math
import operator
import tokenize
from collections.abc import Callable

from .._errors import PathfollowError


def _jnp(name: str) -> Callable:
    """jax.numpy's function `name`, looked up when called: parsing and checking a scenario needs
    no JAX (the command line's bad-input errors, issue 21)."""

    def f(x):
        from .._jax import jnp

        return getattr(jnp, name)(x)

    f.__name__ = f.__qualname__ = name
    return f


FUNCTIONS: dict[str, Callable] = {name: _jnp(name) for name in ("sin", "cos", "tan", "exp", "log", "sqrt", "abs")}
CONSTANTS = {"pi": math.pi}
#: the longest expression accepted (characters)
MAX_LENGTH = 50_000
#: the deepest nesting accepted: parentheses, calls, powers, unary signs (a chain of + - or of * / is one level)
MAX_DEPTH = 100
#: the most numbers, variables, operators and calls in one expression
MAX_NODES = 1000
_BINARY = {ast.Add, ast.Sub, ast.Mult, ast.Div, ast.Pow}
_UNARY = {ast.UAdd, ast.USub}
_BINARY_NAMES = {ast.Add: "+", ast.Sub: "-", ast.Mult: "*", ast.Div: "/", ast.Pow: "**"}
_BINARY_OPS = {"+": operator.add, "-": operator.sub, "*": operator.mul, "/": operator.truediv, "**": operator.pow}
_UNARY_OPS = {"+": operator.pos, "-": operator.neg}
#: the functions on constants, for the check at parse time (math raises outside the domain)
_CHECKS = {"sin": math.sin, "cos": math.cos, "tan": math.tan, "exp": math.exp, "log": math.log, "sqrt": math.sqrt,
           "abs": abs}
_CHAINS = ({ast.Add, ast.Sub}, {ast.Mult, ast.Div})


class ExpressionError(PathfollowError, ValueError):
    """An expression outside the whitelist, or not an expression at all."""


def allowed(variable: str) -> str:
    return (
        f"numbers, {variable}, pi, + - * / **, and {' '.join(FUNCTIONS)} of one argument"
    )


@dataclasses.dataclass(frozen=True)
class Formula:
    """A parsed expression of one variable as its postfix program: ("x",) the variable,
    ("c", value) a number, ("f", name) a function of the top value, ("u", op) a unary sign,
    ("b", op) a binary operator of the two top values. Called on x (a JAX array or a float), it
    evaluates the program by a loop over a stack, in the order the expression's text gives."""

    variable: str
    program: tuple[tuple, ...]

    def __call__(self, x):
        return _run(self.program, x, FUNCTIONS)

    def numpy(self, x):
        """The formula at x (floats or NumPy arrays) with NumPy's functions: on the host, no JAX."""
        import numpy as np

        return _run(self.program, x, {name: getattr(np, name) for name in FUNCTIONS})


def _run(program, x, functions):
    stack = []
    for op in program:
        kind = op[0]
        if kind == "x":
            stack.append(x)
        elif kind == "c":
            stack.append(op[1])
        elif kind == "f":
            stack.append(functions[op[1]](stack.pop()))
        elif kind == "u":
            stack.append(_UNARY_OPS[op[1]](stack.pop()))
        else:
            right = stack.pop()
            stack.append(_BINARY_OPS[op[1]](stack.pop(), right))
    return stack.pop()


class _Variable:
    """The variable in `_check_constants`' evaluation: any operation on it is not a constant."""

    def _any(self, *args):
        return self

    __add__ = __radd__ = __sub__ = __rsub__ = __mul__ = __rmul__ = _any
    __truediv__ = __rtruediv__ = __pow__ = __rpow__ = __pos__ = __neg__ = _any


def _check_constants(formula: Formula, text: str) -> None:
    """Evaluate the formula's constant parts as exact Python floats: each must be a finite real
    number (what they would compute inside the solve otherwise: inf, nan, or a complex number
    cut to its real part)."""
    what = f"{_short(text)} has a constant part that is not a finite real number"

    def function(name):
        check = _CHECKS[name]

        def f(v):
            if isinstance(v, _Variable):
                return v
            try:
                return check(v)
            except ValueError:
                raise ExpressionError(f"{what} ({name} of {v:g} is outside its domain)") from None
            except OverflowError:
                raise ExpressionError(f"{what} (an overflow past {_LARGEST:g}: {name} of {v:g})") from None

        return f

    checks = {name: function(name) for name in FUNCTIONS}
    stack = []
    for op in formula.program:
        if op[0] == "x":
            stack.append(_Variable())
            continue
        if op[0] == "c":
            stack.append(op[1])
            continue
        args = [stack.pop()] if op[0] in ("f", "u") else [stack.pop(-2), stack.pop()]
        try:
            if op[0] == "f":
                value = checks[op[1]](args[0])
            elif op[0] == "u":
                value = _UNARY_OPS[op[1]](args[0])
            else:
                value = _BINARY_OPS[op[1]](*args)
        except ZeroDivisionError:
            raise ExpressionError(f"{what} (a division by zero)") from None
        except OverflowError:
            raise ExpressionError(f"{what} (an overflow past {_LARGEST:g})") from None
        if isinstance(value, complex):
            raise ExpressionError(f"{what} (a negative number to a fractional power)") from None
        if not isinstance(value, _Variable) and not math.isfinite(value):
            raise ExpressionError(f"{what} (an overflow past {_LARGEST:g})") from None
        stack.append(value)


_LARGEST = 1.7976931348623157e308


def parse_expression(text: str, variable: str) -> Formula:
    """A JAX-traceable function of `variable` computing `text` (a `Formula`)."""
    if not isinstance(text, str) or not text.strip():
        raise ExpressionError(f"expected an expression in {variable}, e.g. '0.1*{variable}'")
    text = " ".join(text.split("\n")).strip()
    if len(text) > MAX_LENGTH:
        raise ExpressionError(f"the expression is {len(text)} characters long; at most {MAX_LENGTH} are allowed")
    program = _Parser(text, variable).sum(text)
    if len(program) > MAX_NODES:
        raise ExpressionError(f"{_short(text)} has {len(program)} numbers, variables, operators and calls; at "
                              f"most {MAX_NODES} are allowed")
    formula = Formula(variable, program)
    _check_constants(formula, text)
    return formula


class _Parser:
    """`parse_expression`'s pieces: a sum of terms, a term of factors, a factor by `ast`."""

    def __init__(self, text: str, variable: str):
        self.text, self.variable = text, variable

    def fail(self, why: str):
        raise ExpressionError(f"{_short(self.text)} is not a valid expression ({why}); allowed: {allowed(self.variable)}")

    def sum(self, text: str) -> tuple:
        return self._chain(text, {"+", "-"}, self.term)

    def term(self, text: str) -> tuple:
        return self._chain(text, {"*", "/"}, self.factor)

    def _chain(self, text: str, ops: set[str], part: Callable) -> tuple:
        """The postfix program of a chain: first, then each operand followed by its operator."""
        pieces = self._split(text, ops)
        program = list(part(pieces[0][1]))
        for op, piece in pieces[1:]:
            program.extend(part(piece))
            program.append(("b", op))
            if len(program) > MAX_NODES:  # known to be too large: stop before reading the rest
                raise ExpressionError(f"{_short(self.text)} has more than {MAX_NODES} numbers, variables, "
                                      f"operators and calls; at most {MAX_NODES} are allowed")
        return tuple(program)

    def _split(self, text: str, ops: set[str]) -> list[tuple[str | None, str]]:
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

    def factor(self, text: str) -> tuple:
        try:
            tree = ast.parse(text.strip(), mode="eval")
        except (SyntaxError, ValueError) as err:
            if "integer string conversion" in str(err):  # more digits than Python converts
                self.fail(f"a number larger than {_LARGEST:g}, the largest allowed")
            self.fail(err.msg if isinstance(err, SyntaxError) else str(err))
        except (RecursionError, MemoryError):
            raise ExpressionError(f"{_short(self.text)} is nested too deeply to parse "
                                  f"(at most {MAX_DEPTH} levels)") from None
        if _depth(tree.body) > MAX_DEPTH:
            raise ExpressionError(f"{_short(self.text)} is nested more than {MAX_DEPTH} levels deep, the most "
                                  "allowed (a chain of + - or of * / counts as one level)")
        return _compiler(self.variable, self.text)(tree.body)


def _unparsed(node) -> str:
    """The source of an AST node for a message; a node too deep for ast.unparse's recursion (a long
    + chain inside a comparison is one level for MAX_DEPTH, hundreds for unparse) by its kind."""
    try:
        return ast.unparse(node)
    except (RecursionError, MemoryError):
        return f"a {type(node).__name__.lower()} too deep to show"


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
    """`ast` node -> its postfix program (a `Formula`'s), for the whitelist only."""

    def fail(what: str):
        raise ExpressionError(f"{what} is not allowed in {_short(text)}; allowed: {allowed(variable)}")

    def build(node) -> tuple:
        if isinstance(node, ast.Constant):
            if isinstance(node.value, bool) or not isinstance(node.value, int | float):
                fail(f"the constant {_short(repr(node.value))}")
            try:
                value = float(node.value)
            except OverflowError:
                raise ExpressionError(f"the number {_short(str(node.value))} in {_short(text)} is larger than "
                                      f"{_LARGEST:g}, the largest allowed") from None
            if not math.isfinite(value):
                raise ExpressionError(f"a number in {_short(text)} is larger than {_LARGEST:g}, the largest "
                                      "allowed") from None
            return (("c", value),)
        if isinstance(node, ast.Name):
            if node.id == variable:
                return (("x",),)
            if node.id in CONSTANTS:
                return (("c", CONSTANTS[node.id]),)
            fail(f"the name {_short(node.id)}")
        chain = _chain(node)
        if chain is not None:
            program = list(build(chain[0]))
            for op, operand in chain[1:]:
                program.extend(build(operand))
                program.append(("b", _BINARY_NAMES[op]))
            return tuple(program)
        if isinstance(node, ast.BinOp) and type(node.op) in _BINARY:
            return (*build(node.left), *build(node.right), ("b", _BINARY_NAMES[type(node.op)]))
        if isinstance(node, ast.UnaryOp) and type(node.op) in _UNARY:
            return (*build(node.operand), ("u", "-" if isinstance(node.op, ast.USub) else "+"))
        if isinstance(node, ast.Call):
            if not isinstance(node.func, ast.Name) or node.func.id not in FUNCTIONS:
                name = node.func.id if isinstance(node.func, ast.Name) else _unparsed(node.func)
                fail(f"a call to {_short(name)}")
            if node.keywords or len(node.args) != 1:
                fail(f"{node.func.id} with other than one positional argument")
            return (*build(node.args[0]), ("f", node.func.id))
        fail(f"{type(node).__name__} ({_short(_unparsed(node))})")

    return build
