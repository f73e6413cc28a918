"""Every file forecast-gs writes is written whole, or not at all.

Two ways to write, one for each kind of file:

* ``replacing(path)`` (and ``write_bytes``, ``write_text``, ``write_json``, ``replace_with``):
  the content goes to a temporary file in the same folder (``.NAME.XXXX.tmp``), which is
  flushed, synced and then renamed over ``path`` in one step (``os.replace``). A reader sees
  the old file or the new one, never a part. When the write fails (a full disk, a file size
  limit, a folder that cannot be written) the temporary file is removed and ``path`` is left
  as it was.
* ``append_line(path, line)``: one complete line appended to a JSONL file and synced. When the
  write fails part way, the file is cut back to its length before the write, so it still ends
  with the last complete line.

A failure is an ``OutputError``: an ``FgsError`` (the CLI prints it as one line) that is also
an ``OSError`` (handlers that catch those still do), naming the file and its folder.
stdlib only.
"""

from __future__ import annotations

import contextlib
import errno
import json
import os
import re
import tempfile
from typing import IO, Any, Callable, Iterator, NoReturn

from fgs_core.errors import FgsError

__all__ = ["OutputError", "output_error", "replacing", "replace_with", "PendingFile", "write_bytes", "write_text", "write_json",
           "append_line", "ensure_folder", "remove_stale_temporaries", "TMP_MARK"]

TMP_MARK = ".tmp"  # every temporary name holds it: ``.NAME.XXXXXXXX.tmp`` (``.tmp.EXT`` where the writer needs the suffix)

_UMASK = os.umask(0)
os.umask(_UMASK)

# a write that failed because of the disk or the folder, not the program
_DISK = {errno.ENOSPC, errno.EFBIG, errno.EDQUOT, errno.EROFS, errno.EACCES, errno.EPERM, errno.ENOTDIR, errno.EISDIR, errno.EIO}


class OutputError(FgsError, OSError):
    """A file could not be written (a full disk, a folder that cannot be written); the message
    names the file and its folder. Nothing partial was left under the file's name."""

    def __init__(self, message: str, path: str = "", err: int | None = None, strerror: str | None = None):
        OSError.__init__(self, message)
        self.errno = err
        self.strerror = strerror
        self.filename = path

    def __str__(self) -> str:
        return str(self.args[0])


def output_error(path: str, exc: BaseException, advice: str | None = None) -> OutputError:
    """The ``OutputError`` for ``exc`` raised while writing ``path``: the file, its folder, why
    (the system's words) and what to do."""
    if isinstance(exc, OutputError):
        return exc
    err = getattr(exc, "errno", None)
    why = getattr(exc, "strerror", None) or str(exc) or type(exc).__name__
    folder = os.path.dirname(os.path.abspath(path))
    if err in (errno.ENOSPC, errno.EDQUOT):
        hint = f"free space on the disk of {folder} or write elsewhere"
    elif err == errno.EFBIG:
        hint = "the file is over the size this process may write (ulimit -f): raise the limit or write elsewhere"
    else:
        hint = f"make the folder {folder} writable or write elsewhere"
    return OutputError(f"cannot write {path}: {why}; {hint}" + (f" ({advice})" if advice else ""), path, err, why)


def _tmp_name(path: str, keep_suffix: bool) -> tuple[int, str]:
    folder, name = os.path.split(os.path.abspath(path))
    suffix = TMP_MARK + (os.path.splitext(name)[1] if keep_suffix else "")
    return tempfile.mkstemp(dir=folder, prefix=f".{name}.", suffix=suffix)


def _sync_folder(folder: str) -> None:
    with contextlib.suppress(OSError):  # not every file system syncs a folder
        fd = os.open(folder, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)


def _commit(tmp: str, path: str) -> None:
    os.chmod(tmp, 0o666 & ~_UMASK)  # mkstemp makes it 0600; an output is as open as any other file
    os.replace(tmp, path)
    _sync_folder(os.path.dirname(os.path.abspath(path)))


def _abandon(tmp: str, path: str, exc: BaseException, advice: str | None) -> NoReturn:
    """Called in the ``except`` of a failed whole-file write: removes its temporary file and
    raises ``OutputError`` for a disk's or folder's refusal, else the exception being handled."""
    with contextlib.suppress(OSError):
        os.remove(tmp)
    if isinstance(exc, OSError) and not isinstance(exc, OutputError) and (exc.errno in _DISK or exc.errno is None):
        raise output_error(path, exc, advice) from None
    raise


@contextlib.contextmanager
def replacing(path: str, mode: str = "w", advice: str | None = None, **open_kw: Any) -> Iterator[IO]:
    """``with replacing(path) as f: f.write(...)``: ``path`` gets the whole content at the end
    of the block, or stays as it was when the block or the write fails (``OutputError`` for a
    write the disk or the folder refused; any other exception passes through)."""
    if "b" not in mode:
        open_kw.setdefault("encoding", "utf-8")
    try:
        fd, tmp = _tmp_name(path, keep_suffix=False)
    except OSError as exc:
        raise output_error(path, exc, advice) from None
    try:
        with os.fdopen(fd, mode, **open_kw) as f:
            yield f
            f.flush()
            os.fsync(f.fileno())
        _commit(tmp, path)
    except BaseException as exc:
        _abandon(tmp, path, exc, advice)


