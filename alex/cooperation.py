"""The cooperative behaviour of the Context agents: the three non-cooperative situations (paper 3.3.3).

(a) **Several proposers.** The most confident agent is selected (:meth:`alex.learner.Alex.best`). With
    the tutor acting, every valid agent is judged by the tutor's action, which settles the conflict: the
    ones that agree gain confidence, the others lose it and exclude the situation. Without the tutor,
    and only with ``learn_in_autonomy``, the outvoted valid agents with another action exclude it
    (paper 3.3.4: an agent less confident than another "has to self-organize its context description
    to exclude the current situation").
(b) **A proposal contradicting the tutor.** A valid agent whose action is not the tutor's receives
    F = 0 and cuts one bound to exclude the situation (:meth:`ContextAgentStore.exclude`); a validable
    winner that proposed another action receives "no good" (F = 0) too.
(c) **Incompetence** (no valid agent proposes the tutor's action). First the validable agents: the
    selected one if it proposed the tutor's action, else the nearest with the tutor's action grows to
    include the situation. Else the agent that acted at the previous step grows to include it, if it
    has the tutor's action and ranges on exactly the present signals (``extend_previous``: the tutor
    is going on with what it just showed). Else a new agent is created around the current situation
    with the tutor's action. (Incompetence with the tutor idle is the learner's ``autonomy`` choice,
    see :mod:`alex.learner`.)

An agent whose confidence falls below the death threshold, or whose range inverts, destroys itself.
"""

from __future__ import annotations

from collections.abc import Hashable
from typing import TYPE_CHECKING

import numpy as np

from . import confidence as conf_rule
from .feedback import Feedback

if TYPE_CHECKING:
    from .learner import Alex


