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
"""

from __future__ import annotations

from collections.abc import Callable
from fractions import Fraction
from typing import Any

import numpy as np

Array = np.ndarray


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
    """Evaluates a parsed rtamt specification's nodes on numpy signals."""

    def __init__(self, spec: Any, period_ns: int) -> None:
        self.spec = spec
        self.period = Fraction(period_ns)
        self.signals: dict[str, Array] = {}
        self._fallback: Any = None
        self._kernels = _kernels()

    def evaluate(self, node: Any, signals: dict[str, Array]) -> Array:
        """The robustness of ``node`` at every sample of ``signals`` (alias -> array)."""
        self.signals = signals
        self.length = len(next(iter(signals.values()))) if signals else 0
        return self.visit(node)

    def visit(self, node: Any) -> Array:
        kernel = self._kernels.get(type(node).__name__)
        if kernel is None or (type(node).__name__ == "Variable" and node.field):
            return self._rtamt(node)
        return kernel(self, node)

    def bounds(self, node: Any) -> tuple[int, int]:
        """A bounded operator's window in samples (its bounds are whole samples: checked
        when the formula was compiled)."""
        unit = self.spec.ast.U
        default = self.spec.ast.unit
        begin = Fraction(node.begin) * unit[node.begin_unit or node.end_unit or default]
        end = Fraction(node.end) * unit[node.end_unit or default]
        return int(begin / self.period), int(end / self.period)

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


def _kernels() -> dict[str, Callable[[NumpyVisitor, Any], Array]]:
    from rtamt.semantics.enumerations.comp_oper import StlComparisonOperator as Op

    def unary(f: Callable[[Array], Array]) -> Callable[[NumpyVisitor, Any], Array]:
        return lambda v, node: f(v.visit(node.children[0]))

    def binary(f: Callable[[Array, Array], Array]) -> Callable[[NumpyVisitor, Any], Array]:
        return lambda v, node: f(v.visit(node.children[0]), v.visit(node.children[1]))

    def predicate(v: NumpyVisitor, node: Any) -> Array:
        left, right = v.visit(node.children[0]), v.visit(node.children[1])
        op = node.operator.value
        if op in (Op.LESS.value, Op.LEQ.value):
            return right - left
        if op in (Op.GREATER.value, Op.GEQ.value):
            return left - right
        return -np.abs(left - right) if op == Op.EQ.value else np.abs(left - right)

    def timed(op: Callable[[Array, Array], Array], fill: float):
        def kernel(v: NumpyVisitor, node: Any) -> Array:
            begin, end = v.bounds(node)
            return window(v.visit(node.children[0]), begin, end, op, fill)
        return kernel

    def reverse_accumulate(op: np.ufunc) -> Callable[[Array], Array]:
        return lambda x: op.accumulate(x[::-1])[::-1]

    return {
        "Variable": lambda v, node: np.asarray(v.signals[node.var], dtype=float),
        "Constant": lambda v, node: np.full(v.length, float(node.val)),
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
