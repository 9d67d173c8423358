"""What every figure shares: wrapped titles, a least span per axis, a legend beside the
panel, saving."""

from __future__ import annotations

import textwrap
from pathlib import Path

import matplotlib.pyplot as plt

TITLE_CHARS = 95
"""Titles are wrapped at this many characters, so that none is cut off."""


def title(ax, text: str) -> None:
    """A panel title wrapped to fit the figure."""
    ax.set_title("\n".join(textwrap.wrap(text, TITLE_CHARS)), fontsize=9)


def least_span(ax, span: float) -> None:
    """Widen the y axis to at least `span` (in the axis' unit) around its data, so that
    a quantity that stays put (to 1e-11) is drawn flat, not blown up into its noise."""
    lo, hi = ax.get_ylim()
    if hi - lo < span:
        mid = 0.5 * (lo + hi)
        ax.set_ylim(mid - span / 2, mid + span / 2)


def legend_beside(ax, fontsize: float = 7) -> None:
    """The legend right of the panel, where a long list of joints hides no data."""
    ax.legend(loc="center left", bbox_to_anchor=(1.01, 0.5), fontsize=fontsize)


def save(fig, path: Path) -> None:
    """Lay the figure out, write it, free it."""
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
