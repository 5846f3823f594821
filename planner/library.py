"""Solved plans kept for near repeats: a cell that moves the same container through the same
scene again and again, its start and goal a few mm off each time, warm-starts each plan from
the nearest plan it solved before instead of solving from the structured guesses.

A :class:`Library` holds at most ``size`` entries (the least recently used evicted). An entry is
found for a request of the same scene and options (every field of the request but its start,
goal and deadline, and the robot model's digest: :func:`key`) whose start and goal in joints
each lie within LIBRARY_JOINT_RADIUS of the entry's on every joint. The warm start is only a
start: its NLP solve and its suppression are verified as every other plan is, and a warm start
that fails falls back to the full plan.
"""

from __future__ import annotations

import dataclasses
import threading
from collections import OrderedDict
from collections.abc import Hashable
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from planner import defaults

if TYPE_CHECKING:  # planner.runtime holds a Library, and planner.nlp imports the runtime
    from planner import nlp
    from planner.notes import Note


@dataclass(frozen=True)
class Retiming:
    """What method "shape" did to the NLP motion before shaping, for a warm start of the same.

    kind: "fixed_point" (planner.pipeline.method_shape.retime_for_shaping) or "timing_nlp"
    (planner.shapetime); duration: the NLP motion's duration [s] it was found for; stretch:
    (m,) the fixed point's dt'/dt on the NLP clock's grid [-]; solution: the re-timing NLP's
    primal-dual solution (x, lam_g, lam_x); motion_time: the fixed point's shaped motion [s]
    (a near repeat's fixed point stops once as fast)."""

    kind: str
    duration: float
    stretch: np.ndarray | None = None
    solution: tuple | None = None
    motion_time: float = 0.0


@dataclass(frozen=True)
class SwayStart:
    """What method "nlp" solved, for a warm start of the same: its pendulum NLP's last solution
    (primal-dual, SWAY_SEGMENTS segments) and the simulator's corrections of the model's end
    states it was solved with: offset (4,) [m, m/s], band_offset one (4,) per band pendulum;
    follow_offset (n_samples, 2) [m] those of a tilted NLP's follow rows (None: upright)."""

    solution: nlp.Solution
    offset: np.ndarray
    band_offset: tuple = ()
    follow_offset: np.ndarray | None = None


@dataclass(frozen=True)
class DPStart:
    """What method "dp" re-timed, for a warm start of the same: its horizon [s] and the DDP's
    inputs s''' (N,) [1/s^2] on its N steps (planner.retime.Retiming)."""

    horizon: float
    inputs: np.ndarray


@dataclass(frozen=True)
class Entry:
    """A verified plan: start and goal q0, qf (n_joints,) [rad]; the NLP solution its final
    motion came from, the candidate's name, the limits its NLP was solved with and its notes;
    the NLP's shape; what method "shape" did (None for other methods or a motion that passed
    as it was); what method "nlp" solved and what "dp" re-timed (None for other methods)."""

    q0: np.ndarray
    qf: np.ndarray
    solution: nlp.Solution
    name: str
    limits: nlp.Limits
    shape: nlp.Shape
    notes: tuple[Note, ...] = ()
    retiming: Retiming | None = None
    motion_time: float = 0.0  # [s] of the plan's final motion
    sway: SwayStart | None = None
    dp: DPStart | None = None

    def distance(self, q0: np.ndarray, qf: np.ndarray) -> float:
        """The largest joint difference [rad] of start and goal to this entry's."""
        return float(max(np.max(np.abs(q0 - self.q0)), np.max(np.abs(qf - self.qf))))


def key(robot, spec) -> Hashable:
    """What must match for a warm start: the robot model (its digest) and every field of the
    request but its robot's name, start, goal and deadline (obstacles, liquid, suppression,
    segments, limits, floor, margins), as text (numpy arrays print to 8 digits)."""
    rest = dataclasses.replace(spec, robot="", start=None, goal=None, deadline=0.0)
    return robot.digest, repr(rest)


class Library:
    """At most ``size`` entries, the least recently used evicted; safe to share between the
    plans of one process."""

    def __init__(self, size: int = defaults.LIBRARY_SIZE) -> None:
        if size < 0:
            raise ValueError(f"a library of {size} entries")
        self.size = size
        self._entries: OrderedDict[int, tuple[Hashable, Entry]] = OrderedDict()
        self._next = 0
        self._lock = threading.Lock()
        self.hits = 0
        self.misses = 0

    def near(self, k: Hashable, q0: np.ndarray, qf: np.ndarray) -> Entry | None:
        """The nearest entry of key ``k`` within LIBRARY_JOINT_RADIUS of start and goal, or
        None; a hit becomes the most recently used."""
        q0, qf = np.asarray(q0, dtype=float), np.asarray(qf, dtype=float)
        with self._lock:
            best, best_d = None, defaults.LIBRARY_JOINT_RADIUS
            for i, (ek, e) in self._entries.items():
                if ek != k or e.q0.shape != q0.shape:
                    continue
                d = e.distance(q0, qf)
                if d <= best_d:
                    best, best_d = i, d
            if best is None:
                self.misses += 1
                return None
            self._entries.move_to_end(best)
            self.hits += 1
            return self._entries[best][1]

    def add(self, k: Hashable, entry: Entry, warm: bool = False) -> None:
        """Keep ``entry`` under key ``k``. An entry of the same key within half the radius of it
        is replaced (a near repeat adds no entry of its own), unless ``entry`` was warm-started
        (``warm``) or its motion was slower by more than LIBRARY_SLOWER: then the old entry
        stays and ``entry`` is not kept. A plan solved from its guesses stays the anchor of its
        neighbourhood: warm starts handed on from warm starts drifted (on the 0.2 m pendulum
        one ran the re-timing NLP to its iteration limit where the anchor's solution took 10
        iterations), and one slower optimum would be handed on to every later repeat."""
        if self.size == 0:
            return
        with self._lock:
            for i, (ek, e) in list(self._entries.items()):
                if ek == k and e.q0.shape == entry.q0.shape:
                    if e.distance(entry.q0, entry.qf) <= 0.5 * defaults.LIBRARY_JOINT_RADIUS:
                        slower = entry.motion_time > (1.0 + defaults.LIBRARY_SLOWER) * e.motion_time
                        if warm or slower:
                            self._entries.move_to_end(i)
                            return
                        del self._entries[i]
            self._entries[self._next] = (k, entry)
            self._next += 1
            while len(self._entries) > self.size:
                self._entries.popitem(last=False)

    def __len__(self) -> int:
        with self._lock:
            return len(self._entries)

    def clear(self) -> None:
        with self._lock:
            self._entries.clear()
