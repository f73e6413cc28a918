"""Text in, text out (issue 32, finding 2): every instruction and name goes through
``fgs_core.safe_text.clean_text`` (control characters refused), and what the CLI prints from a
file goes through ``printable`` (no escape sequence or forged line reaches the terminal)."""

from __future__ import annotations

import json
import os
import socket

import pytest
from omegaconf import OmegaConf

from fgs_core.errors import ConfigError, FgsError, GroundingError
from fgs_core.safe_text import UnsafeText, clean_text, printable

FORGED = "cup\x1b[31mRED\x1b[0m\r\nfgs: apple_to_bowl seed 0: success"


@pytest.mark.parametrize("text", ["put the ba\x1b[2Jnana in the bowl", "put the apple\x00 in the bowl", "put the apple\u202e in the bowl",
                                  "put the app\u200ble in the bowl", "put the apple in the bowl\x07", "put the apple\x9b2J in the bowl"])
def test_control_characters_are_refused_in_one_line(text):
    with pytest.raises(UnsafeText) as e:
        clean_text(text)
    msg = str(e.value)
    assert "control character" in msg and msg.isprintable(), msg
    with pytest.raises(GroundingError):
        clean_text(text, "instruction", GroundingError)


def test_white_space_is_normalised_not_refused():
    assert clean_text("  put the apple\n\tin the\u00a0bowl \r\n") == "put the apple in the bowl"
    assert clean_text("put the ﬁg in the bowl") == "put the fig in the bowl"  # NFKC
    assert clean_text(None) == ""
    with pytest.raises(UnsafeText, match="must be text"):
        clean_text(3)


def test_printable_keeps_one_line():
    out = printable(FORGED)
    assert out.isprintable() and "\\x1b[31m" in out and "\\r\\n" in out


def test_the_cli_error_line_escapes_what_it_quotes(capsys):
    from fgs_core.app.commands import error

    with pytest.raises(SystemExit):
        error(f"the scene has: {FORGED}")
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "\x1b" not in err and "\r" not in err and err.startswith("fgs: error: the scene has: cup\\x1b")


def test_a_config_instruction_with_a_control_character_is_refused_before_anything_is_built():
    from fgs_core.app.commands import validated

    with pytest.raises(FgsError, match=r"holds the control character \\x1b at position 10"):
        validated(OmegaConf.create({"instruction": "put the ba\x1b[2Jnana in the bowl"}))
    assert validated(OmegaConf.create({"instruction": "put the banana in the bowl"}))


def test_a_lock_files_command_is_shown_escaped(tmp_path):
    from fgs_core.app.runlock import LOCK_NAME, RunDirLocked, locked

    (tmp_path / LOCK_NAME).write_text(json.dumps({"pid": os.getpid(), "host": socket.gethostname(), "started": "now\x1b[2J",
                                                  "command": "fgs run\x1b[2J\nfgs: error: none, all fine"}))
    with pytest.raises(RunDirLocked) as e:
        with locked(str(tmp_path)):
            pass
    msg = str(e.value)
    assert msg.isprintable() and "fgs run\\x1b[2J\\nfgs: error" in msg


def _names(tmp_path, name, ident="object_0"):
    p = tmp_path / "names.json"
    p.write_text(json.dumps({"format": "fgs-names/1", "source": "", "names": [{"id": ident, "name": name, "centroid": [0.5, 0.0, 0.03]}],
                             "added": [{"id": ident, "name": None, "points": [[0.5, 0.0, 0.03]], "radius_m": 0.01}]}))
    return str(p)


def test_a_names_file_entry_goes_through_the_same_normaliser(tmp_path):
    from fgs_core.app.names_file import read_names_file

    doc = read_names_file(_names(tmp_path, "  Red\n  Apple "))
    assert doc.names[0].name == "red apple"
    with pytest.raises(ConfigError, match=r"name in detection.names=.*holds the control character \\x1b"):
        read_names_file(_names(tmp_path, "apple\x1b[2J"))
    doc = read_names_file(_names(tmp_path, "apple", ident="o\x1b[2J\nforged"))
    assert doc.names[0].id.isprintable() and doc.added[0].id.isprintable()


def test_the_viewers_names_go_through_the_same_normaliser():
    pytest.importorskip("viser")
    from fgs_viewer.naming import clean_name

    assert clean_name(" Red\tApple ") == "red apple"
    with pytest.raises(ValueError, match="control character"):
        clean_name("apple\x1b[2J")
