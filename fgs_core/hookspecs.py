"""Hook specifications of forecast-gs (pluggy).

A plugin is a module (found through the ``fgs.plugins`` entry-point group, or named in
``FGS_PLUGINS``) that implements some of these hooks, decorated with ``fgs_core.hookimpl``.
Hooks are always called with keyword arguments, and an implementation may accept fewer
arguments than its specification, so specifications can grow without breaking plugins.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, Callable

import pluggy

if TYPE_CHECKING:  # pragma: no cover
    from fgs_core.registry import ComponentRegistry
    from fgs_core.types import EpisodeResult, Observation

PROJECT_NAME = "fgs"

hookspec = pluggy.HookspecMarker(PROJECT_NAME)
hookimpl = pluggy.HookimplMarker(PROJECT_NAME)


@hookspec
def fgs_register_components(registry: "ComponentRegistry") -> None:
    """Register this plugin's components.

    Call ``registry.add(kind, name, ConfigClass)`` once per component, where ``kind`` is one of
    ``fgs_core.interfaces.KINDS`` and ``ConfigClass`` is a dataclass whose ``_target_`` field is
    the import path (a string) of the implementation. Import nothing heavy here: the config
    module only. Called once per process, before any config is composed.
    """


@hookspec
def fgs_after_stage(stage: str, result: Any, context: "dict[str, Any]", elapsed_s: float) -> None:
    """Observe a pipeline stage that just finished.

    ``stage`` is one of ``observe``, ``detection``, ``representation``, ``grounding``,
    ``sampling``, ``scoring``, ``selection``, ``planning``, ``execution``; ``result`` is what
    the stage produced (the Observation, the Observation with detections, Scene, TaskSpec,
    candidates, scores, Forecast, Plan, Outcome);
    ``context`` the episode's shared state (read it, do not modify it); ``elapsed_s`` the
    stage's wall time. Return values are ignored; an exception here fails the episode.
    """


@hookspec(firstresult=True)
def fgs_load_observation(path: str, config: Any) -> "Observation | None":
    """Load a recorded observation from ``path`` if this plugin recognises its format.

    Return None when the path is not yours; the first non-None result wins. Raise
    ``fgs_core.interfaces.ObservationError`` for a file that is yours but malformed.
    """


@hookspec(firstresult=True)
def fgs_run_episode(config: Any, seed: int, run: "Callable[[], EpisodeResult]") -> "EpisodeResult | None":
    """Run one episode; the place for episode wrappers (seeding, timing, recording, logging).

    The core implements this hook last with ``return run()``. A plugin wraps it with
    ``@hookimpl(wrapper=True)``: code before ``result = yield`` runs before the episode, the
    ``EpisodeResult`` comes back from the ``yield``; the wrapper may add to it (for example
    ``result.files``) and must return it.
    """


@hookspec
def fgs_episode_finished(result: "EpisodeResult", run_dir: str) -> None:
    """Called once an episode's record is written into ``run_dir``: add your own files there."""
