"""An advisory lock on a run or bench directory, so two processes never write one directory.

``locked(directory)`` creates ``directory/.fgs.lock`` exclusively (``O_CREAT | O_EXCL``),
holding the owner's pid, host, start time and command line, and removes it on exit. A second
writer gets a ``RunDirLocked`` (a ``ConfigError``: one line, exit status 2) that names the
owner. A lock left by a process that is gone (same host, no such pid) is taken over, and the
``note`` of the returned lock says so. Locks from another host are never taken over: remove
the file by hand when that run is known to be dead. stdlib only.
"""

from __future__ import annotations

import contextlib
import json
import os
import socket
import sys
import time
from dataclasses import dataclass
from typing import Iterator

from fgs_core.errors import ConfigError

__all__ = ["LOCK_NAME", "RunDirLocked", "RunLock", "locked"]

LOCK_NAME = ".fgs.lock"


class RunDirLocked(ConfigError):
    """Another live process writes this directory."""


@dataclass
class RunLock:
    path: str
    note: str | None = None  # set when a stale lock was taken over


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # it exists, owned by someone else
        return True
    return True


def _owner() -> dict:
    return {"pid": os.getpid(), "host": socket.gethostname(), "started": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
            "command": " ".join(sys.argv)[:300]}


def _create(path: str) -> bool:
    try:
        fd = os.open(path, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644)
    except FileExistsError:
        return False
    with os.fdopen(fd, "w") as f:
        json.dump(_owner(), f)
    return True


@contextlib.contextmanager
def locked(directory: str, what: str = "run directory") -> Iterator[RunLock]:
    """Hold ``directory``'s lock for the block (the directory is created if needed)."""
    os.makedirs(directory, exist_ok=True)
    path = os.path.join(directory, LOCK_NAME)
    lock = RunLock(path)
    if not _create(path):
        try:
            with open(path) as f:
                owner = json.load(f)
        except (OSError, ValueError):
            owner = {}
        pid, host = owner.get("pid"), owner.get("host")
        if isinstance(pid, int) and host == socket.gethostname() and not _alive(pid):
            os.replace(path, path + ".stale")  # take it over: the writer is gone
            if not _create(path):
                raise RunDirLocked(f"{what} {directory} was locked again while its stale lock was taken over; try again")
            os.remove(path + ".stale")
            lock.note = f"took over the lock of {what} {directory} from pid {pid} on {host}, which is gone (started {owner.get('started')})"
        else:
            who = f"pid {pid} on {host}" if pid else "an unknown process"
            raise RunDirLocked(
                f"{what} {directory} is being written by {who} (since {owner.get('started', '?')}: {owner.get('command', '?')}); "
                f"wait for it to finish or write elsewhere (hydra.run.dir=... / hydra.sweep.dir=...); "
                f"if that process is gone, remove {path}"
            )
    try:
        yield lock
    finally:
        with contextlib.suppress(FileNotFoundError):
            os.remove(path)
