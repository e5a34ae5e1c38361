"""Shared fixtures; the shared scenes and paths live in :mod:`tests.common`."""

from __future__ import annotations

import os

import pytest

from tests.common import SHIPPED_SCENES

os.environ.setdefault("MPLBACKEND", "Agg")


@pytest.fixture(params=SHIPPED_SCENES, ids=lambda p: p.stem)
def shipped_scene_path(request):
    return request.param


@pytest.fixture
def saved_figures(monkeypatch):
    """Every matplotlib figure saved while the test runs (the CLI closes them; their artists stay inspectable)."""
    from matplotlib.figure import Figure

    figures = []
    save = Figure.savefig

    def recording(self, *args, **kwargs):
        figures.append(self)
        return save(self, *args, **kwargs)

    monkeypatch.setattr(Figure, "savefig", recording)
    return figures
