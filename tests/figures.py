"""Shared checks of the figures optplan saves (import as ``from tests.figures import ...``)."""

from __future__ import annotations

from pathlib import Path

from matplotlib.backends.backend_agg import FigureCanvasAgg


def drawn(fig):
    """The figure drawn again on an Agg canvas (the CLI closed it); returns its renderer."""
    canvas = FigureCanvasAgg(fig)
    canvas.draw()
    return canvas.get_renderer()


def assert_nothing_cut(fig) -> None:
    """Every artist of ``fig`` (titles and legends included) lies inside the figure."""
    tight = fig.get_tightbbox(drawn(fig))      # inches
    w, h = fig.get_size_inches()
    assert tight.x0 >= -0.01 and tight.y0 >= -0.01 and tight.x1 <= w + 0.01 and tight.y1 <= h + 0.01


def image_size(path: str | Path) -> tuple[int, int]:
    """Width and height in pixels of a saved image, the file closed again (no ResourceWarning)."""
    from PIL import Image

    with Image.open(path) as image:
        return image.size


def collection(ax, gid: str):
    """The one collection a plan view draws with ``gid`` (``"obstacles"``, ``"clearance-band"``), or None."""
    found = [c for c in ax.collections if c.get_gid() == gid]
    assert len(found) <= 1, f"{len(found)} collections with gid {gid!r}"
    return found[0] if found else None


def band_rings(ax) -> list:
    """The clearance band's rings drawn in ``ax``, each ``(n, 2)`` (empty when there is none)."""
    bands = collection(ax, "clearance-band")
    return [] if bands is None else list(bands.get_segments())


def obstacle_outlines(ax) -> list:
    """The obstacles' outline polygons drawn in ``ax`` (data coordinates), each ``(n, 2)``."""
    polys = collection(ax, "obstacles")
    return [] if polys is None else [p.vertices for p in polys.get_paths()]
