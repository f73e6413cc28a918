"""``selector=human``: a person picks the forecast to execute.

In a terminal it prints the ranked candidates (rank, index, total, E, the Phi terms,
feasibility and the reason of rejection) with the path of the forecast image, and asks for a
rank number; Enter, a timeout or a non-interactive stdin take the default. From Python (a
viewer, a notebook) give ``callback(forecast, context) -> int | None`` instead: it returns the
chosen candidate index (an index into ``forecast.candidates``) or None for "none of them".
"""

from __future__ import annotations

import importlib
import os
import sys
from typing import IO, Any, Callable

from fgs_core.config import component_options
from fgs_core.errors import ConfigError
from fgs_core.types import Forecast
from fgs_selectors.config import HumanSelectorConfig

__all__ = ["HumanSelector", "format_table"]


def _resolve_callback(cb: Any) -> Callable | None:
    if cb is None or callable(cb):
        return cb
    if isinstance(cb, str):
        mod, sep, attr = cb.replace(":", ".").rpartition(".")
        if not sep:
            raise ConfigError(f"selector.callback={cb!r}: give 'module:function'")
        try:
            fn = getattr(importlib.import_module(mod), attr)
        except (ImportError, AttributeError) as exc:
            raise ConfigError(f"selector.callback={cb!r}: cannot import it ({exc})") from None
        if not callable(fn):
            raise ConfigError(f"selector.callback={cb!r} is not callable")
        return fn
    raise ConfigError(f"selector.callback must be a callable or 'module:function', got {cb!r}")


def _term_columns(forecast: Forecast) -> list[str]:
    names: set[str] = set()
    for s in forecast.scores:
        names.update(n for n in s.terms if n == "E" or n.startswith("Phi_") or n.startswith("E_"))
    e_terms = sorted(n for n in names if n.startswith("E_"))
    phi = sorted(n for n in names if n.startswith("Phi_"))
    return (["E"] if "E" in names else []) + e_terms + phi


def format_table(forecast: Forecast, rows: list[int], default: int | None) -> str:
    """The ranked candidates ``rows`` (candidate indices, best first) as a text table."""
    cols = _term_columns(forecast)
    head = ["rank", "cand", "total"] + cols + ["ok", "reason"]
    lines = []
    for r, i in enumerate(rows, start=1):
        s = forecast.scores[i]
        mark = "*" if i == default else " "
        cells = [f"{mark}{r}", str(i), f"{s.total:.4f}"]
        cells += [f"{s.terms[c]:.4f}" if c in s.terms else "-" for c in cols]
        cells += ["yes" if s.feasible else "no", (s.reason[:60] + "...") if len(s.reason) > 63 else s.reason]
        lines.append(cells)
    widths = [max(len(h), *(len(l[k]) for l in lines)) if lines else len(h) for k, h in enumerate(head)]
    fmt = lambda cells: "  ".join(c.rjust(w) if k < len(head) - 1 else c for k, (c, w) in enumerate(zip(cells, widths)))
    return "\n".join([fmt(head), fmt(["-" * w for w in widths])] + [fmt(l) for l in lines])


