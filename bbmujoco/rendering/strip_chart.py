"""The strip chart drawn into each video frame: r, r_ref and V over the last few seconds.

The traces are drawn with numpy into the RGB frame (top row first), so the chart costs a
few small array operations per frame and a test can read it back: a :class:`Panel` maps a
value to a pixel row; the plotting area's columns span the last ``window`` seconds. The
last point of each trace is a dot centred on the area's last column, at the trace's
current value. The
backdrop and the legend (each trace's name and current value, in its colour) are drawn by
the renderer through MuJoCo's OpenGL before the frame is read back: :meth:`StripChart.box`
and :meth:`StripChart.legend` give their places.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

#: A rectangle in pixels: top row, left column, height, width (top row of the frame is 0).
Rect = tuple[int, int, int, int]
Colour = tuple[int, int, int]

GRID = (150, 152, 158)  # the value grid lines
DOT = 2  # px, half size of the square dot at each trace's last point
PAD = 6  # px, around the plotting areas inside the chart's box
TRACE_HALF = 1  # px, a trace is 2 TRACE_HALF + 1 pixels thick


@dataclass(frozen=True)
class Trace:
    """One series of the chart: its legend label, colour, samples and panel.

    Attributes
    ----------
    label : str
        Legend text before the current value (``r``, ``r_ref``, a run's name).
    colour : tuple of int
        RGB, 0-255.
    t : ndarray (N,)
        Sample times, s.
    values : ndarray (N,)
        Samples, in the panel's unit.
    panel : int
        0: the ball position panel (m); 1: the voltage panel (V).
    """

    label: str
    colour: Colour
    t: NDArray[np.float64]
    values: NDArray[np.float64]
    panel: int

    def at(self, times: NDArray[np.float64]) -> NDArray[np.float64]:
        """The series at ``times`` (linear interpolation); NaN before its first sample."""
        v = np.interp(times, self.t, self.values)
        return np.where(times >= self.t[0], v, np.nan)


@dataclass(frozen=True)
class Panel:
    """A plotting area and its value range: ``lo`` at the bottom row, ``hi`` at the top."""

    rect: Rect
    lo: float
    hi: float
    unit: str
    digits: str  # format of the current value, e.g. ".3f"
    ticks: tuple[float, ...]

    def row(self, value: NDArray[np.float64] | float) -> NDArray[np.float64]:
        """Pixel row (fractional) of ``value``, clipped to the panel."""
        top, _, height, _ = self.rect
        frac = (self.hi - np.asarray(value, dtype=float)) / (self.hi - self.lo)
        return top + np.clip(frac, 0.0, 1.0) * (height - 1)

    def text(self, label: str, value: float) -> str:
        """Legend text of a trace at ``value``: ``r 0.512 m``; ``-`` when there is none."""
        shown = format(value, self.digits) if math.isfinite(value) else "-"
        return f"{label} {shown} {self.unit}"


class StripChart:
    """The chart of ``traces`` over the last ``window`` seconds, laid out in ``box``.

    Parameters
    ----------
    box : Rect
        Where the chart sits in the frame, pixels.
    traces : sequence of Trace
        The series; each panel draws its traces in order (the last on top).
    r_range : tuple of float
        Range of the ball position panel, m (the beam: 0 to L).
    v_limit : float
        The voltage panel spans -v_limit to +v_limit, V.
    legend_height : int
        Height of one legend row, pixels (the renderer's font).
    window : float
        Seconds shown, s.
    """

    def __init__(
        self,
        box: Rect,
        traces: Sequence[Trace],
        r_range: tuple[float, float],
        v_limit: float,
        legend_height: int,
        window: float = 4.0,
    ) -> None:
        self._box, self.traces, self.window = box, tuple(traces), window
        self.legend_height = legend_height
        top, left, height, width = box
        rows = [self._legend_rows(i) * legend_height for i in (0, 1)]
        plot_height = height - sum(rows) - 3 * PAD
        heights = (round(0.64 * plot_height), plot_height - round(0.64 * plot_height))
        plot_left, plot_width = left + PAD, width - 2 * PAD - 2 * DOT - 2
        r_top = top + PAD + rows[0]
        v_top = r_top + heights[0] + PAD + rows[1]
        lo, hi = r_range
        self.panels = (
            Panel((r_top, plot_left, heights[0], plot_width), lo, hi, "m", ".3f", (lo, hi)),
            Panel(
                (v_top, plot_left, heights[1], plot_width),
                -v_limit,
                v_limit,
                "V",
                "+.2f",
                (-v_limit, 0.0, v_limit),
            ),
        )

    def _legend_rows(self, panel: int) -> int:
        return max(1, math.ceil(sum(tr.panel == panel for tr in self.traces) / 2))

    def box(self) -> Rect:
        """The chart's box (its backdrop), pixels."""
        return self._box

    def legend(self, now: float) -> list[tuple[Rect, str, Colour]]:
        """Each trace's legend slot, text (with its value at ``now``) and colour."""
        slots = []
        for index, panel in enumerate(self.panels):
            shown = [tr for tr in self.traces if tr.panel == index]
            _, left, _, width = self._box
            half = (width - 2 * PAD) // 2
            for j, tr in enumerate(shown):
                row_top = panel.rect[0] - self.legend_height * (self._legend_rows(index) - j // 2)
                rect = (row_top, left + PAD + (j % 2) * half, self.legend_height, half)
                value = float(tr.at(np.array([now]))[0])
                slots.append((rect, panel.text(tr.label, value), tr.colour))
        return slots

    def draw(self, frame: NDArray[np.uint8], now: float) -> None:
        """Draw the grid, the traces and their last points into ``frame`` (in place)."""
        for index, panel in enumerate(self.panels):
            top, left, height, width = panel.rect
            for tick in panel.ticks:
                frame[int(round(float(panel.row(tick)))), left : left + width] = GRID
            times = now - self.window + np.arange(width) / (width - 1) * self.window
            rows_of = np.arange(height)[:, None] + top
            for tr in self.traces:
                if tr.panel != index:
                    continue
                rows = np.round(panel.row(tr.at(times)))
                valid = np.isfinite(tr.at(times))
                prev = np.concatenate([rows[:1], rows[:-1]])
                prev = np.where(np.concatenate([[False], valid[:-1]]), prev, rows)
                lo = np.minimum(rows, prev) - TRACE_HALF
                hi = np.maximum(rows, prev) + TRACE_HALF
                mask = (rows_of >= lo) & (rows_of <= hi) & valid
                frame[top : top + height, left : left + width][mask] = tr.colour
                if valid[-1]:
                    r, c = int(rows[-1]), left + width - 1
                    frame[r - DOT : r + DOT + 1, c - DOT : c + DOT + 1] = tr.colour