class PendingFile:
    """A file written under a temporary name with ``path``'s suffix (``tmp``), by a writer that
    takes a path or writes for a while (a recording streamed through an episode); ``commit()``
    syncs it and renames it over ``path``, whole. Until then ``path`` is as it was, and a
    killed writer leaves only the temporary name (``remove_stale_temporaries``)."""

    def __init__(self, path: str, advice: str | None = None) -> None:
        self.path, self.advice = path, advice
        try:
            fd, self.tmp = _tmp_name(path, keep_suffix=True)
            os.close(fd)
        except OSError as exc:
            raise output_error(path, exc, advice) from None

    def commit(self) -> None:
        try:
            fd = os.open(self.tmp, os.O_RDONLY)
            try:
                os.fsync(fd)
            finally:
                os.close(fd)
            _commit(self.tmp, self.path)
        except BaseException as exc:
            _abandon(self.tmp, self.path, exc, self.advice)


def replace_with(path: str, produce: Callable[[str], Any], advice: str | None = None) -> Any:
    """Whole-file writing for a writer that takes a path (an image library, a PLY exporter, a
    parquet writer): ``produce(tmp)`` writes a temporary file with ``path``'s suffix, which is
    synced and renamed over ``path``; returns what ``produce`` returned. A failure leaves
    ``path`` as it was (``OutputError`` for a disk's or folder's refusal)."""
    pending = PendingFile(path, advice)
    try:
        out = produce(pending.tmp)
    except BaseException as exc:
        _abandon(pending.tmp, path, exc, advice)
    pending.commit()
    return out


def write_bytes(path: str, data: bytes, advice: str | None = None) -> str:
    """``data`` as the whole of ``path`` (``replacing``); returns ``path``."""
    with replacing(path, "wb", advice=advice) as f:
        f.write(data)
    return path


def write_text(path: str, text: str, advice: str | None = None, newline: str | None = None) -> str:
    """``text`` (UTF-8) as the whole of ``path`` (``replacing``); returns ``path``."""
    kw = {"encoding": "utf-8"} if newline is None else {"encoding": "utf-8", "newline": newline}
    with replacing(path, "w", advice=advice, **kw) as f:
        f.write(text)
    return path


def write_json(path: str, obj: Any, advice: str | None = None, **dump_kw: Any) -> str:
    """``obj`` as JSON, the whole of ``path`` (``replacing``); returns ``path``. The text is
    made before the file is opened, so an object that cannot be written leaves no file."""
    return write_text(path, json.dumps(obj, **dump_kw), advice=advice)


def append_line(path: str, line: str, advice: str | None = None) -> None:
    """Append ``line`` (one line; a newline is added when it has none) to ``path`` and sync it.
    A write that fails part way is cut off again: the file keeps its earlier lines, whole."""
    data = (line if line.endswith("\n") else line + "\n").encode("utf-8")
    if b"\n" in data[:-1]:
        raise ValueError("append_line writes one line; the text holds a newline")
    try:
        fd = os.open(path, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o666)
    except OSError as exc:
        raise output_error(path, exc, advice) from None
    try:
        start = os.fstat(fd).st_size
        try:
            view = memoryview(data)
            while view:
                n = os.write(fd, view)
                view = view[n:]
            os.fsync(fd)
        except OSError as exc:
            with contextlib.suppress(OSError):
                os.ftruncate(fd, start)  # the file ends with its last complete line again
                os.fsync(fd)
            raise output_error(path, exc, advice) from None
    finally:
        os.close(fd)


def ensure_folder(folder: str, what: str = "output folder") -> str:
    """Create ``folder`` (and its parents) when needed; an ``OutputError`` naming it when it
    cannot be made or is not a folder. Returns the folder."""
    try:
        os.makedirs(folder, exist_ok=True)
    except OSError as exc:
        why = "a file is in its place" if isinstance(exc, FileExistsError) else (exc.strerror or str(exc))
        raise OutputError(f"cannot create the {what} {folder}: {why}; choose another folder", folder, exc.errno, why) from None
    if not os.path.isdir(folder):
        raise OutputError(f"the {what} {folder} is not a folder; choose another folder", folder)
    return folder


_TEMPORARY = re.compile(r"^\..+\.[a-z0-9_]{8}\.tmp(\.[A-Za-z0-9]+)?$")  # the names _tmp_name makes


def remove_stale_temporaries(folder: str) -> list[str]:
    """Remove the temporary files a killed writer left under ``folder`` (a kill -9 between
    the write and the rename; a failed write removes its own). Only for a folder no writer is
    using: one whose lock this process holds. Returns the paths removed."""
    removed = []
    for d, _, files in os.walk(folder):
        for f in files:
            if _TEMPORARY.match(f):
                with contextlib.suppress(OSError):
                    os.remove(os.path.join(d, f))
                    removed.append(os.path.join(d, f))
    return removed
