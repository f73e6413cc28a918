"""A person chooses the forecast in the browser viewer.

Two ways in, the same viewer:

* ``selector=human_viewer``: ``ViewerSelector`` shows the scene and the candidates, offers the
  best ``top`` ones (feasible first) as buttons and returns the clicked one;
* ``selector=human selector.callback=fgs_viewer.select:choose_in_viewer``: the terminal
  selector's callback slot, with the viewer options read from the config's optional
  ``viewer`` block (``+viewer.port=8081``).

Both check the returned index with ``Forecast.checked_index``, as ``selector=human``'s
callback path does. The viewer stays up for the rest of the process (``live_viewer``), so the
planned motion is added to it after planning when the ``fgs_viewer`` plugin is active.
"""

from __future__ import annotations

import sys
import threading
from typing import Any, Mapping

from fgs_core.config import component_options
from fgs_core.errors import ConfigError
from fgs_core.types import Forecast
from fgs_viewer.config import ViewerAddress, ViewerSelectorConfig
from fgs_viewer.data import from_live

__all__ = ["ViewerSelector", "choose_in_viewer", "live_viewer", "close_live_viewers"]

_viewers: dict[tuple[str, int], Any] = {}
_vlock = threading.Lock()


def live_viewer(host: str = ViewerAddress.host, port: int = ViewerAddress.port):
    """The process's viewer on ``host:port``, started on first use."""
    from fgs_viewer.app import ForecastViewer

    with _vlock:
        key = (host, int(port))
        v = _viewers.get(key)
        if v is None:
            v = ForecastViewer(host=host, port=port)
            _viewers[key] = v
            if port == 0:
                _viewers[(host, v.port)] = v
            print(f"[viewer] open {v.url} to see the forecast", file=sys.stderr, flush=True)
        return v


def close_live_viewers() -> None:
    with _vlock:
        seen = set()
        for v in list(_viewers.values()):
            if id(v) not in seen:
                seen.add(id(v))
                v.close()
        _viewers.clear()


def _offered(forecast: Forecast, top: int, show_infeasible: bool) -> list[int]:
    order = list(forecast.ranking if show_infeasible else forecast.feasible_ranking)
    return [int(i) for i in order[: max(1, int(top))]]


def _view_options(context: Mapping[str, Any]) -> dict:
    cfg = context.get("config")
    node = None
    try:
        node = cfg.get("viewer") if cfg is not None else None
    except Exception:
        node = None
    defaults = ViewerSelectorConfig()
    opts = {k: getattr(defaults, k) for k in ("host", "port", "top", "timeout_s", "show_infeasible")}
    if node is not None:
        opts.update({k: node[k] for k in node if k in opts})
    return opts


def _show_and_ask(forecast: Forecast, context: Mapping[str, Any], host: str, port: int, top: int, timeout_s: float,
                  show_infeasible: bool) -> int | None:
    scene = context.get("scene")
    if scene is None:
        raise ConfigError("the viewer selector needs the scene in the selection context")
    viewer = live_viewer(host, port)
    cfg = context.get("config")
    robot = None
    try:
        from omegaconf import OmegaConf

        robot = OmegaConf.to_container(cfg.robot, resolve=True) if cfg is not None and cfg.get("robot") is not None else None
    except Exception:
        robot = None
    view = from_live(scene, forecast, context.get("task"), robot=robot)
    viewer.show(view)
    offered = _offered(forecast, top, show_infeasible)
    if not offered:
        return None
    print(f"[viewer] {len(offered)} candidates offered at {viewer.url}; waiting for a click", file=sys.stderr, flush=True)
    return viewer.ask(offered, timeout_s=timeout_s)


def choose_in_viewer(forecast: Forecast, context: Mapping[str, Any]) -> int | None:
    """A ``selector=human`` callback: the candidate clicked in the viewer (None on timeout)."""
    o = _view_options(context)
    return _show_and_ask(forecast, context, str(o["host"]), int(o["port"]), int(o["top"]), float(o["timeout_s"]), bool(o["show_infeasible"]))


class ViewerSelector:
    """``selector=human_viewer``: a person clicks one of the ``top`` best candidates in the
    browser viewer at ``host:port``. After ``timeout_s`` seconds (0: wait forever) it takes
    ``default``: ``best`` (the best feasible candidate) or ``none``."""

    name = "human_viewer"
    asks_a_person = True  # fgs_core.interfaces.AsksAPerson: a sequence's look-ahead keeps its pick

    def __init__(self, **options: Any) -> None:
        """``options``: the fields of ``fgs_viewer.config.ViewerSelectorConfig``, declared there once."""
        opt = self.options = component_options(ViewerSelectorConfig, options, "selector=human_viewer")
        if opt.default not in ("best", "none"):
            raise ConfigError(f"selector.default must be 'best' or 'none', got {opt.default!r}")
        if opt.top < 1 or opt.timeout_s < 0:
            raise ConfigError(f"selector: need top >= 1 and timeout_s >= 0, got {opt.top}, {opt.timeout_s}")
        self.host, self.port, self.top = str(opt.host), opt.port, opt.top
        self.timeout_s, self.default, self.show_infeasible = opt.timeout_s, opt.default, opt.show_infeasible
        self.timed_out = False

    def _callback(self, forecast: Forecast, context: Mapping[str, Any]) -> int | None:
        idx = _show_and_ask(forecast, context, self.host, self.port, self.top, self.timeout_s, self.show_infeasible)
        self.timed_out = idx is None
        if idx is None and self.default == "best" and forecast.feasible_ranking:
            return int(forecast.feasible_ranking[0])
        return idx

    def select(self, forecast: Forecast, context: dict[str, Any] | None = None) -> int | None:
        return forecast.checked_index(self._callback(forecast, context or {}))
