"""A request to stop, shared by a plan's processes: the guesses solved side by side stop once one
has won (planner.runtime.Runtime.race), and a plan's solves stop when its request is given up.

A :class:`Cancel` is a file name: setting it creates the file, and every IPOPT iteration
(planner.nlp.DeadlineCallback) asks whether it exists, a stat call of about a microsecond. It
pickles as its name, so a worker process sees the same flag with nothing to attach or clean up
but the file, which :meth:`close` removes. ``parent``: a flag that sets this one too (a race
within a request that may itself be given up).
"""

from __future__ import annotations

import os
import tempfile
import uuid

_DIR = tempfile.gettempdir()


class Cancel:
    """A stop flag for solves in this process and in the worker processes."""

    def __init__(self, parent: Cancel | None = None, _path: str | None = None) -> None:
        self.path = _path or os.path.join(_DIR, f"slosh-cancel-{uuid.uuid4().hex}")
        self.parent = parent

    def set(self) -> None:
        """Ask every solve that checks this flag to stop at its next iteration."""
        with open(self.path, "a"):
            pass

    def is_set(self) -> bool:
        return os.path.exists(self.path) or (self.parent is not None and self.parent.is_set())

    def close(self) -> None:
        """Remove the flag's file (the flag reads as not set again)."""
        try:
            os.unlink(self.path)
        except FileNotFoundError:
            pass

    def __reduce__(self):
        return (Cancel, (self.parent, self.path))

    def __repr__(self) -> str:
        return f"Cancel({'set' if self.is_set() else 'clear'})"
