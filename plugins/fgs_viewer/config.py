"""Config of ``selector=human_viewer`` (a dataclass only; viser is imported when it runs)."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass
class ViewerSelectorConfig:
    """``selector=human_viewer``: a person clicks one of the ``top`` best candidates in the
    browser viewer at ``host:port`` (``pip install forecast-gs[viewer]``). ``timeout_s``: 0
    waits forever; after it, ``default`` (``best`` or ``none``) is taken. ``host`` 127.0.0.1
    serves this machine only; 0.0.0.0 serves the network."""

    _target_: str = "fgs_viewer.select.ViewerSelector"
    host: str = "127.0.0.1"
    port: int = 8080
    top: int = 10
    timeout_s: float = 0.0
    default: str = "best"
    show_infeasible: bool = False
