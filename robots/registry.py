"""Robots by name: ``robots.get("pa10")``, ``robots.names()``."""

from __future__ import annotations

from collections.abc import Callable
from functools import cache

from robots.base import Robot
from robots.pa10 import PA10

_FACTORIES: dict[str, Callable[[], Robot]] = {"pa10": PA10}


def names() -> tuple[str, ...]:
    return tuple(sorted(_FACTORIES))


@cache
def get(name: str) -> Robot:
    """The robot ``name`` (one shared instance); KeyError lists the known names."""
    try:
        return _FACTORIES[name]()
    except KeyError:
        raise KeyError(f"unknown robot {name!r}; known: {', '.join(names())}") from None
