"""Fixtures shared by the detector tests: a tiny randomly initialised SAM saved with
``save_pretrained`` (the prompted detectors and ``sam_auto`` load it like real weights)."""

from __future__ import annotations

import pytest


@pytest.fixture(scope="session")
def sam_dir(tmp_path_factory):
    """A folder holding a tiny SAM and its processor; skips without torch and transformers."""
    pytest.importorskip("torch")
    pytest.importorskip("transformers")
    from fgs_core.testing.tiny_models import save_tiny_sam

    d = tmp_path_factory.mktemp("sam")
    save_tiny_sam(d)
    return str(d)
