"""What ``fgs run`` shows on a terminal while an episode runs: each stage as it starts and its
time when it ends, on stderr. Registered by ``fgs run`` only when stderr is a terminal (and
``FGS_PROGRESS`` is not ``0``), so logs, pipes and multiruns stay as they were.
Long stages draw their own bars (the Gaussian fit's iterations, ``fgs_core.app.progress.bar``)."""

from __future__ import annotations

import os
import sys
from typing import Any, Iterable, TypeVar

from fgs_core.hookspecs import hookimpl

__all__ = ["StageReporter", "bar", "enabled", "new_bar"]

T = TypeVar("T")


def enabled() -> bool:
    """Whether progress goes to stderr: a terminal, and not ``FGS_PROGRESS=0``."""
    return os.environ.get("FGS_PROGRESS", "1") != "0" and bool(getattr(sys.stderr, "isatty", lambda: False)())


def new_bar(iterable: Iterable[T] | None = None, **options: Any) -> Any:
    """A tqdm bar on stderr, sized from ``COLUMNS``/``LINES`` or the terminal (80 x 24 where it
    reports 0, as a pseudo-terminal without a size does: tqdm itself then reads a screen of -1
    rows and draws nothing). ``options``: tqdm's (``desc``, ``total``, ``unit``, ``leave``...)."""
    import shutil

    from tqdm import tqdm

    size = shutil.get_terminal_size()
    return tqdm(iterable, file=sys.stderr, ncols=size.columns, nrows=size.lines, **options)


def bar(items: Iterable[T], desc: str, total: int | None = None) -> Iterable[T]:
    """``items`` with a tqdm bar on stderr when ``enabled()``; the plain iterable otherwise."""
    if not enabled():
        return items
    return new_bar(items, desc=desc, total=total, leave=False)


class StageReporter:
    """A plugin object: ``stage ...`` when a stage starts, ``stage 1.2 s`` when it ends."""

    @hookimpl
    def fgs_before_stage(self, stage: str, context: "dict[str, Any]") -> None:
        print(f"[fgs] {stage} ...", file=sys.stderr, flush=True)

    @hookimpl
    def fgs_after_stage(self, stage: str, result: Any, context: "dict[str, Any]", elapsed_s: float) -> None:
        print(f"[fgs] {stage} {elapsed_s:.1f} s", file=sys.stderr, flush=True)
