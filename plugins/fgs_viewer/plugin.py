"""Registers ``selector=human_viewer``, ``labeller=human_viewer``, the live viewer of ``fgs run +viewer.live=true``,
the rerun recording of ``fgs run log=rerun`` (``fgs_viewer.rerun_log``) and the ``fgs view`` command
(``fgs_viewer.command``).

The live viewer observes the pipeline through ``fgs_after_stage``: it opens after the scene
is built, shows the candidates after selection and the planned motion after planning. It is
off unless the config has ``viewer.live: true`` (``viewer.host``, ``viewer.port``,
``viewer.keep_open_s``: how long to keep serving after the episode, default 0).
"""

from __future__ import annotations

from typing import Any

from fgs_core.hookspecs import hookimpl
from fgs_viewer.config import RerunLogSettings, ViewerLabellerConfig, ViewerSelectorConfig, ViewerSettings


@hookimpl
def fgs_register_components(registry):
    registry.add("selector", "human_viewer", ViewerSelectorConfig)
    registry.add("labeller", "human_viewer", ViewerLabellerConfig)
    registry.add_settings("viewer", "default", ViewerSettings)
    registry.add_settings("log", "rerun", RerunLogSettings)


@hookimpl(wrapper=True)
def fgs_run_episode(config: Any, seed: int, run):
    """``log=rerun``: refuse bad settings or a missing rerun SDK before the episode runs."""
    from fgs_viewer import rerun_log

    rerun_log.check(config)
    result = yield
    return result


def _viewer_cfg(context: dict) -> dict | None:
    cfg = context.get("config")
    try:
        node = cfg.get("viewer") if cfg is not None else None
    except Exception:
        return None
    if node is None or not bool(node.get("live", False)):
        return None
    d = ViewerSettings()
    return {"host": str(node.get("host", d.host)), "port": int(node.get("port", d.port)),
            "keep_open_s": float(node.get("keep_open_s", d.keep_open_s))}


@hookimpl
def fgs_after_stage(stage: str, result: Any, context: dict, elapsed_s: float) -> None:
    from fgs_viewer import rerun_log

    rerun_log.after_stage(stage, result, context)
    _live_view(stage, result, context)


def _live_view(stage: str, result: Any, context: dict) -> None:
    opts = _viewer_cfg(context)
    if opts is None or stage not in ("representation", "selection", "planning"):
        return
    from fgs_viewer.data import from_live
    from fgs_viewer.select import live_viewer

    viewer = live_viewer(opts["host"], opts["port"])
    viewer.keep_open_s = opts["keep_open_s"]
    cfg = context.get("config")
    robot = None
    if stage == "planning":
        from omegaconf import OmegaConf

        robot = OmegaConf.to_container(cfg.robot, resolve=True) if cfg.get("robot") is not None else None
    plan = result if stage == "planning" else None
    forecast = result if stage == "selection" else context.get("forecast")
    scene = result if stage == "representation" else context.get("scene")
    viewer.show(from_live(scene, forecast, context.get("task"), plan=plan, robot=robot))


@hookimpl
def fgs_episode_finished(result: Any, run_dir: str) -> None:
    import time

    from fgs_viewer import rerun_log

    rerun_log.finish(run_dir)

    from fgs_viewer.select import _viewers

    keep = 0.0
    for v in list(_viewers.values()):
        keep = max(keep, getattr(v, "keep_open_s", 0.0))
    if keep > 0:
        time.sleep(keep)


@hookimpl
def fgs_add_commands():
    from fgs_viewer.command import VIEW

    return [VIEW]
