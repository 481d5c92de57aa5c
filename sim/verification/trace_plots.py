"""Traces of one signal from two implementations, readable spike by spike (``make compare``).

One row per signal: on the left the whole run, then a ``WINDOW_S`` window centred on a chosen
spike (the spike nearest the middle of the run of the train given for the signal: the neuron's
own, a terminal's presynaptic spikes; the middle of the run if there is none), then ``ZOOM_S``
around the same spike, where every tick is a marker (a membrane's step and decay, a terminal's
facilitation step); the reference as a line, the other implementation as markers, and under each
the difference (other - reference) in a small panel of its own.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.figure import Figure
from matplotlib.ticker import FormatStrFormatter

__all__ = ["WINDOW_S", "ZOOM_S", "chosen_spike", "plot_trace_pairs"]

WINDOW_S = 2.0
ZOOM_S = 0.05
_MARKERS = 400            # markers drawn in a panel, at most (every tick in the zoom)


def chosen_spike(t: np.ndarray, spikes: np.ndarray) -> float | None:
    """The time of the spike (``spikes`` nonzero) nearest the middle of ``t``; None if none."""
    fired = t[np.flatnonzero(spikes)]
    if fired.size == 0:
        return None
    return float(fired[np.argmin(np.abs(fired - (t[0] + t[-1]) / 2))])


def _window(t: np.ndarray, centre: float, width: float) -> slice:
    lo = min(max(centre - width / 2, t[0]), max(t[-1] - width, t[0]))
    return slice(int(np.searchsorted(t, lo)), int(np.searchsorted(t, lo + width, "right")))


def plot_trace_pairs(t: np.ndarray, reference: np.ndarray, other: np.ndarray,
                     spikes: np.ndarray, *, labels: list[str], names: tuple[str, str],
                     ylabel: str, title: str, path: str | Path) -> Path:
    """``reference`` and ``other`` (ticks x signals) over ``t`` (s), one row per signal;
    ``spikes`` (ticks x signals) the spike train that chooses each signal's window;
    ``names`` = (reference, other) as the legend names them."""
    n = reference.shape[1]
    if other.shape != reference.shape or spikes.shape != reference.shape or len(labels) != n:
        raise ValueError(f"reference {reference.shape}, other {other.shape}, spikes "
                         f"{spikes.shape} and {len(labels)} labels do not match")
    height = 2.3 * n + 0.6
    fig = Figure(figsize=(14, height))
    # fixed margins: a constrained layout of this many axes takes tens of seconds
    rows = fig.add_gridspec(n, 1, left=0.05, right=0.99, bottom=0.55 / height,
                            top=1 - 0.7 / height, hspace=0.45)
    diff = other - reference
    for i in range(n):
        grid = rows[i].subgridspec(2, 3, height_ratios=(3, 1), width_ratios=(1.4, 1, 0.6),
                                   hspace=0.15, wspace=0.12)
        spike = chosen_spike(t, spikes[:, i])
        centre = spike if spike is not None else (t[0] + t[-1]) / 2
        parts = (slice(None), _window(t, centre, WINDOW_S), _window(t, centre, ZOOM_S))
        for col, part in enumerate(parts):
            ax, ax_d = fig.add_subplot(grid[0, col]), fig.add_subplot(grid[1, col])
            ax_d.sharex(ax)
            tt = t[part]
            every = max(1, -(-tt.size // _MARKERS))
            ax.plot(tt, reference[part, i], "k-", lw=0.7, label=names[0])
            ax.plot(tt[::every], other[part, i][::every], "o", color="tab:red", ms=2.2,
                    mfc="none", mew=0.6, label=names[1])
            if col and spike is not None:
                ax.axvline(spike, color="tab:green", lw=0.6, ls=":")
            d = diff[part, i]
            ax_d.plot(tt, d, "-", color="tab:blue", lw=0.7)
            ax_d.axhline(0, color="0.7", lw=0.5)
            largest = float(np.abs(d).max()) if d.size else 0.0
            ax_d.text(0.99, 0.9, f"max |diff| = {largest:.3g}", transform=ax_d.transAxes,
                      ha="right", va="top", fontsize=6)
            ax.tick_params(labelbottom=False, labelsize=7)
            ax_d.tick_params(labelsize=6)
            ax_d.yaxis.set_major_formatter(FormatStrFormatter("%.2g"))   # no offset text
            if col == 0:
                ax.set_title(f"{labels[i]}: whole run", fontsize=8, loc="left")
                ax.set_ylabel(ylabel, fontsize=7)
                ax_d.set_ylabel(f"{names[1]} -\n{names[0]}", fontsize=6)
            else:
                at = (f"around the spike at {spike:.3f} s (dotted)" if spike is not None
                      else "in the middle of the run (no spike)")
                width = f"{WINDOW_S:g} s" if col == 1 else f"{ZOOM_S * 1000:g} ms"
                ax.set_title(f"{width} {at}", fontsize=8, loc="left")
            if i == 0 and col == 0:
                ax.legend(fontsize=7, loc="upper right")
            if i == n - 1:
                ax_d.set_xlabel("model time (s)", fontsize=7)
    fig.suptitle(title, y=1 - 0.1 / height, va="top")
    path = Path(path)
    fig.savefig(path, dpi=90)
    return path
