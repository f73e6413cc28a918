"""Builds and loads the C++ rasterizer at first use.

The extension is compiled by ``torch.utils.cpp_extension.load`` into
``$TORCH_EXTENSIONS_DIR`` when that is set, else ``~/.cache/forecast-gs/torch_extensions``
(``$XDG_CACHE_HOME`` respected), in a folder named by the torch and Python versions and a hash
of the source and the flags: two installs of different versions each keep their own build
instead of rebuilding it in turn.
``FGS_GS_NATIVE=0`` compiles without ``-march=native`` (for caches shared between machines).
"""

from __future__ import annotations

import os
import threading
from pathlib import Path

_lock = threading.Lock()
_module = None

SOURCE = Path(__file__).with_name("rasterize.cpp")  # shipped as package data (*.cpp)


def build_dir() -> Path:
    """Where the compiled extension lives."""
    env = os.environ.get("TORCH_EXTENSIONS_DIR")
    if env:
        return Path(env)
    cache = Path(os.environ.get("XDG_CACHE_HOME", Path.home() / ".cache"))
    return cache / "forecast-gs" / "torch_extensions"


def compile_flags() -> list[str]:
    """The compiler flags of this machine's build."""
    flags = ["-O3", "-ffast-math", "-fopenmp", "-std=c++17"]
    if os.environ.get("FGS_GS_NATIVE", "1") != "0":
        flags.append("-march=native")
    return flags


def versioned_build_dir(torch_version: str, flags: list[str], source: Path | None = None) -> Path:
    """``build_dir()/torch-<version>-py<major><minor>-<hash>``: the hash covers the source's
    bytes and the flags, so a changed kernel or flag never loads a stale build."""
    import hashlib
    import sys

    h = hashlib.sha256(Path(source or SOURCE).read_bytes())
    h.update("\0".join(flags).encode())
    return build_dir() / f"torch-{torch_version}-py{sys.version_info[0]}{sys.version_info[1]}-{h.hexdigest()[:12]}"


def load():
    """The compiled module (``View``, ``retain_freed_memory``), built on the first call."""
    global _module
    if _module is not None:
        return _module
    with _lock:
        if _module is not None:
            return _module
        try:
            import torch
            from torch.utils import cpp_extension
        except ImportError as exc:  # pragma: no cover - depends on the install
            raise ImportError("the Gaussian representation needs torch: pip install forecast-gs[gaussian]") from exc
        flags = compile_flags()
        directory = versioned_build_dir(torch.__version__, flags)
        directory.mkdir(parents=True, exist_ok=True)
        try:
            _module = cpp_extension.load(
                name="fgs_gs_rasterize",
                sources=[str(SOURCE)],
                extra_cflags=flags,
                extra_ldflags=["-fopenmp"],
                build_directory=str(directory),
                verbose=os.environ.get("FGS_GS_VERBOSE_BUILD", "0") == "1",
            )
        except (RuntimeError, OSError) as exc:
            raise RuntimeError(
                f"could not compile the CPU Gaussian rasterizer ({SOURCE.name}) into {directory}: {exc}. "
                "It needs a C++17 compiler and ninja (pip install ninja); set FGS_GS_VERBOSE_BUILD=1 to see the build log"
            ) from exc
        return _module
