"""Nearness: which Context agents are nearest to a situation, for a guess and among validable agents.

The distance from a situation to an agent is measured to its validity box over the present signals,
each signal's gap divided by its metric (its spread over the labelled situations, over the square root
of its learnt relevance, :mod:`alex.percepts`): ``sqrt(sum((max(lo - x, x - hi, 0) / metric)^2))``
(:func:`plain`). The agents nearest are those at the minimal distance; ties go to confidence
(:func:`alex.proposal.best`).

With few agents and signals (at most :data:`CELLS` agent-signal cells, the Mountain Car's sizes) the
same formula runs on Python floats (:func:`plain_floats`): a dozen numpy calls on arrays of a few dozen
numbers cost more than the arithmetic. It is the same IEEE arithmetic in the same order, so the two
give the same bits (a property test holds them to it).

With many agents the search runs in two passes, so that it costs about one pass over the agents'
bounds and still finds exactly the agents :func:`plain` finds (near-ties included: an agent cut just
past a value and one grown to it sit one float apart, and which of them acts must not depend on
rounding):

1. an **estimate** over every agent, from each box's centre and half-width divided by the domains'
   widths (kept transposed by the store, :meth:`alex.context_agents.ContextAgentStore.scaled_boxes`):
   ``max(|x / scale - c| - h, 0)``, in a handful of numpy operations on ``signals x agents`` arrays;
2. :func:`plain` on the few agents whose estimate is within the estimate's rounding error of the
   smallest. That error is bounded by a few units of the last place of the largest scaled magnitude
   involved; the margin taken is a hundred times the bound.
"""

from __future__ import annotations

import math

import numpy as np

from .context_agents import ContextAgentStore
from .perception import Situation

#: Below this many agents the plain formula runs on all of them at once.
FEW = 64
#: Up to this many agent-signal cells the plain formula runs on Python floats.
CELLS = 128
#: Relative rounding error allowed for in the estimate (a hundred times what double precision makes).
ROUNDING = 1e-14


def plain(store: ContextAgentStore, rows: np.ndarray, situation: Situation) -> np.ndarray:
    """Squared distances from the situation to the boxes of ``rows`` over its present signals.

    Always summed in the order of the columns, one term after the other (gathering the columns gives
    numpy's sum that layout; a contiguous row of 8 or more would be summed pairwise): so a near-tie
    never depends on the order in which the observations list their signals, nor on whether a signal
    never seen yet (and accepted by every agent: a zero term) is counted.
    """
    cols = situation.layout.columns
    xs = situation.x[cols]
    lo = store.lo[rows][:, cols]
    hi = store.hi[rows][:, cols]
    gap = np.maximum(np.maximum(lo - xs, xs - hi), 0.0) / situation.metric[cols]
    return (gap * gap).sum(axis=1)


def plain_floats(store: ContextAgentStore, rows: list[int], situation: Situation) -> list[float]:
    """:func:`plain` on Python floats, term by term in the order of the columns (the same bits).

    ``max(lo - x, x - hi, 0)`` is taken by comparisons first: the subtraction that is positive is the
    larger (both are, only for a box whose bounds cross, and then the larger is kept, as numpy does);
    a zero term is not added, and adding it would change nothing."""
    layout = situation.layout
    values, sc = situation.values, situation.metric.tolist()
    columns = layout.columns
    terms = [(values[i], sc[c]) for c, i in zip(columns.tolist(), layout.order)]
    boxes = store.boxes_over(rows, columns, layout.key)
    out = [0.0] * len(boxes)
    for j, (v, w) in enumerate(terms):  # a column at a time, over the agents: fewer Python steps
        for i, box in enumerate(boxes):
            lo, hi = box[j]
            if v < lo:
                g = lo - v
                if v > hi and v - hi > g:
                    g = v - hi
            elif v > hi:
                g = v - hi
            else:
                continue
            g /= w
            out[i] += g * g
    return out


def nearest(store: ContextAgentStore, rows: np.ndarray, situation: Situation) -> np.ndarray:
    """The rows of ``rows`` at the smallest distance from the situation (ties: all of them)."""
    if rows.size * len(situation.values) <= CELLS:
        d = plain_floats(store, rows.tolist(), situation)
        least = min(d, default=0.0)
        top = [i for i, e in enumerate(d) if e == least]
        return rows[top[0]:top[0] + 1] if len(top) == 1 else rows[top]
    if rows.size <= FEW:
        return nearest_plain(store, rows, situation)
    centre, half, magnitude = store.scaled_boxes(situation.metric)
    gap, other = store.work(centre.shape)
    xs = situation.xs
    np.subtract(xs[:, None], centre, out=gap)  # every agent: cheaper than gathering the columns of ``rows``
    np.abs(gap, out=gap)
    gap -= half
    np.abs(gap, out=other)
    gap += other  # t + |t| = 2 max(t, 0), and cheaper than numpy's maximum
    gap *= gap
    estimate = np.add.reduce(gap, axis=0)  # four times the squared distance
    if rows.size != estimate.size:
        estimate = estimate[rows]
    least = float(estimate.min())
    if not math.isfinite(least):
        return nearest_plain(store, rows, situation)
    k = situation.layout.columns.size
    margin = 4.0 * math.sqrt(k) * ROUNDING * (1.0 + magnitude + float(np.abs(xs).max(initial=0.0)))
    near = rows[estimate <= (math.sqrt(least) + margin) ** 2]
    if near.size == 1:
        return near
    return nearest_plain(store, near if near.size else rows, situation)


def nearest_k(store: ContextAgentStore, rows: np.ndarray, situation: Situation, k: int) -> tuple[np.ndarray, np.ndarray]:
    """The ``k`` rows of ``rows`` nearest the situation and their squared distances (:func:`plain`), nearest
    first, ties in the order of ``rows``. With many agents the estimate of :func:`nearest` first keeps
    those within its rounding margin of the ``k``-th smallest, and :func:`plain` runs on those alone."""
    if rows.size > FEW:
        centre, half, magnitude = store.scaled_boxes(situation.metric)
        gap, other = store.work(centre.shape)
        xs = situation.xs
        np.subtract(xs[:, None], centre, out=gap)
        np.abs(gap, out=gap)
        gap -= half
        np.abs(gap, out=other)
        gap += other
        gap *= gap
        estimate = np.add.reduce(gap, axis=0)
        if rows.size != estimate.size:
            estimate = estimate[rows]
        kth = float(np.partition(estimate, k - 1)[k - 1])
        if math.isfinite(kth):
            cols = situation.layout.columns.size
            margin = 4.0 * math.sqrt(cols) * ROUNDING * (1.0 + magnitude + float(np.abs(xs).max(initial=0.0)))
            rows = rows[estimate <= (math.sqrt(kth) + margin) ** 2]
    d = plain(store, rows, situation)
    order = np.argsort(d, kind="stable")[:k]
    return rows[order], d[order]


def nearest_plain(store: ContextAgentStore, rows: np.ndarray, situation: Situation) -> np.ndarray:
    """:func:`nearest` by :func:`plain` alone."""
    d = plain(store, rows, situation)
    top = d == d.min()
    return rows[top] if top.any() else rows  # no minimum (distances beyond floats): all tie
