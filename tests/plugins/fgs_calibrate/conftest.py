"""Shared fixtures of the fgs calibrate tests."""

import pytest


@pytest.fixture
def calibrate_cli(capsys):
    """``calibrate_cli(*ARGS)``: `fgs calibrate ARGS` in this process, as (exit code, stdout, stderr)."""
    from fgs_core.app.cli import main

    def run(*args: str) -> tuple[int, str, str]:
        capsys.readouterr()
        code = 0
        try:
            main(["calibrate", *args])
        except SystemExit as exc:
            code = int(exc.code or 0)
        out = capsys.readouterr()
        return code, out.out, out.err

    return run
