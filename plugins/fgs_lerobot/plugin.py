"""Registers the ``fgs export`` command (``fgs export lerobot DIR... --out OUT``)."""

from __future__ import annotations

from fgs_core.hookspecs import hookimpl


@hookimpl
def fgs_add_commands():
    from fgs_lerobot.command import EXPORT

    return [EXPORT]
