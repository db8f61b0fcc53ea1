"""matplotlib.pyplot on demand: importing it costs ~0.3 s, which runs without figures need not pay.

Also the two steps every figure of the report ends with: :func:`finish` an axis (labels, title, the light
grid, a legend where a line is named) and :func:`save` the figure (tight layout, write, close).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any


def pyplot() -> Any:
    """``matplotlib.pyplot`` on the file-only Agg backend (runs on machines without a display)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def finish(ax: Any, xlabel: str = "", ylabel: str = "", title: str = "", **legend: Any) -> None:
    """Label and title ``ax`` (empty: left as is), grid it lightly, and add a legend (with the keywords
    ``legend``) if any line has a label."""
    if xlabel:
        ax.set_xlabel(xlabel)
    if ylabel:
        ax.set_ylabel(ylabel)
    if title:
        ax.set_title(title)
    ax.grid(alpha=0.3)
    if ax.get_legend_handles_labels()[0]:
        ax.legend(**legend)


def save(fig: Any, path: Path, dpi: int = 120, written: list[Path] | None = None) -> Path:
    """Lay ``fig`` out, write it to ``path`` and close it; append ``path`` to ``written`` if given."""
    fig.tight_layout()
    fig.savefig(path, dpi=dpi)
    pyplot().close(fig)
    if written is not None:
        written.append(path)
    return path
