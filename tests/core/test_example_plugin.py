"""The example third-party plugin in docs/examples is found through its entry point."""

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

EXAMPLE = Path(__file__).resolve().parents[2] / "docs" / "examples" / "fgs-example-plugin"


@pytest.fixture
def example_on_path(tmp_path):
    """Make the example importable and its entry point visible, as `pip install` would: a
    dist-info directory with entry_points.txt next to the package on sys.path."""
    dist = tmp_path / "fgs_example_plugin-0.1.0.dist-info"
    dist.mkdir()
    (dist / "METADATA").write_text("Metadata-Version: 2.1\nName: fgs-example-plugin\nVersion: 0.1.0\n")
    (dist / "entry_points.txt").write_text("[fgs.plugins]\nexample = fgs_example_plugin.plugin\n")
    (dist / "top_level.txt").write_text("fgs_example_plugin\n")
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(tmp_path), str(EXAMPLE), os.environ.get("PYTHONPATH", "")])}
    return env


def test_example_plugin_is_listed_with_its_distribution(example_on_path):
    out = subprocess.run([sys.executable, "-m", "fgs_core.app.cli", "plugins", "--json"], capture_output=True, text=True, env=example_on_path)
    assert out.returncode == 0, out.stderr
    comps = {(c["kind"], c["name"]): c for c in json.loads(out.stdout)["components"]}
    assert comps[("scorer", "example_centered")]["distribution"] == "fgs-example-plugin"


def test_example_scorer_passes_the_scorer_suite():
    sys.path.insert(0, str(EXAMPLE))
    try:
        from fgs_example_plugin.scorer import CenteredScorer

        from fgs_core.testing import scenes

        scene = scenes.make_tabletop_scene()
        task = scenes.apple_in_bowl_task(scene)
        assert CenteredScorer().score(scene, task, []) == []
    finally:
        sys.path.remove(str(EXAMPLE))


@pytest.mark.slow
@pytest.mark.sim
def test_example_plugin_selected_by_override_runs_in_an_episode(example_on_path, tmp_path):
    out_dir = tmp_path / "run"
    out = subprocess.run(
        [sys.executable, "-m", "fgs_core.app.cli", "run", "scorer=example_centered", f"hydra.run.dir={out_dir}", "save_scene=false", "representation=pointcloud"],
        capture_output=True, text=True, env=example_on_path, timeout=600,
    )
    assert out.returncode == 0, out.stderr[-3000:]
    ep = json.loads((out_dir / "episode.json").read_text())
    assert ep["candidates"] and all("E_example_center" in c["terms"] for c in ep["candidates"])
    assert any(p.get("distribution") == "fgs-example-plugin" for p in ep["plugins"])
    plugins = json.loads((out_dir / ".hydra" / "plugins.json").read_text())
    assert any(p.get("name") == "example_centered" and p.get("type") == "component" for p in plugins)
