"""Giving freed memory back to the system: glibc's ``malloc_trim``. A plan frees hundreds of MB
of small objects (CasADi evaluations, numpy temporaries, evicted NLPs) that glibc otherwise
keeps in its arenas (bench/soak.py: the server's, and each guess worker's, resident memory grew
through a 10 minute soak with every cache bounded)."""

from __future__ import annotations

import ctypes


def _libc_trim():
    """glibc's malloc_trim, or None off glibc."""
    try:
        return ctypes.CDLL("libc.so.6").malloc_trim
    except (OSError, AttributeError):
        return None


_MALLOC_TRIM = _libc_trim()


def trim() -> None:
    """Return the heap's free pages to the system (nothing off glibc)."""
    if _MALLOC_TRIM is not None:
        _MALLOC_TRIM(0)
