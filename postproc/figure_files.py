"""Writing a Matplotlib figure to PNG at a known cost (pure I/O: no metric is computed here).

Margins are fixed per kind of figure rather than found by ``tight_layout``: for the few small
figures of a run, the layout search cost more than drawing them (0.9 of 1.8 s on a 300-sphere run,
where the solver took 1.2 s). PNGs are written with light zlib compression (level 1), which encodes
faster than the default level 6 for files about 15 % larger.
"""
from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

# room for the tick labels and axis label on the left and below, and a title above
PLOT_MARGINS = {"left": 0.14, "right": 0.97, "bottom": 0.13, "top": 0.91}
PNG_OPTIONS = {"compress_level": 1}


def save_png(fig, path, dpi: int, **margins) -> Path:
    """Lay ``fig`` out with PLOT_MARGINS (``margins`` override them), write it to ``path``, close it."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.subplots_adjust(**{**PLOT_MARGINS, **margins})
    fig.savefig(path, dpi=dpi, pil_kwargs=PNG_OPTIONS)
    plt.close(fig)
    return path
