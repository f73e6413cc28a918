"""The import graph of the tree: the core imports no plugin, and no plugin imports another
plugin's modules (what they share is a core contract, passed in or looked up through the
plugin system). Every import counts, at module level or inside a function."""

from __future__ import annotations

import ast
import pathlib

ROOT = pathlib.Path(__file__).resolve().parents[1]
PLUGINS = sorted(p.name for p in (ROOT / "plugins").iterdir() if (p / "__init__.py").exists())


def _imports(path: pathlib.Path) -> list[tuple[int, str]]:
    tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out += [(node.lineno, a.name.split(".")[0]) for a in node.names]
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            out.append((node.lineno, node.module.split(".")[0]))
    return out


def _violations(package_dir: pathlib.Path, allowed: set[str]) -> list[str]:
    bad = []
    for path in sorted(package_dir.rglob("*.py")):
        for line, top in _imports(path):
            if top in PLUGINS and top not in allowed:
                shown = path.relative_to(ROOT) if path.is_relative_to(ROOT) else path
                bad.append(f"{shown}:{line} imports {top}")
    return bad


def test_there_are_plugins_to_check():
    assert {"fgs_sim", "fgs_scorers", "fgs_samplers", "fgs_gaussian", "fgs_lerobot"} <= set(PLUGINS)


def test_the_core_imports_no_plugin():
    assert _violations(ROOT / "fgs_core", allowed=set()) == []


def test_no_plugin_imports_another_plugin():
    bad = []
    for name in PLUGINS:
        bad += _violations(ROOT / "plugins" / name, allowed={name})
    assert bad == []


def test_the_check_would_see_a_violation(tmp_path):
    (tmp_path / "mod.py").write_text("def f():\n    from fgs_scorers.composite import CompositeScorer\n")
    assert _violations(tmp_path, allowed=set()) != []
