"""Builds and loads the C++ rasterizer at first use.

The extension is compiled by ``torch.utils.cpp_extension.load`` into
``$TORCH_EXTENSIONS_DIR`` when that is set, else ``~/.cache/forecast-gs/torch_extensions``
(``$XDG_CACHE_HOME`` respected), in a folder named by the torch and Python versions and a hash
of everything torch's build file (``build.ninja``) records: the source's bytes and its path, the
flags, the compiler, the torch install and the interpreter with its include folder. Two
checkouts, or two virtual environments beside each other, each keep their own build instead of
rebuilding it in turn (torch rebuilds whenever the build file's text changes).
``FGS_GS_NATIVE=0`` compiles without ``-march=native`` (for caches shared between machines).
"""

from __future__ import annotations

import os
import threading
from pathlib import Path
from typing import Any

_lock = threading.Lock()
_module = None

SOURCE = Path(__file__).with_name("rasterize.cpp")  # shipped as package data (*.cpp)
NAME = "fgs_gs_rasterize"


def build_dir() -> Path:
    """Where the compiled extensions live."""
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


def build_inputs(source: Path | None = None, torch_dir: str | None = None, interpreter: str | None = None) -> dict[str, str]:
    """What torch writes into the build file besides the source's bytes and the flags: the
    source's absolute path, the torch install (its headers and libraries), the interpreter
    and its include folder (``Python.h``), and the compiler (``$CXX``). ``torch_dir`` and
    ``interpreter`` default to this process's."""
    import sys
    import sysconfig

    if torch_dir is None:
        import torch

        torch_dir = os.path.dirname(os.path.abspath(torch.__file__))
    return {
        "source": str(Path(source or SOURCE).resolve()),
        "torch": str(torch_dir),
        "interpreter": str(interpreter or sys.executable),
        "python_include": str(sysconfig.get_path("include", scheme="posix_prefix")),
        "cxx": os.environ.get("CXX", "c++"),
    }


def versioned_build_dir(torch_version: str, flags: list[str], source: Path | None = None, inputs: dict[str, str] | None = None) -> Path:
    """``build_dir()/torch-<version>-py<major><minor>-<hash>``: the hash covers the source's
    bytes, the flags and ``inputs`` (``build_inputs(source)`` when not given), so a changed
    kernel or flag never loads a stale build, and another checkout or interpreter never
    rebuilds this one's."""
    import hashlib
    import sys

    src = Path(source or SOURCE)
    h = hashlib.sha256(src.read_bytes())
    h.update("\0".join(flags).encode())
    for key, value in sorted((inputs if inputs is not None else build_inputs(src)).items()):
        h.update(f"\0{key}={value}".encode())
    return build_dir() / f"torch-{torch_version}-py{sys.version_info[0]}{sys.version_info[1]}-{h.hexdigest()[:12]}"


def compile_extension(name: str, source: Path, flags: list[str], ldflags: list[str] = ()) -> Any:
    """``torch.utils.cpp_extension.load`` of one C++ source into its keyed folder."""
    try:
        import torch
        from torch.utils import cpp_extension
    except ImportError as exc:  # pragma: no cover - depends on the install
        raise ImportError("the Gaussian representation needs torch: pip install forecast-gs[gaussian]") from exc
    directory = versioned_build_dir(torch.__version__, flags, source)
    directory.mkdir(parents=True, exist_ok=True)
    try:
        return cpp_extension.load(
            name=name,
            sources=[str(source)],
            extra_cflags=flags,
            extra_ldflags=list(ldflags),
            build_directory=str(directory),
            verbose=os.environ.get("FGS_GS_VERBOSE_BUILD", "0") == "1",
        )
    except (RuntimeError, OSError) as exc:
        raise RuntimeError(
            f"could not compile {Path(source).name} into {directory}: {exc}. "
            "It needs a C++17 compiler and ninja (pip install ninja); set FGS_GS_VERBOSE_BUILD=1 to see the build log"
        ) from exc


def load():
    """The compiled module (``View``, ``retain_freed_memory``), built on the first call."""
    global _module
    if _module is not None:
        return _module
    with _lock:
        if _module is None:
            _module = compile_extension(NAME, SOURCE, compile_flags(), ["-fopenmp"])
        return _module