class Cooperation:
    """The self-organisation of one decision cycle, and what it did (for :class:`alex.learner.Decision`)."""

    def __init__(self, learner: Alex, x: np.ndarray, rows: np.ndarray, valid: np.ndarray, winner: int) -> None:
        self.learner = learner
        cols = np.flatnonzero(np.isfinite(x))
        self.present = (cols, x[cols])
        self.store = learner._store
        self.x = x
        self.rows = rows
        self.valid = valid
        self.winner = winner
        ids = self.store.ids
        self.valid_ids = tuple(ids[rows[valid]].tolist()) if rows.size else ()
        self.validable_ids = tuple(ids[rows[~valid]].tolist()) if rows.size else ()
        self.selected_id: int | None = int(ids[winner]) if winner >= 0 else None
        self.created_id: int | None = None
        self.extended_id: int | None = None
        self.destroyed_ids: tuple[int, ...] = ()

    def _bounds(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Per signal: new agents' half-width and step, and the step clamps, from the domains now."""
        lr = self.learner
        scale = lr._signals.scale()
        dmin, dmax = lr.delta_min * scale, lr.delta_max * scale
        return lr.initial_width * scale, np.clip(lr.delta_init * scale, dmin, dmax), dmin, dmax

    def learn(self, tutor_action: Hashable, feedback: Feedback) -> None:
        """Self-organise on the tutor's action (NCS a, b and c)."""
        lr, store, x = self.learner, self.store, self.x
        same = lr._actions.same_as(tutor_action)
        half, delta0, dmin, dmax = self._bounds()
        alpha = lr.alpha
        touched = []
        helpless = np.zeros(0, dtype=np.intp)
        competent = False
        valid_rows = self.rows[self.valid]
        if valid_rows.size:
            store.open_to_ranges(valid_rows, x, half, delta0)
            agree = same[store.action[valid_rows]]
            good, bad = valid_rows[agree], valid_rows[~agree]
            if good.size:
                competent = True
                store.confidence[good] = conf_rule.update(store.confidence[good], 1.0, alpha)
                store.confirm(good, x, dmin, dmax)
            if bad.size:
                store.confidence[bad] = conf_rule.update(store.confidence[bad], 0.0, alpha)
                helpless = store.exclude(bad, x, dmin, dmax)
                touched.append(bad)
        w = self.winner
        winner_validable = w >= 0 and not self.valid.any()
        if winner_validable and feedback is Feedback.NO_GOOD:
            store.confidence[w] = conf_rule.update(store.confidence[w], 0.0, alpha)
            touched.append(np.array([w]))
        if feedback is Feedback.GOOD and w >= 0:
            store.selections[w] += 1
        if not competent:
            others = self.rows[~self.valid]
            grow = others[same[store.action[others]]] if others.size else others
            if grow.size:
                k = w if (winner_validable and feedback is Feedback.GOOD) else lr.closest(grow, x, *self.present)
                store.include(k, x, dmin, dmax)
                if k == w:
                    store.confidence[k] = conf_rule.update(store.confidence[k], 1.0, alpha)
            elif not self._extend_previous(tutor_action, dmin, dmax):
                self._create(tutor_action, half, delta0)
        self._settle(touched, helpless)

    def adapt_without_tutor(self) -> None:
        """``learn_in_autonomy``: the selected validable agent grows; outvoted valid agents exclude."""
        store, x, w = self.store, self.x, self.winner
        _, _, dmin, dmax = self._bounds()
        valid_rows = self.rows[self.valid]
        if not self.valid.any():
            store.include(w, x, dmin, dmax)
            return
        losers = valid_rows[(store.action[valid_rows] != store.action[w])]
        helpless = store.exclude(losers, x, dmin, dmax)
        self._settle([losers], helpless)

    def _extend_previous(self, action: Hashable, dmin: np.ndarray, dmax: np.ndarray) -> bool:
        """Incompetence along a demonstrated trajectory: the previous step's agent grows to include it.

        The paper has the previously selected Context agent create the new one. When that agent has the
        tutor's action and ranges on exactly the signals present, the tutor is continuing what it just
        showed there, and the agent's ranges grow along the trajectory (its trackers accelerating on
        repeated growth) instead of leaving a new agent at every step. The tutor's changes of action cut
        the ranges back (NCS b), so the ranges come from what the tutor distinguishes: on the Mountain
        Car a handful of agents whose velocity ranges are cut at the velocity's sign changes, against
        one new agent per step without it. ``extend_previous=False`` always creates.
        """
        lr, store = self.learner, self.store
        if not lr.extend_previous or lr.previous_id is None:
            return False
        row = np.flatnonzero(store.ids[: store.n] == lr.previous_id)
        if row.size == 0:
            return False
        r = int(row[0])
        if not lr._actions.same(lr._actions.values[store.action[r]], action):
            return False
        ranged = np.isfinite(store.lo[r]) & np.isfinite(store.hi[r])
        if not np.array_equal(ranged, np.isfinite(self.x)):
            return False
        store.include(r, self.x, dmin, dmax)
        self.extended_id = int(store.ids[r])
        return True

    def acting_id(self, applied: Hashable | None) -> int | None:
        """The agent whose action was applied this step (created, extended or selected), if any."""
        if self.created_id is not None:
            return self.created_id
        if self.extended_id is not None:
            return self.extended_id
        if self.selected_id is None or applied is None:
            return None
        store = self.learner._store
        row = np.flatnonzero(store.ids[: store.n] == self.selected_id)
        if row.size == 0 or not self.learner._actions.same(self.learner._actions.values[store.action[row[0]]], applied):
            return None
        return self.selected_id

    def _create(self, action: Hashable, half: np.ndarray, delta0: np.ndarray) -> None:
        lr = self.learner
        agent_id = lr.new_id()
        lr._store.create(self.x, half, delta0, lr._actions.index(action), agent_id, lr.steps,
                         float(lr._rng.random()), lr.initial_confidence)
        lr.created_count += 1
        self.created_id = agent_id

    def _settle(self, touched: list[np.ndarray], helpless: np.ndarray) -> None:
        """Agents whose confidence fell below the threshold, or whose ranges crossed, destroy themselves."""
        if not touched:
            return
        store = self.store
        rows = np.unique(np.concatenate(touched))
        dead = rows[conf_rule.is_dead(store.confidence[rows], self.learner.death_threshold) | store.inverted(rows)]
        dead = np.union1d(dead, helpless).astype(np.intp)
        if dead.size:
            self.destroyed_ids = tuple(store.ids[dead].tolist())
            store.remove(dead)
            self.learner.destroyed_count += dead.size
