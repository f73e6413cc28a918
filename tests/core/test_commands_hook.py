"""A plugin contributes an `fgs` command through the fgs_add_commands hook; a taken name is a clear error."""

import os
import subprocess
import sys
import textwrap

import pytest

HELLO = '''
from fgs_core import ConfigError, hookimpl
from fgs_core.hookspecs import Command


def _add_arguments(parser):
    parser.add_argument("--who", default="world")
    parser.add_argument("--code", type=int, default=0)


def _run(args):
    if args.who == "nobody":
        raise ConfigError("--who nobody: say hello to somebody")
    print(f"hello {args.who}")
    return args.code


@hookimpl
def fgs_add_commands():
    return [Command(name="{name}", help="Say hello (a third-party command).", run=_run, add_arguments=_add_arguments)]
'''


def _plugin(tmp_path, module: str, name: str) -> str:
    (tmp_path / f"{module}.py").write_text(textwrap.dedent(HELLO.replace("{name}", name)))
    return module


def fgs(*args, tmp_path, plugins):
    env = {**os.environ, "FGS_PLUGINS": ",".join(plugins),
           "PYTHONPATH": os.pathsep.join([str(tmp_path), os.environ.get("PYTHONPATH", "")])}
    return subprocess.run([sys.executable, "-m", "fgs_core.app.cli", *args], capture_output=True, text=True, env=env, cwd=tmp_path, timeout=120)


def test_a_plugin_command_is_listed_and_run(tmp_path):
    mod = _plugin(tmp_path, "fgs_test_hello_cmd", "hello")
    out = fgs("--help", tmp_path=tmp_path, plugins=[mod])
    assert out.returncode == 0, out.stderr
    assert "  hello    Say hello (a third-party command)." in out.stdout and "  view " in out.stdout
    out = fgs("hello", "--who", "there", tmp_path=tmp_path, plugins=[mod])
    assert out.returncode == 0 and out.stdout == "hello there\n", out.stderr
    out = fgs("hello", "--code", "3", tmp_path=tmp_path, plugins=[mod])
    assert out.returncode == 3 and out.stdout == "hello world\n"
    out = fgs("hello", "--help", tmp_path=tmp_path, plugins=[mod])
    assert out.returncode == 0 and out.stdout.startswith("usage: fgs hello") and "Say hello" in out.stdout
    out = fgs("hello", "--who", "nobody", tmp_path=tmp_path, plugins=[mod])
    assert out.returncode == 2 and out.stderr == "fgs: error: --who nobody: say hello to somebody\n"


def test_a_command_name_taken_twice_is_a_one_line_error(tmp_path):
    clash = _plugin(tmp_path, "fgs_test_run_cmd", "run")
    out = fgs("plugins", tmp_path=tmp_path, plugins=[clash])
    assert out.returncode == 2 and out.stdout == ""
    assert out.stderr == "fgs: error: plugin 'fgs_test_run_cmd' adds the command 'run', a built-in command of fgs; rename it\n"
    first, second = _plugin(tmp_path, "fgs_test_hi_a", "hi"), _plugin(tmp_path, "fgs_test_hi_b", "hi")
    out = fgs("hi", tmp_path=tmp_path, plugins=[first, second])
    assert out.returncode == 2 and "Traceback" not in out.stderr and len(out.stderr.splitlines()) == 1
    assert out.stderr.startswith("fgs: error: command 'hi' added twice: by plugin 'fgs_test_hi_a' and by plugin 'fgs_test_hi_b'")


def test_collect_commands_in_process(tmp_path, monkeypatch):
    from fgs_core.app.cli import COMMANDS
    from fgs_core.app.commands import collect_commands
    from fgs_core.errors import ConfigError
    from fgs_core.registry import build_plugin_system

    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.delenv("FGS_PLUGINS", raising=False)
    mod = _plugin(tmp_path, "fgs_test_greet_cmd", "greet")
    found = collect_commands(build_plugin_system(extra_modules=[mod], autoload=False), COMMANDS)
    assert list(found) == ["greet"] and found["greet"][1] == mod
    command = found["greet"][0]
    assert command(["--who", "you", "--code", "4"]) == 4
    clash = _plugin(tmp_path, "fgs_test_merge_cmd", "merge")
    with pytest.raises(ConfigError, match="plugin 'fgs_test_merge_cmd' adds the command 'merge', a built-in command"):
        collect_commands(build_plugin_system(extra_modules=[clash], autoload=False), COMMANDS)


def test_a_first_party_command_without_its_plugin_names_what_to_install(tmp_path):
    env = {**os.environ, "FGS_DISABLE_PLUGIN_AUTOLOAD": "1", "FGS_PLUGINS": ""}
    out = subprocess.run([sys.executable, "-m", "fgs_core.app.cli", "view", "run"], capture_output=True, text=True, env=env, cwd=tmp_path, timeout=120)
    assert out.returncode == 2 and "Traceback" not in out.stderr
    assert out.stderr.startswith("fgs: error: fgs view needs the fgs_viewer plugin of forecast-gs: pip install 'forecast-gs[viewer]'")
