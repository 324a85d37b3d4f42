"""'Did you mean ...?' hints for error messages that name an unknown variable or model."""

from __future__ import annotations

from collections.abc import Iterable


def closest(name: str, candidates: Iterable[str]) -> str | None:
    """The candidate ``name`` most likely meant: the same name in other letter case
    (``n`` for ``N``, which difflib scores 0), else difflib's closest; None if none is close."""
    import difflib  # with heapq ~1.3 ms: only for an error's hint

    candidates = list(candidates)
    same = [c for c in candidates if c.casefold() == name.casefold()]
    if same:
        return same[0]
    matches = difflib.get_close_matches(name, candidates, n=1, cutoff=0.6)
    return matches[0] if matches else None


def did_you_mean(name: str, candidates: Iterable[str]) -> str:
    """`` (did you mean 'steer'?)`` for the closest candidate, or ``""`` if none is close."""
    match = closest(name, candidates)
    return f" (did you mean {match!r}?)" if match is not None else ""


def unknown_parameters(given: Iterable[str], known: Iterable[str], where: str) -> str | None:
    """One line naming the first unknown parameter, the known ones and a suggestion; or None."""
    known = list(known)
    for name in given:
        if name not in known:
            return (f"{where}: unknown parameter {name!r}{did_you_mean(name, known)}; "
                    f"known parameters: {', '.join(known)}")
    return None
