"""rtamt's discrete-time offline semantics on numpy arrays, for the operators a requirement
is mostly made of.

rtamt evaluates each operator in a Python loop over samples (a comparison tests its
operator's enum at every sample), which made five requirements on a 12 s trace cost ~3x the
run itself. This visitor walks the same parsed rtamt tree and computes the same values
with numpy: comparisons, arithmetic, ``not``/``and``/``or``/``implies``/``iff``/``xor``,
``always``/``eventually`` and their bounded forms (a window of samples ``[t + a, t + b]``
cut at the end of the trace, +inf / -inf beyond it, as rtamt pads). A NaN sample (the
last row of a failed plant, an overflow) is no evidence either way: minima and maxima pass
over it (rtamt's Python ``min`` gives an order-dependent answer there). Any other node
(``until``, ``since``, ``rise``, ``prev``, past-time operators) is handed, with its whole
subtree, to rtamt's own interpreter. ``tests/test_requirements.py`` holds the two equal on
random formulas and traces.

The visitor walks a ``Node`` tree, plain data made from rtamt's parse (``stl``): a tree
without a ``source`` (no rtamt node left in it) needs no rtamt to evaluate, and is what the
parse cache (``parse_cache``) keeps on disk, so that a warm run never imports rtamt.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from dataclasses import dataclass
from fractions import Fraction
from typing import Any

import numpy as np

Array = np.ndarray

KERNEL_VERSION = 1
"""The form of ``Node`` and the kernels' meaning: the parse cache's entries are keyed by it,
so bump it when either changes."""


@dataclass(frozen=True)
class Node:
    """One operator of a parsed formula, as the kernels need it: its rtamt class name
    (``kind``), its operands, and per kind the alias of a ``Variable``, the value of a
    ``Constant``, the comparison of a ``Predicate`` (rtamt's operator name: ``LESS``,
    ``GEQ``, ...) or a bounded operator's window in ns. ``source`` is rtamt's node where no
    kernel applies (its subtree goes to rtamt's interpreter)."""

    kind: str
    children: tuple[Node, ...] = ()
    var: str = ""
    val: float = 0.0
    op: str = ""
    begin_ns: Fraction = Fraction(0)
    end_ns: Fraction = Fraction(0)
    source: Any = None

    def walk(self) -> Iterator[Node]:
        yield self
        for child in self.children:
            yield from child.walk()

    def to_data(self) -> list[Any]:
        """JSON-ready: [kind, children, var, val, op, begin_ns, end_ns] (no ``source``)."""
        return [self.kind, [c.to_data() for c in self.children], self.var, self.val,
                self.op, str(self.begin_ns), str(self.end_ns)]

    @classmethod
    def from_data(cls, data: list[Any]) -> Node:
        kind, children, var, val, op, begin, end = data
        if kind not in KERNELS or len(children) != ARITY.get(kind, 1):
            raise ValueError(f"not a kernel's node: {kind!r} of {len(children)} operands")
        return cls(str(kind), tuple(cls.from_data(c) for c in children), str(var),
                   float(val), str(op), Fraction(begin), Fraction(end))


def window(x: Array, begin: int, end: int, op: Callable[[Array, Array], Array],
           fill: float) -> Array:
    """y[i] = op over x[i + begin .. i + end] (samples past the end are ``fill``), by
    doubling spans: O(n log(end - begin))."""
    n, width = len(x), end - begin + 1
    shifted = np.full(n + width - 1, fill)
    kept = max(n - begin, 0)
    shifted[:kept] = x[begin:begin + kept]
    cur, span = shifted, 1
    while 2 * span <= width:
        cur = op(cur[:-span], cur[span:])
        span *= 2
    return op(cur[:n], cur[width - span:width - span + n])


class NumpyVisitor:
    """Evaluates a ``Node`` tree on numpy signals; ``spec`` is rtamt's parsed specification,
    needed only by a tree with ``source`` nodes (None for a tree from the parse cache)."""

    def __init__(self, spec: Any, period_ns: int) -> None:
        self.spec = spec
        self.period = Fraction(period_ns)
        self.signals: dict[str, Array] = {}
        self._fallback: Any = None

    def evaluate(self, node: Node, signals: dict[str, Array]) -> Array:
        """The robustness of ``node`` at every sample of ``signals`` (alias -> array)."""
        self.signals = signals
        self.length = len(next(iter(signals.values()))) if signals else 0
        return self.visit(node)

    def visit(self, node: Node) -> Array:
        if node.source is not None:
            return self._rtamt(node.source)
        return KERNELS[node.kind](self, node)

    def bounds(self, node: Node) -> tuple[int, int]:
        """A bounded operator's window in samples (its bounds are whole samples: checked
        when the formula was compiled)."""
        return int(node.begin_ns / self.period), int(node.end_ns / self.period)

    def _rtamt(self, node: Any) -> Array:
        """rtamt's own interpreter on this subtree (fresh lists: it pads them in place)."""
        if self._fallback is None:
            self._fallback = self.spec.offline_interpreter
            self._fallback.set_ast(self.spec.ast)
            self.spec.set_ast_flag = True
            self.spec.set_sampling_period(int(self.period), "ns", 0.1)
        for name, values in self.signals.items():
            self.spec.ast.var_object_dict[name] = values.tolist()
        return np.asarray(self._fallback.visit(node, self.length), dtype=float)


def _kernels() -> dict[str, Callable[[NumpyVisitor, Node], Array]]:
    def unary(f: Callable[[Array], Array]) -> Callable[[NumpyVisitor, Node], Array]:
        return lambda v, node: f(v.visit(node.children[0]))

    def binary(f: Callable[[Array, Array], Array]) -> Callable[[NumpyVisitor, Node], Array]:
        return lambda v, node: f(v.visit(node.children[0]), v.visit(node.children[1]))

    def predicate(v: NumpyVisitor, node: Node) -> Array:
        left, right = v.visit(node.children[0]), v.visit(node.children[1])
        if node.op in ("LESS", "LEQ"):
            return right - left
        if node.op in ("GREATER", "GEQ"):
            return left - right
        return -np.abs(left - right) if node.op == "EQ" else np.abs(left - right)

    def timed(op: Callable[[Array, Array], Array], fill: float):
        def kernel(v: NumpyVisitor, node: Node) -> Array:
            begin, end = v.bounds(node)
            return window(v.visit(node.children[0]), begin, end, op, fill)
        return kernel

    def reverse_accumulate(op: np.ufunc) -> Callable[[Array], Array]:
        return lambda x: op.accumulate(x[::-1])[::-1]

    return {
        "Variable": lambda v, node: np.asarray(v.signals[node.var], dtype=float),
        "Constant": lambda v, node: np.full(v.length, node.val),
        "Predicate": predicate,
        "Abs": unary(np.abs), "Sqrt": unary(np.sqrt), "Exp": unary(np.exp),
        "Pow": binary(np.power), "Addition": binary(np.add),
        "Subtraction": binary(np.subtract), "Multiplication": binary(np.multiply),
        "Division": binary(np.divide),
        "Neg": unary(np.negative), "Conjunction": binary(np.fmin),
        "Disjunction": binary(np.fmax),
        "Implies": binary(lambda a, b: np.fmax(-a, b)),
        "Iff": binary(lambda a, b: -np.abs(a - b)), "Xor": binary(lambda a, b: np.abs(a - b)),
        "Always": unary(reverse_accumulate(np.fmin)),
        "Eventually": unary(reverse_accumulate(np.fmax)),
        "TimedAlways": timed(np.fmin, np.inf),
        "TimedEventually": timed(np.fmax, -np.inf),
    }


KERNELS = _kernels()
"""rtamt node class name -> its numpy kernel."""

ARITY = {"Variable": 0, "Constant": 0, **dict.fromkeys(
    ("Predicate", "Pow", "Addition", "Subtraction", "Multiplication", "Division",
     "Conjunction", "Disjunction", "Implies", "Iff", "Xor"), 2)}
"""Each kernel's number of operands (1 unless listed): what of rtamt's children a tree
keeps (rtamt's nodes may list an operand twice), and what a cache entry must hold."""
