"""Figure helpers for experiments (matplotlib, Agg backend): labelled axes, units, legends, PNG."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

__all__ = ["new_figure", "save_figure", "legend_outside", "line_style"]

_DASHES = ["-", "--", ":", "-."]


def new_figure(nrows: int = 1, ncols: int = 1, *, width: float = 7.0, height: float = 2.6):
    """A figure with ``nrows x ncols`` axes, ``height`` inches per row."""
    fig, axes = plt.subplots(nrows, ncols, figsize=(width, height * nrows), squeeze=False, constrained_layout=True)
    return fig, axes


def save_figure(fig, path: str | Path) -> Path:
    """Save as PNG (120 dpi) and close."""
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(p, dpi=120)
    plt.close(fig)
    return p


def legend_outside(ax, **kw):
    """A legend to the right of the axes, never over the data (constrained layout makes room for it)."""
    kw.setdefault("fontsize", 7)
    return ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0, **kw)


def line_style(i: int, n: int = 1) -> dict:
    """Colour, dash and width of line ``i`` of ``n``: distinct for any ``n`` (10 colours x 4 dashes), earlier
    lines wider, so a line drawn exactly under a later one still shows at its edges."""
    return {"color": f"C{i % 10}", "ls": _DASHES[(i // 10 + i) % 4] if n > 1 else "-",
            "lw": 1.0 + 1.6 * (n - 1 - i) / max(1, n - 1)}
