"""What a plan did or found that its user should know, as values: a :class:`Note` has a stable
``kind``, a sentence, and the dense-check faults that caused it (planner.verify.Fault values);
the response's text is rendered from them (``str(note)``), so code and tests read the kind and
the faults, never the wording."""

from __future__ import annotations

import math
from dataclasses import dataclass

from planner.verify import Fault

KINDS = frozenset(
    {
        "robot_loaded",  # a request's own robot description was loaded for it
        "nlp_built",  # the NLP of this problem shape was built for this request
        "initial_guess",  # the plan came from a structured guess other than the straight one
        "refinement_deferred",  # the NLP that refines a motion on more segments is being built
        "warm_start",  # the NLP was solved from a nearby plan solved before (planner.library)
        "nlp_tightened",  # the NLP was solved again with tighter bounds (faults between samples)
        "nlp_salvaged",  # IPOPT stopped short of convergence; its nearly feasible last iterate
        # was made a consistent spline and verified
        "shaper_chosen",  # shaper "auto" chose from the frequency band
        "shaping_retimed",  # a shaped motion over a limit: the NLP motion re-timed before shaping
        "slowed",  # a motion over a limit: the NLP motion slowed uniformly
        "resolved",  # a motion that lost clearance: the NLP solved again with a larger margin
        "method",  # what method "nlp" or "dp" did
        "robust_band",  # "nlp" or "dp" made calm over the request's frequency band
        "nlp_solve",  # method "nlp": one solve, its iterations, motion and simulated residual
        "auto_choice",  # which method "auto" chose, and what each gave
        "tilt",  # the container followed its liquid
        "tilt_replanned",  # a tilted motion over a limit: planned again slower
        "spill_replanned",  # a wave over the rim: planned again gentler
        "no_rim",  # a pendulum only: no wave height was checked
    }
)


@dataclass(frozen=True)
class Note:
    """kind: one of KINDS; text: the sentence; faults: the dense check's faults that caused it
    (rendered in brackets after the text)."""

    kind: str
    text: str
    faults: tuple[Fault, ...] = ()

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise ValueError(f"unknown note kind {self.kind!r}")

    def __str__(self) -> str:
        if not self.faults:
            return self.text
        return f"{self.text} ({'; '.join(f.message for f in self.faults)})"


def path_fault(message: str, joint: str | None = None) -> Fault:
    """A fault that the dense check did not measure (the shaped path left the workspace; its
    subject is the joint whose range it left, when the IK names one)."""
    return Fault("workspace", joint or "path", math.nan, math.nan, message)
