"""One build cache for every compiled object the planner keeps between plans: the trajectory
NLPs, the shaped re-timing NLPs, the DP models, the compiled simulations and the ZV2lin designs.

A :class:`BuildCache` is bounded (the least recently used entry is evicted: bench/soak.py's
server grew without a bound) and builds under one lock per key: a long build never blocks the
lookups or the builds of other keys, and two requests of one new key build it once.

One key policy (:func:`key`): what fixes the structure of the compiled object, and, for a
robot's, the robot model's digest (``robot.digest``: its kinematic graph and capsules), never
the instance's ``id`` (which Python reuses after a robot is freed) nor its name alone (a robot
folder reloaded under one name may describe another arm). Every number that is a parameter of
the compiled object (limits, obstacles, the container's geometry, the pendulum) is left out: the
NLPs take them as parameters, so one build serves them all.

The caches that depend on a robot live in a :class:`planner.runtime.Runtime`, which the service
creates and passes down; those of robot-independent functions (``memo``) are process-wide.
"""

from __future__ import annotations

import functools
import threading
from collections import OrderedDict
from collections.abc import Callable, Hashable
from typing import Generic, TypeVar

T = TypeVar("T")


class BuildCache(Generic[T]):
    """At most ``size`` built values by key, the least recently used evicted."""

    def __init__(self, name: str, size: int) -> None:
        if size < 1:
            raise ValueError(f"{name}: a cache of {size} entries holds nothing")
        self.name, self.size = name, size
        self._values: OrderedDict[Hashable, T] = OrderedDict()  # least recently used first
        self._building: dict[Hashable, threading.Lock] = {}
        self._lock = threading.Lock()  # guards both dicts; never held during a build
        self.builds = 0  # how many values were built (a hit builds none)

    def get(self, key: Hashable, build: Callable[[], T]) -> tuple[T, bool]:
        """The value of ``key``, built by ``build()`` on first use; returns (value, hit)."""
        with self._lock:
            if key in self._values:
                self._values.move_to_end(key)
                return self._values[key], True
            lock = self._building.setdefault(key, threading.Lock())
        with lock:
            with self._lock:
                if key in self._values:  # built meanwhile by the caller that held the lock
                    self._values.move_to_end(key)
                    return self._values[key], True
            value = build()
            with self._lock:
                self._values[key] = value
                self._building.pop(key, None)
                self.builds += 1
                while len(self._values) > self.size:
                    self._values.popitem(last=False)
            return value, False

    def __contains__(self, key: Hashable) -> bool:
        with self._lock:
            return key in self._values

    def __len__(self) -> int:
        with self._lock:
            return len(self._values)

    def clear(self) -> None:
        with self._lock:
            self._values.clear()


def key(robot, *structure: Hashable) -> tuple:
    """The key of a robot's compiled object: its model's digest and the structure."""
    return (robot.digest, *structure)


def memo(size: int) -> Callable:
    """A process-wide BuildCache over a robot-independent function of hashable arguments (a
    compiled simulation of a fixed structure): ``f(*args)`` builds once per distinct args."""

    def wrap(fn: Callable[..., T]) -> Callable[..., T]:
        cache: BuildCache[T] = BuildCache(fn.__qualname__, size)

        @functools.wraps(fn)
        def cached(*args: Hashable) -> T:
            return cache.get(args, lambda: fn(*args))[0]

        cached.cache = cache  # type: ignore[attr-defined]
        return cached

    return wrap
