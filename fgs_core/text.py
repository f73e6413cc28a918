"""Text encoders, resolved by name through the plugin system.

Plugins contribute encoders (``fgs_core.interfaces.TextEncoder``) with the
``fgs_text_encoders`` hook; the first-party ones, ``"minilm"`` (the packaged
all-MiniLM-L6-v2, 384-d) and ``"hash"`` (hashed character n-grams, 384-d, no model), come from
``fgs_features``. ``text_encoder(name)`` builds an encoder once per process and returns the
same object afterwards; ``embed_texts``, ``text_dim`` and ``similarity`` are shortcuts by
encoder name. Caching per text is the encoder's business (those of ``fgs_features`` cache
every normalised text). This module imports numpy only; the encoders import their models on
first use.
"""

from __future__ import annotations

import threading
from typing import TYPE_CHECKING, Any, Callable, Iterable, Sequence

import numpy as np

from fgs_core.errors import ConfigError
from fgs_core.interfaces import TextEncoder

if TYPE_CHECKING:  # pragma: no cover
    from fgs_core.registry import PluginSystem

__all__ = ["embed_texts", "similarity", "text_dim", "text_encoder", "text_encoder_names", "text_encoder_factories"]

_lock = threading.Lock()
# id(system) -> (system, {name: (plugin, factory)}, {(name, options): encoder}); the system is
# kept in the entry so that its id cannot be reused while the entry lives.
_slots: dict[int, tuple[Any, dict[str, tuple[str, Callable[..., TextEncoder]]], dict[tuple, TextEncoder]]] = {}


def _system(system: "PluginSystem | None") -> "PluginSystem":
    if system is not None:
        return system
    from fgs_core.registry import get_plugin_system

    return get_plugin_system()


def _collect(system: "PluginSystem") -> dict[str, tuple[str, Callable[..., TextEncoder]]]:
    out: dict[str, tuple[str, Callable[..., TextEncoder]]] = {}
    for plugin, offered in system.offered("fgs_text_encoders"):
        if not isinstance(offered, dict):
            raise ConfigError(
                f"plugin {plugin!r}: fgs_text_encoders must return a dict of name -> factory, "
                f"got {type(offered).__name__}"
            )
        for name, factory in offered.items():
            if not isinstance(name, str) or not callable(factory):
                raise ConfigError(f"plugin {plugin!r}: text encoder {name!r} needs a string name and a callable factory")
            if name in out:
                raise ConfigError(
                    f"text encoder {name!r} registered twice: by {out[name][0]} and by {plugin}; rename one of them"
                )
            out[name] = (plugin, factory)
    return out


def _slot(system: "PluginSystem | None"):
    system = _system(system)
    with _lock:
        slot = _slots.get(id(system))
        if slot is None or slot[0] is not system:
            slot = (system, _collect(system), {})
            _slots[id(system)] = slot
        return slot


def text_encoder_factories(system: "PluginSystem | None" = None) -> dict[str, tuple[str, Callable[..., TextEncoder]]]:
    """Encoder name -> (plugin module, factory) of every plugin (the process-wide plugin
    system unless ``system`` is given). Raises ``ConfigError`` when two plugins offer a name."""
    return dict(_slot(system)[1])


def text_encoder_names(system: "PluginSystem | None" = None) -> list[str]:
    """The names of the registered text encoders, sorted."""
    return sorted(_slot(system)[1])


def text_encoder(name: str, *, system: "PluginSystem | None" = None, **options: Any) -> TextEncoder:
    """The text encoder registered as ``name``, built on first use and cached per name (and
    ``options``, keyword arguments of its factory, such as ``device``).

    Raises ``ConfigError`` for an unknown name (listing the registered ones), for options the
    factory does not take, and for a factory that does not build a ``TextEncoder``.
    """
    _, factories, built = _slot(system)
    key = (name, tuple(sorted(options.items())))
    enc = built.get(key)
    if enc is not None:
        return enc
    with _lock:
        enc = built.get(key)
        if enc is not None:
            return enc
        if name not in factories:
            raise ConfigError(
                f"no text encoder named {name!r}; registered text encoders: {', '.join(sorted(factories)) or '(none)'}"
            )
        plugin, factory = factories[name]
        try:
            enc = factory(**options)
        except TypeError as e:
            if not options:
                raise
            raise ConfigError(f"text encoder {name!r} (plugin {plugin}) does not take the options {sorted(options)}: {e}") from e
        if not isinstance(enc, TextEncoder):
            raise ConfigError(f"text encoder {name!r} (plugin {plugin}): the factory returned {enc!r}, not a TextEncoder (name, dim, embed)")
        built[key] = enc
        return enc


def embed_texts(texts: Sequence[str] | Iterable[str], encoder: str = "minilm", device: str = "cpu") -> np.ndarray:
    """Embed strings with the encoder named ``encoder``: an (N, D) float32 array of unit rows,
    in input order; (0, D) for no texts. ``device`` is passed to encoders that run a model
    (``"cpu"``, the default, passes nothing)."""
    enc = text_encoder(encoder) if device == "cpu" else text_encoder(encoder, device=device)
    return enc.embed([str(t) for t in texts])


def text_dim(encoder: str = "minilm") -> int:
    """The embedding dimension of the encoder named ``encoder``."""
    return int(text_encoder(encoder).dim)


def similarity(queries: Sequence[str], labels: Sequence[str], encoder: str = "minilm") -> np.ndarray:
    """Cosine similarity (len(queries), len(labels)) between two lists of strings, in [-1, 1]."""
    q = embed_texts(queries, encoder)
    lab = embed_texts(labels, encoder)
    return q @ lab.T
