"""Denormals flushed to zero for a block of PyTorch work, and the calling thread's own
floating-point mode given back after it.

``torch.set_flush_denormal(True)`` switches the calling thread's SSE control register to
flush denormals (FTZ and DAZ) and returns whether it could, not the mode it found: code that
passed its result back to it left the thread flushing denormals for good, and everything the
thread computed later (scipy's KD-tree build among it, which then recursed until the stack
overflowed) ran in that mode. ``flushed_denormals`` saves the thread's whole floating-point
environment with C's ``fegetenv`` and restores it with ``fesetenv``; where the C library does
not offer them, it turns flushing off again (PyTorch's default).
"""

from __future__ import annotations

import contextlib
import ctypes
import ctypes.util
from typing import Iterator

__all__ = ["flushed_denormals", "flushes_denormals"]

_FENV_BYTES = 512  # larger than fenv_t on any platform (x86-64 glibc: 32 bytes)
_libm = None


def _fenv_functions():
    global _libm
    if _libm is None:
        try:
            name = ctypes.util.find_library("m")
            lib = ctypes.CDLL(name) if name else ctypes.CDLL(None)
            lib.fegetenv.argtypes = lib.fesetenv.argtypes = [ctypes.c_void_p]
            lib.fegetenv.restype = lib.fesetenv.restype = ctypes.c_int
            _libm = lib
        except (OSError, AttributeError):
            _libm = False
    return _libm or None


@contextlib.contextmanager
def flushed_denormals() -> Iterator[None]:
    """Within the block, the calling thread flushes denormals to zero; after it, the thread's
    floating-point environment is the one it had before (also when the block raises)."""
    import torch

    lib = _fenv_functions()
    saved = ctypes.create_string_buffer(_FENV_BYTES) if lib is not None else None
    if saved is not None and lib.fegetenv(saved) != 0:
        saved = None
    torch.set_flush_denormal(True)
    try:
        yield
    finally:
        if saved is None or lib.fesetenv(saved) != 0:
            torch.set_flush_denormal(False)


def flushes_denormals() -> bool:
    """Whether the calling thread flushes denormals now (a denormal times one reads zero)."""
    import numpy as np

    tiny = np.array([5e-324], dtype=np.float64)  # the smallest positive denormal
    return bool((tiny * np.float64(1.0))[0] == 0.0)
