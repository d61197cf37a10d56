"""Tracking metrics of a run: per declared tracking pair, RMSE and peak error.

RMSE as seed 002 eq. 64: sqrt(1/n sum_k (q_d,k - q_k)^2) over the n recorded samples, in the
pair's display unit (degrees for the joint angles: the factor converts from radians).
"""

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class TrackingResult:
    name: str
    rmse: float
    peak: float
    unit: str
    samples: int


def tracking_errors(recorder, tracking):
    """``{pair name: error time series in its display unit}`` for the declared pairs."""
    out = {}
    for pair in tracking:
        ref = recorder.column(pair.reference)
        act = recorder.column(pair.actual)
        out[pair.name] = pair.factor * (ref - act)
    return out


def tracking_metrics(recorder, tracking):
    """RMSE and peak of each tracking error; empty when nothing was recorded."""
    results = []
    for pair, e in zip(tracking, tracking_errors(recorder, tracking).values()):
        if len(e) == 0:
            continue
        results.append(TrackingResult(pair.name, float(np.sqrt(np.mean(e * e))),
                                      float(np.max(np.abs(e))), pair.display_unit, len(e)))
    return results


def format_metrics(results):
    """A small fixed-width table of the metrics, for the terminal."""
    if not results:
        return "(no tracking pairs declared)"
    w = max(len(r.name) for r in results)
    lines = [f"{'':{w}}  {'RMSE':>12}  {'peak':>12}"]
    for r in results:
        lines.append(f"{r.name:{w}}  {r.rmse:12.6f}  {r.peak:12.6f}  {r.unit}")
    return "\n".join(lines)
