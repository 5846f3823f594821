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
    """At most ``size`` built values by key and, with ``budget`` and ``weigh`` (a value's
    memory estimate [bytes]), at most ``budget`` bytes of them: the least recently used are
    evicted (the newest value is always kept, however large)."""

    def __init__(
        self,
        name: str,
        size: int,
        budget: float | None = None,
        weigh: Callable[[T], float] | None = None,
        on_evict: Callable[[], None] | None = None,
    ) -> None:
        if size < 1:
            raise ValueError(f"{name}: a cache of {size} entries holds nothing")
        if (budget is None) != (weigh is None):
            raise ValueError(f"{name}: a byte budget needs a weight of each value, and back")
        self.name, self.size, self.budget, self._weigh = name, size, budget, weigh
        self._on_evict = on_evict  # called after values were evicted (outside the lock)
        self._values: OrderedDict[Hashable, T] = OrderedDict()  # least recently used first
        self._weights: dict[Hashable, float] = {}
        self._building: dict[Hashable, threading.Lock] = {}
        self._lock = threading.Lock()  # guards the dicts; never held during a build
        self.builds = 0  # how many values were built (a hit builds none)
        self.evictions = 0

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
            weight = self._weigh(value) if self._weigh is not None else 0.0
            evicted = []
            with self._lock:
                self._values[key] = value
                self._weights[key] = weight
                self._building.pop(key, None)
                self.builds += 1
                while len(self._values) > 1 and (
                    len(self._values) > self.size
                    or (self.budget is not None and sum(self._weights.values()) > self.budget)
                ):
                    old, gone = self._values.popitem(last=False)
                    evicted.append(gone)
                    self._weights.pop(old, None)
                    self.evictions += 1
            if evicted and self._on_evict is not None:
                del evicted, gone  # the last references this cache held
                self._on_evict()
            return value, False

    def discard(self, key: Hashable) -> None:
        """Drop ``key``'s value if it is held (a value that a better build replaced)."""
        with self._lock:
            gone = self._values.pop(key, None)
            self._weights.pop(key, None)
        if gone is not None and self._on_evict is not None:
            del gone  # the last reference this cache held
            self._on_evict()

    def evict_oldest(self) -> bool:
        """Evict the least recently used value (to make room in the process's memory, see
        planner.runtime.Runtime.fit); False when the cache is empty."""
        with self._lock:
            if not self._values:
                return False
            old, gone = self._values.popitem(last=False)
            self._weights.pop(old, None)
            self.evictions += 1
        del gone  # the last reference this cache held
        if self._on_evict is not None:
            self._on_evict()
        return True

    @property
    def weight(self) -> float:
        """The estimated bytes of the values held (0 without ``weigh``)."""
        with self._lock:
            return float(sum(self._weights.values()))

    def __contains__(self, key: Hashable) -> bool:
        with self._lock:
            return key in self._values

    def __len__(self) -> int:
        with self._lock:
            return len(self._values)

    def clear(self) -> None:
        with self._lock:
            self._values.clear()
            self._weights.clear()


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
