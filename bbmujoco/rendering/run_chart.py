"""What a video's strip chart shows of its runs: r, r_ref where the run has one, and V.

An open-loop run has no reference (its ``r_ref`` is only the loop's bookkeeping of the
starting position), so it shows none: neither in the chart nor on the beam.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from bbmujoco.machine.params import BallBeamParams
from bbmujoco.rendering.strip_chart import Colour, Rect, StripChart, Trace
from bbmujoco.simulation.run import Run

#: Colours of the runs' traces (the first run's r is ``RUN_COLOURS[0]``), RGB.
RUN_COLOURS: tuple[Colour, ...] = ((60, 160, 255), (255, 150, 40), (90, 210, 110), (200, 110, 230))
REFERENCE_COLOUR: Colour = (235, 45, 35)
VOLTAGE_COLOUR: Colour = (250, 205, 60)  # of a run shown alone


def reference_of(run: Run) -> NDArray[np.float64] | None:
    """The run's ball reference r_ref, m; None for an open-loop run or one without it.

    Open loop is what ``simulate --voltage`` records (``controller`` ``"open"`` in the meta)
    or what the loop's open-loop controller reports (``open_loop_voltage``).
    """
    if run.meta.get("controller") == "open" or "open_loop_voltage" in run.meta:
        return None
    return run.extra.get("r_ref")


def chart_of(
    runs: Sequence[tuple[str, Run]],
    p: BallBeamParams,
    box: Rect,
    legend_height: int,
) -> StripChart:
    """The strip chart of labelled ``runs``: each run's r and V, the first reference found.

    A run shown alone is labelled ``r`` and ``V``; several runs by their labels, in
    :data:`RUN_COLOURS`. The voltage panel spans the rated voltage, or the largest voltage
    of the runs if that is more.
    """
    alone = len(runs) == 1
    traces = []
    for i, (label, run) in enumerate(runs):
        traces.append(Trace("r" if alone else label, RUN_COLOURS[i], run.t, run.x[:, 2], 0))
    ref = next(((run, r) for _, run in runs if (r := reference_of(run)) is not None), None)
    if ref is not None:
        traces.insert(0, Trace("r_ref", REFERENCE_COLOUR, ref[0].t, ref[1], 0))
    for i, (label, run) in enumerate(runs):
        colour = VOLTAGE_COLOUR if alone else RUN_COLOURS[i]
        traces.append(Trace("V" if alone else label, colour, run.t, run.u, 1))
    v_limit = max(p.rated_voltage, *(float(np.abs(run.u).max()) for _, run in runs))
    return StripChart(box, traces, (0.0, p.beam_length), v_limit, legend_height)
