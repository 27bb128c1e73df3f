"""Fixtures for the simulation tests (the hypothesis profile is set by tests/conftest.py)."""

from __future__ import annotations

from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]


@pytest.fixture
def scenes_dir() -> Path:
    """The repository's ``scenes/`` directory."""
    return REPO / "scenes"