class HumanSelector:
    """A person picks: terminal prompt with a default and a timeout, or a Python callback.

    ``timeout_s``: seconds to wait for an answer (0: wait forever); ``default``: ``best``
    (the best feasible candidate) or ``none``; ``top``: how many ranked candidates to show;
    ``show_infeasible``: list rejected ones too (after the feasible ones); ``callback``: a
    callable or ``module:function`` taking (forecast, context) and returning an index or
    None. ``stdin``/``stdout`` default to the process's.
    """

    name = "human"
    asks_a_person = True  # fgs_core.interfaces.AsksAPerson: a sequence's look-ahead keeps its pick

    def __init__(self, *, stdin: IO[str] | None = None, stdout: IO[str] | None = None, **options: Any) -> None:
        """``options``: the fields of ``fgs_selectors.config.HumanSelectorConfig``, declared there once."""
        opt = self.options = component_options(HumanSelectorConfig, options, "selector=human")
        if opt.default not in ("best", "none"):
            raise ConfigError(f"selector.default must be 'best' or 'none', got {opt.default!r}")
        if opt.timeout_s < 0 or opt.top < 1:
            raise ConfigError(f"selector: need timeout_s >= 0 and top >= 1, got {opt.timeout_s}, {opt.top}")
        self.timeout_s, self.default, self.top = opt.timeout_s, opt.default, opt.top
        self.callback = _resolve_callback(opt.callback)
        self._stdin, self._stdout = stdin, stdout
        self.last_answer: str | None = None

    def _default_index(self, forecast: Forecast) -> int | None:
        if self.default == "none" or not forecast.feasible_ranking:
            return None
        return int(forecast.feasible_ranking[0])

    def select(self, forecast: Forecast, context: dict[str, Any] | None = None) -> int | None:
        context = context or {}
        if self.callback is not None:
            return forecast.checked_index(self.callback(forecast, context))
        return self._ask(forecast, context)

    # -- terminal
    def _rows(self, forecast: Forecast) -> list[int]:
        rows = list(forecast.ranking if self.options.show_infeasible else forecast.feasible_ranking)
        return rows[: self.top]

    def _ask(self, forecast: Forecast, context: dict[str, Any]) -> int | None:
        out = self._stdout or sys.stdout
        inp = self._stdin or sys.stdin
        default = self._default_index(forecast)
        rows = self._rows(forecast)
        image = context.get("forecast_image")
        if image is None and context.get("run_dir"):
            image = os.path.join(str(context["run_dir"]), "forecast.png")
        n_feasible = len(forecast.feasible_ranking)
        print(f"\n{len(forecast.candidates)} candidates, {n_feasible} feasible; the best {len(rows)} by rank:", file=out)
        print(format_table(forecast, rows, default), file=out)
        if image:
            print(f"forecast image: {image}" + ("" if os.path.exists(str(image)) else " (written after selection)"), file=out)
        if not rows:
            print("nothing to choose from", file=out)
            return None
        dflt = "none" if default is None else f"rank {rows.index(default) + 1} (candidate {default})" if default in rows else f"candidate {default}"
        interactive = self._stdin is not None or (hasattr(inp, "isatty") and inp.isatty())
        if not interactive:
            print(f"no terminal to ask on: taking the default, {dflt}", file=out)
            return default
        for _ in range(3):
            tail = f", {self.timeout_s:g} s" if self.timeout_s > 0 else ""
            print(f"pick a rank 1-{len(rows)}, #N for candidate N, 'n' for none [Enter: {dflt}{tail}]: ", end="", file=out, flush=True)
            answer = self._readline(inp)
            self.last_answer = answer
            if answer is None:
                print(f"\nno answer in {self.timeout_s:g} s: taking the default, {dflt}", file=out)
                return default
            a = answer.strip().lower()
            if a == "":
                return default
            if a in ("n", "none", "q"):
                return None
            try:
                if a.startswith("#"):
                    idx = int(a[1:])
                    if 0 <= idx < len(forecast.candidates):
                        return self._confirm(forecast, idx, out)
                else:
                    r = int(a)
                    if 1 <= r <= len(rows):
                        return self._confirm(forecast, rows[r - 1], out)
            except ValueError:
                pass
            print(f"not a choice: {answer.strip()!r}", file=out)
        print(f"taking the default, {dflt}", file=out)
        return default

    @staticmethod
    def _confirm(forecast: Forecast, idx: int, out) -> int:
        s = forecast.scores[idx]
        if not s.feasible:
            print(f"note: candidate {idx} was rejected by the scorer ({s.reason}); using it as asked", file=out)
        return idx

    def _readline(self, inp) -> str | None:
        """A line from ``inp``, or None after ``timeout_s`` (POSIX select on real files)."""
        if self.timeout_s > 0:
            try:
                import select

                fd = inp.fileno()
            except (AttributeError, OSError, ValueError):
                fd = None
            if fd is not None:
                ready, _, _ = select.select([fd], [], [], self.timeout_s)
                if not ready:
                    return None
        line = inp.readline()
        return line if line else None
