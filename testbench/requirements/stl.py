"""STL formulas parsed and judged by rtamt, in discrete time at the trace's sampling period.

rtamt parses a formula (once per machine: ``parse_cache``) and defines what it means; its
tree is evaluated by the numpy kernels of ``kernels`` (rtamt's own interpreter for the
operators they do not cover). The trace is sampled at the base step (0.01 s) and read in
rtamt's discrete time at that period: a time bound in seconds (``eventually[0:12]``,
``always[0:1.5]``) covers the samples within it, both ends included (``[0:1]`` is 101
samples at 0.01 s) and must be a whole number of samples. A bounded window that runs past
the end of the trace is cut there (``always`` judges what is left, ``eventually`` fails
unless it happened).

rtamt (and its ANTLR runtime) is imported on first use, never when no requirement is set,
nor when every formula's parse is in the parse cache (``parse_cache``).
"""

from __future__ import annotations

import contextlib
import functools
import io
import re
import warnings
from collections.abc import Iterable, Mapping, Sequence
from fractions import Fraction
from typing import Any

import numpy as np

from testbench.core.errors import ScenarioError
from testbench.core.quantile import quantile
from testbench.core.suggest import did_you_mean
from testbench.requirements import parse_cache
from testbench.requirements.kernels import ARITY, KERNELS, Node, NumpyVisitor
from testbench.requirements.parse_cache import Parsed
from testbench.requirements.requirement import HOLDS_AT, Requirement, Verdict

NS_PER_S = 1_000_000_000
OPERATORS = ("always", "eventually", "historically", "once", "since", "until", "and", "or",
             "not", "implies", "iff", "xor", "rise", "fall", "prev", "next", "abs", "sqrt",
             "exp", "pow")
"""rtamt's words, so that a misspelt operator gets its suggestion too."""


def check(requirements: Sequence[Requirement], names: Iterable[str],
          period: float | None = None) -> None:
    """Parse every formula before the run: a syntax error, a signal not in ``names`` or a
    time bound that is not a whole number of ``period`` (s) is a ``ScenarioError``."""
    known = set(names)
    for requirement in requirements:
        _compile(requirement, known, period)


def evaluate(requirements: Sequence[Requirement],
             signals: Mapping[str, np.ndarray]) -> list[Verdict]:
    """One verdict per requirement, on ``signals`` (the run's, with the time as ``"t"``)."""
    if not requirements:
        return []
    t = np.asarray(signals["t"], dtype=float)
    period = sampling_period(t)
    verdicts = []
    for requirement in requirements:
        compiled = _compile(requirement, set(signals), period)
        verdicts.append(_judge(requirement, compiled, period, t, signals))
    return verdicts


def sampling_period(t: np.ndarray) -> float:
    """The trace's (uniform) sampling period in s; 1 for a trace of fewer than 2 rows."""
    if len(t) < 2:
        return 1.0
    steps = np.diff(t)
    period = quantile(np.sort(steps), 0.5)
    # np.allclose(steps, period, rtol=1e-6, atol=1e-12) written out: a third of its cost
    if not np.all(np.abs(steps - period) <= 1e-12 + 1e-6 * abs(period)):
        raise ScenarioError("requirements: the trace is not sampled uniformly "
                            f"(steps from {steps.min():g} to {steps.max():g} s)")
    return period


def _identifier_tokens(formula: str) -> list[Any]:
    with _quiet():
        from antlr4 import InputStream  # rtamt's parser runtime
        from rtamt.antlr.parser.stl.StlLexer import StlLexer

        lexer = StlLexer(InputStream(formula))
    lexer.removeErrorListeners()  # a bad character is the parser's error, with its place
    return [t for t in lexer.getAllTokens() if t.type == StlLexer.Identifier]


def signals_of(requirement: Requirement) -> list[str]:
    """The signal names a requirement's formula reads, in order."""
    kept = _kept(requirement.formula)
    return list(kept.aliases if kept else _aliased(requirement.formula)[1])


@functools.lru_cache(maxsize=256)
def _kept(formula: str) -> Parsed | None:
    """The parse cache's entry for ``formula``, read once per process."""
    return parse_cache.load(formula)


@functools.lru_cache(maxsize=256)
def _aliased(formula: str) -> tuple[str, dict[str, str]]:
    """The formula with every signal renamed to a plain identifier (rtamt reads ``a.b`` as
    a field of ``a``, so ``y.measured`` becomes ``y__measured``) and signal -> alias."""
    aliases: dict[str, str] = {}
    text, end = [], 0
    for token in _identifier_tokens(formula):
        alias = aliases.setdefault(token.text, token.text.replace(".", "__"))
        text += [formula[end:token.start], alias]
        end = token.stop + 1
    return "".join(text) + formula[end:], aliases


def _compile(requirement: Requirement, known: set[str], period: float | None) -> Parsed:
    """The parsed formula (from the parse cache, else rtamt's), its signals checked against
    ``known`` and (with ``period``) its time bounds against the sampling period."""
    compiled = _kept(requirement.formula)
    if compiled is None:
        formula, aliases = _aliased(requirement.formula)  # cached: do not change it
        _check_signals(requirement, aliases, known)
        with _quiet():
            from rtamt import RTAMTException
        try:
            compiled = _parse(requirement.formula, formula, tuple(aliases.items()))
        except RTAMTException as error:
            raise ScenarioError(f"{requirement.where}: {_message(error)}") from None
    else:
        _check_signals(requirement, compiled.aliases, known)
    if period is not None:
        step = Fraction(round(period * NS_PER_S))
        for bound, unit, ns in compiled.time_bounds:
            if (ns / step).denominator != 1:
                raise ScenarioError(
                    f"{requirement.where}: time bound {bound:g} {unit or 's'} is not a "
                    f"whole number of samples (the trace is sampled every {period:g} s)")
    return compiled


