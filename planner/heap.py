"""The process's memory: glibc's ``malloc_trim`` and the resident set. A plan frees hundreds of MB
of small objects (CasADi evaluations, numpy temporaries, evicted NLPs) that glibc otherwise
keeps in its arenas (bench/soak.py: the server's, and each guess worker's, resident memory grew
through a 10 minute soak with every cache bounded)."""

from __future__ import annotations

import ctypes
import os


def _libc_trim():
    """glibc's malloc_trim, or None off glibc."""
    try:
        return ctypes.CDLL("libc.so.6").malloc_trim
    except (OSError, AttributeError):
        return None


_MALLOC_TRIM = _libc_trim()
_PAGE = os.sysconf("SC_PAGE_SIZE") if hasattr(os, "sysconf") else 4096


def trim() -> None:
    """Return the heap's free pages to the system (nothing off glibc)."""
    if _MALLOC_TRIM is not None:
        _MALLOC_TRIM(0)


def resident(pid: int | str = "self") -> float | None:
    """The resident set of process ``pid`` (this one by default) [B], from Linux's
    ``/proc/PID/statm``; None where that cannot be read (another system, a process gone)."""
    try:
        with open(f"/proc/{pid}/statm") as f:
            return int(f.read().split()[1]) * _PAGE
    except (OSError, ValueError, IndexError):
        return None
