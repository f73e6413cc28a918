"""Task files from the command line (issue 32, finding 4): a malformed YAML is one line naming
the file, its line and column (it ended in the YAML parser's traceback); a task with two
manipulated objects is refused (it ran, moving one of them)."""

from __future__ import annotations

import os

import pytest

from fgs_core.app.commands import task_file_overrides, task_yaml_error

CONF = os.path.join(os.path.dirname(__file__), "..", "..", "conf", "task")


@pytest.mark.parametrize("text, why", [
    ("name: bad\nobjects:\n  apple: {role: manipulated\n  x: [1, 2\n", r"not valid YAML at line 4, column 4"),
    ("name: [unclosed\n", r"not valid YAML at line 2"),
    ("\tname: tabs\n", r"not valid YAML at line 1"),
    ("- a\n- b\n", r"must hold a mapping .* got list"),
    ("just text\n", r"must hold a mapping .* got str"),
])
def test_a_malformed_task_file_is_one_line(tmp_path, capsys, text, why):
    p = tmp_path / "bad.yaml"
    p.write_text(text)
    assert task_yaml_error(str(p)) is not None
    with pytest.raises(SystemExit) as e:
        task_file_overrides([f"task={p}"])
    assert e.value.code == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith(f"fgs: error: task={p}: ") and "Traceback" not in err
    assert __import__("re").search(why, err), err


def test_a_good_task_file_reads(tmp_path):
    assert task_yaml_error(os.path.join(CONF, "apple_to_bowl.yaml")) is None
    out = task_file_overrides([f"task={os.path.join(CONF, 'apple_to_bowl.yaml')}"])
    assert out[0] == "task=apple_to_bowl"


def test_two_manipulated_objects_are_refused():
    pytest.importorskip("pybullet")
    import yaml

    from fgs_core.errors import ConfigError
    from fgs_sim.task import parse_task

    with open(os.path.join(CONF, "apple_to_bowl.yaml")) as f:
        task = yaml.safe_load(f)
    parse_task(task)
    task["objects"]["lemon"]["role"] = "manipulated"
    with pytest.raises(ConfigError, match=r"field 'objects': 'lemon' has role 'manipulated' but no goal moves it \(moved: apple\)"):
        parse_task(task)


def test_an_error_in_a_given_task_file_names_that_file_not_the_shipped_task_of_its_name(tmp_path):
    """task=path/to/file.yaml whose task keeps a shipped task's name: the error is the given file's."""
    import subprocess
    import sys

    with open(os.path.join(CONF, "apple_to_bowl.yaml")) as f:
        text = f.read()
    mine = tmp_path / "my_apple.yaml"
    assert "mass: 0.18" in text
    mine.write_text(text.replace("mass: 0.18", "mass: -1", 1))
    fgs = os.path.join(os.path.dirname(sys.executable), "fgs")
    out = subprocess.run([fgs, "run", f"task={mine}", f"hydra.run.dir={tmp_path / 'run'}"], capture_output=True, text=True, timeout=300)
    assert out.returncode == 2 and f"task 'apple_to_bowl' ({mine})" in out.stderr and "conf/task" not in out.stderr, out.stderr[-800:]