def _check_signals(requirement: Requirement, aliases: Mapping[str, str],
                   known: set[str]) -> None:
    for name in aliases:
        if name not in known:
            raise ScenarioError(f"{requirement.where}: unknown signal {name!r}"
                                f"{did_you_mean(name, [*known, *OPERATORS])}; "
                                f"signals: {', '.join(sorted(known))}")


@functools.lru_cache(maxsize=256)
def _parse(original: str, formula: str, aliases: tuple[tuple[str, str], ...]) -> Parsed:
    """rtamt's parse of an aliased formula, once per process (a sweep's runs share it),
    kept in the parse cache under the ``original`` text for the next process."""
    with _quiet():
        import rtamt

        spec = rtamt.StlDiscreteTimeSpecification()
        for _, alias in aliases:
            spec.declare_var(alias, "float")
        spec.spec = formula
        spec.parse()
    root = spec.ast.specs[0]
    time_bounds = tuple(
        (float(bound), unit or "", Fraction(bound) * spec.ast.U[unit or spec.ast.unit])
        for node in _nodes(root) if hasattr(node, "begin") and hasattr(node, "end")
        for bound, unit in ((node.begin, node.begin_unit), (node.end, node.end_unit)))
    parsed = Parsed(formula, dict(aliases), _plain(root, spec.ast), time_bounds, spec)
    parse_cache.store(original, parsed)
    return parsed


def _plain(node: Any, ast: Any) -> Node:
    """rtamt's tree as the kernels' ``Node`` tree; a node without a kernel keeps its rtamt
    subtree as ``source``."""
    kind = type(node).__name__
    if kind not in KERNELS or (kind == "Variable" and node.field):
        return Node(kind, source=node)
    children = tuple(_plain(child, ast) for child in node.children[:ARITY.get(kind, 1)])
    if kind == "Variable":
        return Node(kind, var=node.var)
    if kind == "Constant":
        return Node(kind, val=float(node.val))
    if kind == "Predicate":  # its operator's enum is not rtamt's public one: by value
        from rtamt.semantics.enumerations.comp_oper import StlComparisonOperator

        return Node(kind, children, op=StlComparisonOperator(node.operator.value).name)
    if kind in ("TimedAlways", "TimedEventually"):
        begin = Fraction(node.begin) * ast.U[node.begin_unit or node.end_unit or ast.unit]
        end = Fraction(node.end) * ast.U[node.end_unit or ast.unit]
        return Node(kind, children, begin_ns=begin, end_ns=end)
    return Node(kind, children)


def _judge(requirement: Requirement, compiled: Parsed, period: float, t: np.ndarray,
           signals: Mapping[str, np.ndarray]) -> Verdict:
    """Robustness, verdict and time of violation of one parsed formula on the trace."""
    n = len(t)
    if n == 0:
        return Verdict(requirement.name, requirement.formula, float("nan"), False, None,
                       t, np.empty(0))
    visitor = NumpyVisitor(compiled.spec, round(period * NS_PER_S))
    values = {alias: np.asarray(signals[name], dtype=float)
              for name, alias in compiled.aliases.items()}
    root = compiled.tree
    kind = root.kind
    quiet = _quiet() if compiled.needs_rtamt else contextlib.nullcontext()
    with quiet:  # rtamt's interpreter: only for the operators left to it
        if kind in ("Always", "TimedAlways"):  # its body's margin over time, min in the window
            rho = visitor.evaluate(root.children[0], values)
            first, last = visitor.bounds(root) if kind == "TimedAlways" else (0, n - 1)
            inside = rho[first:min(last, n - 1) + 1]
            robustness = float(np.fmin.reduce(inside)) if len(inside) else float("inf")
        else:
            rho = visitor.evaluate(root, values)
            first, last = 0, n - 1
            robustness = float(rho[0])
    holds = bool(robustness >= HOLDS_AT)
    violated_at = None
    if not holds and kind in ("Eventually", "TimedEventually"):  # when its chance ran out
        end = visitor.bounds(root)[1] if kind == "TimedEventually" else n - 1
        violated_at = float(t[min(end, n - 1)])
    elif not holds:
        bad = np.flatnonzero(rho[first:last + 1] < HOLDS_AT)  # a NaN sample: no evidence
        violated_at = float(t[first + bad[0]]) if len(bad) else float(t[first])
    return Verdict(requirement.name, requirement.formula, robustness, holds, violated_at,
                   t, rho)


def _nodes(node: Any) -> Iterable[Any]:
    yield node
    for child in node.children:
        yield from _nodes(child)


def _message(error: Exception) -> str:
    """rtamt's message, one line, without its prefix and the token list of ANTLR."""
    text = str(error).replace("RTAMT Exception:", "").strip().splitlines()[0]
    text = text.split(" expecting ")[0]
    place = re.match(r"(\d+):(\d+): Syntax ERROR, (.*)", text)
    return f"syntax error at column {int(place[2]) + 1}: {place[3]}" if place else text


@contextlib.contextmanager
def _quiet():
    """rtamt prints a version note of its ANTLR code, logs implicit declarations, and its
    ANTLR code imports the deprecated typing.io."""
    import logging  # 2 ms, for rtamt only: a run whose parses are cached needs none of this

    logger = logging.getLogger()
    level = logger.level
    logger.setLevel(logging.ERROR)
    try:
        with contextlib.redirect_stdout(io.StringIO()), warnings.catch_warnings():
            warnings.simplefilter("ignore", DeprecationWarning)
            yield
    finally:
        logger.setLevel(level)
