"""The one plot style of the reproduction's figures (matplotlib, drawn off screen).

matplotlib is an optional dependency (the ``plot`` extra), so it is imported when the first
figure is drawn, not when the package is.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

__all__ = ["RC_PARAMS", "pyplot", "save"]

#: Sizes of a two-column paper figure, a light grid, tight bounding boxes.
RC_PARAMS: dict[str, Any] = {
    "font.size": 9, "axes.titlesize": 9, "axes.labelsize": 9, "legend.fontsize": 7.5,
    "xtick.labelsize": 8, "ytick.labelsize": 8, "axes.grid": True, "grid.alpha": 0.3,
    "figure.dpi": 100, "savefig.dpi": 150, "savefig.bbox": "tight",
}


def pyplot() -> Any:
    """matplotlib.pyplot on the Agg backend with :data:`RC_PARAMS` applied."""
    import matplotlib  # noqa: PLC0415 - optional dependency, see the module docstring

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # noqa: PLC0415

    plt.rcParams.update(RC_PARAMS)
    return plt


def save(fig: Any, path: Path) -> None:
    """Write ``fig`` to ``path`` and free it."""
    fig.savefig(path)
    pyplot().close(fig)
