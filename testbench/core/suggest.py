"""'Did you mean ...?' hints for error messages that name an unknown variable or model."""

from __future__ import annotations

import difflib
from collections.abc import Iterable


def did_you_mean(name: str, candidates: Iterable[str]) -> str:
    """`` (did you mean 'steer'?)`` for the closest candidate, or ``""`` if none is close."""
    matches = difflib.get_close_matches(name, list(candidates), n=1, cutoff=0.6)
    return f" (did you mean {matches[0]!r}?)" if matches else ""


def unknown_parameters(given: Iterable[str], known: Iterable[str], where: str) -> str | None:
    """One line naming the first unknown parameter, the known ones and a suggestion; or None."""
    known = list(known)
    for name in given:
        if name not in known:
            return (f"{where}: unknown parameter {name!r}{did_you_mean(name, known)}; "
                    f"known parameters: {', '.join(known)}")
    return None
