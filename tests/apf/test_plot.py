"""Scene pictures render headless, in 2-D and 3-D, with paths."""

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from apf import load_scene, plot_scene  # noqa: E402
from tests.common import SCENES  # noqa: E402


def test_2d_and_3d_pictures(tmp_path):
    for name in ("paper-2d", "paper-3d-blocked"):
        scene = load_scene(SCENES / f"{name}.yaml")
        path = np.linspace(scene.start, scene.goal, 5)
        ax = plot_scene(scene, {"straight": path})
        out = tmp_path / f"{name}.png"
        ax.figure.savefig(out)
        plt.close(ax.figure)
        assert out.stat().st_size > 10_000
