"""Hook specifications of forecast-gs (pluggy).

A plugin is a module (found through the ``fgs.plugins`` entry-point group, or named in
``FGS_PLUGINS``) that implements some of these hooks, decorated with ``fgs_core.hookimpl``.
Hooks are always called with keyword arguments, and an implementation may accept fewer
arguments than its specification, so specifications can grow without breaking plugins.
"""

from __future__ import annotations

import argparse
from dataclasses import dataclass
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
def fgs_before_stage(stage: str, context: "dict[str, Any]") -> None:
    """A pipeline stage is about to run (``stage`` and ``context`` as in ``fgs_after_stage``):
    for progress displays. Return values are ignored."""


@hookspec
def fgs_after_stage(stage: str, result: Any, context: "dict[str, Any]", elapsed_s: float) -> None:
    """Observe a pipeline stage that just finished.

    ``stage`` is one of ``observe``, ``detection``, ``representation``, ``grounding``,
    ``sampling``, ``scoring``, ``selection``, ``planning``, ``execution``; ``result`` is what
    the stage produced (the Observation, the Observation with detections, Scene, TaskSpec,
    candidates, scores, Forecast, Plan, Outcome);
    ``context`` the episode's shared state: ``config``, ``seed``, ``run_dir``, ``env``, then as
    the stages produce them ``detection`` (the detection stage's record of ``episode.json``,
    None when no frame needed a detector), ``observation``, ``scene``, ``task``, ``forecast`` (the selected
    candidate replaced by the one planned for, after ``planning``); read it, do not modify it,
    except ``context["files"]`` (name -> path relative to ``run_dir``, the episode's
    ``EpisodeResult.files``), where a recorder adds what it writes into ``run_dir``.
    ``elapsed_s`` the stage's wall time. The built-in recorder (``fgs_core.app.recorder``) writes
    the episode's images, scene and trajectory on this hook, first. Return values are
    ignored; an exception here fails the episode.
    """


@hookspec(firstresult=True)
def fgs_load_observation(path: str, config: Any) -> "Observation | None":
    """Load a recorded observation from ``path`` if this plugin recognises its format.

    Return None when the path is not yours; the first non-None result wins. Raise
    ``fgs_core.errors.ObservationError`` for a file that is yours but malformed.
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


if TYPE_CHECKING:  # pragma: no cover
    from fgs_core.interfaces import TextEncoder


@hookspec
def fgs_text_encoders() -> "dict[str, Callable[[], TextEncoder]]":
    """Contribute text encoders (``fgs_core.interfaces.TextEncoder``): return a dict from
    encoder name to a factory that builds it.

    Every plugin's dict is collected; a name offered by two plugins is a ``ConfigError``
    naming both. A factory is called with no arguments (a factory may accept keyword options,
    such as ``device``, which ``fgs_core.text.text_encoder(name, **options)`` passes), at most
    once per name and options in a process, on first use: import the model there, not here.
    """


@dataclass(frozen=True)
class Command:
    """One ``fgs NAME`` command.

    ``help``: one line, listed by ``fgs --help`` and used as the description of ``fgs NAME --help``.
    ``run``: returns the exit status (None or 0: success). With ``add_arguments``, fgs builds an
    ``argparse.ArgumentParser(prog="fgs NAME", description=help)``, lets ``add_arguments`` add
    to it (it may also set ``parser.epilog`` and ``parser.formatter_class``) and calls
    ``run(namespace)``; without, ``run(argv)`` gets the arguments after NAME as a list and
    parses them itself (``hydra_command`` for Hydra overrides).
    """

    name: str
    help: str
    run: Callable[[Any], "int | None"]
    add_arguments: "Callable[[argparse.ArgumentParser], None] | None" = None

    def __call__(self, argv: list[str]) -> int:
        if self.add_arguments is None:
            code = self.run(list(argv))
        else:
            parser = argparse.ArgumentParser(prog=f"fgs {self.name}", description=self.help)
            self.add_arguments(parser)
            code = self.run(parser.parse_args(argv))
        return int(code or 0)


@hookspec
def fgs_add_commands() -> "list[Command]":
    """Contribute ``fgs`` commands: return a list of ``fgs_core.hookspecs.Command`` (name, one-line
    help, ``run``, and optionally ``add_arguments`` to fill the command's argparse parser).

    ``fgs --help`` lists them after the built-in commands; ``fgs NAME ARGS...`` runs one.
    ``run`` returns the exit status: None or 0 for success, another int to exit with it.
    Report a user's error as the built-in commands do, in one line ``fgs: error: MESSAGE``
    (exit status 2): raise an ``fgs_core.errors.FgsError`` (``ConfigError``,
    ``ObservationError``...), or call ``fgs_core.app.commands.error(message)`` (inside a Hydra app,
    ``fgs_core.app.commands.hydra_command``, call it: Hydra would print the exception's traceback).
    Anything else is a bug and shows its traceback.
    This hook runs on every ``fgs`` invocation: build the Command objects only, and import
    what the command needs (and any optional library, with an error naming the extra to
    install) inside ``run``. A name that is a built-in command or another plugin's command is a
    ``ConfigError`` naming the plugins, so every ``fgs`` invocation fails with that one line
    until one of them is renamed or removed.
    """


if TYPE_CHECKING:  # pragma: no cover
    from fgs_core.relations import RelationKind


@hookspec
def fgs_relations() -> "list[RelationKind]":
    """Contribute spatial relation kinds: return a list of ``fgs_core.relations.RelationKind``
    (its parameters, energy, target region, success test, direction and phrases).

    Every plugin's list is collected in registration order into ``relation_kinds()``; a kind
    offered by two plugins is a ``ConfigError`` naming both. Grounders, samplers, scorers and
    the simulator's task files read that registry, so a kind registered here is grounded
    (the LLM grounder's schema lists it; the rule grounder knows its ``phrases``), sampled,
    scored and judged with no other change. Called once per plugin system, on first use:
    numpy-level imports only.
    """
