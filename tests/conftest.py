"""Shared fixtures; the shared scenes and paths live in :mod:`tests.common`."""

from __future__ import annotations

import os

import pytest

from tests.common import SHIPPED_SCENES

os.environ.setdefault("MPLBACKEND", "Agg")


@pytest.fixture(params=SHIPPED_SCENES, ids=lambda p: p.stem)
def shipped_scene_path(request):
    return request.param
