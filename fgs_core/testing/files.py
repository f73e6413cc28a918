"""A full disk made real for tests: a kernel limit on the size of this process's files."""

from __future__ import annotations

import contextlib
import resource
from typing import Iterator

__all__ = ["file_size_limit"]


@contextlib.contextmanager
def file_size_limit(nbytes: int) -> Iterator[None]:
    """No file of this process may grow past ``nbytes`` inside the block (``RLIMIT_FSIZE``: a
    write past it fails with EFBIG, as the kernel fails a write to a full disk)."""
    soft, hard = resource.getrlimit(resource.RLIMIT_FSIZE)
    resource.setrlimit(resource.RLIMIT_FSIZE, (nbytes, hard))
    try:
        yield
    finally:
        resource.setrlimit(resource.RLIMIT_FSIZE, (soft, hard))
