"""Headless Chromium for the tests that open pages (Debian's ``chromium``, driven by Playwright; ``.ci/run``
installs it with apt when it is missing)."""

from __future__ import annotations

import io
import shutil

import numpy as np

CHROMIUM_FLAGS = ("--headless", "--no-sandbox", "--disable-gpu", "--enable-unsafe-swiftshader",
                  "--use-angle=swiftshader", "--disable-background-networking", "--disable-component-update",
                  "--disable-sync", "--no-first-run", "--disable-quic")
"""WebGL on the CPU (SwiftShader), and none of Chromium's own connections (the closed network refuses them)."""


def chromium() -> str | None:
    """The Chromium executable, or ``None``."""
    return next((p for p in map(shutil.which, ("chromium", "chromium-browser")) if p), None)


def changed_share(a: bytes, b: bytes) -> float:
    """The share of pixels that differ between two screenshots of the same size."""
    from PIL import Image

    x, y = (np.asarray(Image.open(io.BytesIO(png)).convert("RGB")).astype(int) for png in (a, b))
    return float((np.abs(x - y).max(axis=2) > 6).mean())


BACKGROUNDS = ((255, 255, 255), (244, 244, 240))
"""The page's and the plan view's background colours (``optplan/preview``)."""


def pixel_stats(png: bytes, backgrounds: tuple[tuple[int, int, int], ...] = BACKGROUNDS) -> tuple[float, int]:
    """The share of a screenshot's pixels that are none of the ``backgrounds`` (within 6 levels), and the number of
    distinct colours."""
    from PIL import Image

    rgb = np.asarray(Image.open(io.BytesIO(png)).convert("RGB")).reshape(-1, 3).astype(int)
    plain = np.zeros(len(rgb), dtype=bool)
    for colour in backgrounds:
        plain |= (np.abs(rgb - np.array(colour)) <= 6).all(axis=1)
    return 1.0 - plain.mean(), len(np.unique(rgb, axis=0))
