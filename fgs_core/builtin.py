"""Hook implementations the core itself provides (registered like any plugin)."""

from __future__ import annotations

from typing import Any, Callable

from fgs_core.hookspecs import hookimpl


@hookimpl(trylast=True)
def fgs_run_episode(config: Any, seed: int, run: Callable[[], Any]) -> Any:
    """The innermost episode runner: just run it. Wrappers from plugins go around this."""
    return run()
