"""A multirun's progress on the terminal under the submitit launchers.

``hydra/launcher=submitit_local`` (and ``submitit_slurm``) runs the jobs in processes of their
own whose output goes to ``.submitit/<job>/`` log files, so the terminal that started the
sweep shows nothing until every job has ended. ``SweepProgress`` (a Hydra callback named in
``conf/config.yaml``) draws ``jobs done / total`` on stderr while they run, from the result
files submitit writes as each job ends. It draws only when stderr is a terminal (and
``FGS_PROGRESS`` is not ``0``: ``fgs_core.app.progress.enabled``) and the launcher is a
submitit one; otherwise it does nothing, so logs, pipes and the other launchers (whose jobs
print to the terminal themselves) stay as they were.
"""

from __future__ import annotations

import glob
import os
import threading
import time
from typing import Any

from hydra.experimental.callback import Callback

__all__ = ["SweepProgress", "sweep_size", "submitit_root", "count_jobs"]


def sweep_size(config: Any) -> int | None:
    """The number of jobs of the sweep in ``config`` (Hydra's basic sweeper: the product of
    its sweep overrides' lengths), or None when that is not known."""
    try:
        target = str(config.hydra.sweeper.get("_target_", ""))
        if not target.endswith("BasicSweeper"):
            return None
        from hydra.core.override_parser.overrides_parser import OverridesParser

        overrides = OverridesParser.create().parse_overrides([str(o) for o in config.hydra.overrides.task])
        n = 1
        for o in overrides:
            if o.is_sweep_override():
                n *= len(list(o.sweep_iterator()))
        return n
    except Exception:
        return None


def submitit_root(config: Any) -> str | None:
    """The folder above every job's submitit folder (``hydra.launcher.submitit_folder`` up to
    its first ``%`` tag), or None when the launcher is not a submitit one."""
    try:
        launcher = config.hydra.launcher
        if "submitit" not in str(launcher.get("_target_", "")):
            return None
        folder = str(launcher.submitit_folder)
    except Exception:
        return None
    parts = []
    for part in os.path.abspath(os.path.expanduser(folder)).split(os.sep):
        if "%" in part:
            break
        parts.append(part)
    return os.sep.join(parts) or os.sep


def count_jobs(root: str, since: float) -> tuple[int, int]:
    """(submitted, done) jobs under the submitit folder ``root`` whose files were written at
    or after ``since`` (seconds since the epoch): a resumed sweep's earlier jobs do not count."""

    def n(pattern: str) -> int:
        out = 0
        for p in glob.glob(os.path.join(root, "**", pattern), recursive=True):
            try:
                out += os.path.getmtime(p) >= since
            except OSError:
                pass
        return out

    return n("*_submitted.pkl"), n("*_result.pkl")


class SweepProgress(Callback):
    """Draws ``sweep: done/total jobs`` on stderr while a submitit sweep runs (see the module doc)."""

    def __init__(self, interval_s: float = 1.0) -> None:
        self.interval_s = float(interval_s)
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None

    def __getstate__(self) -> dict:
        # the launcher pickles the Hydra context, callbacks included, into every job: not the thread
        return {"interval_s": self.interval_s}

    def __setstate__(self, state: dict) -> None:
        self.__init__(**state)

    def on_multirun_start(self, config: Any, **kwargs: Any) -> None:
        from fgs_core.app.progress import enabled

        root = submitit_root(config)
        if root is None or not enabled():
            return
        total = sweep_size(config)
        since = time.time() - 1.0
        self._stop.clear()
        self._thread = threading.Thread(target=self._watch, args=(root, total, since), name="fgs-sweep-progress", daemon=True)
        self._thread.start()

    def _watch(self, root: str, total: int | None, since: float) -> None:
        from fgs_core.app.progress import new_bar

        bar = new_bar(total=total, desc="[fgs] sweep jobs done", unit="job", leave=True)
        try:
            done = 0
            while True:
                stopping = self._stop.wait(self.interval_s)
                submitted, now_done = count_jobs(root, since)
                if total is None and submitted and bar.total != submitted:
                    bar.total = submitted
                    bar.refresh()
                if now_done > done:
                    bar.update(now_done - done)
                    done = now_done
                if stopping:
                    break
        finally:
            bar.close()

    def on_multirun_end(self, config: Any, **kwargs: Any) -> None:
        if self._thread is not None:
            self._stop.set()
            self._thread.join(10)
            self._thread = None
