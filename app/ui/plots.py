"""The UI's plots, as Plotly figures (viser's ``add_plotly`` draws them, with axes, legends and hover).

- :func:`policy_map`: paper Figures 4 and 6, one panel per learner: each Context agent of the two chosen
  signals as its validity rectangle, coloured by its action. The colours are fixed per action value,
  in every world: a diverging scale over an amount's range (a wheel's -100 red, 0 white, +100 blue), a
  fixed swatch per action of a choice (named by the control's labels). The situation now and the recent
  trajectory on top; hovering an agent gives its id, action, confidence and ranges.
- :func:`ranges_chart`: paper Figure 10 for one agent: per signal, the validable range (hatched), the
  validity range (filled) and the value now, on the signal's own axis and units.
- :func:`teaching_chart`: minute by minute (:mod:`app.ownership.history`), what the kind tallies (boxes) per
  minute by ALEX and in demonstration (the paper's Figure 9), demonstrations and corrections per
  minute, and each learner's agents.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import plotly.graph_objects as go
from plotly.colors import sample_colorscale
from plotly.subplots import make_subplots

from ..worlds.world import Amount, Choice, Control

DIVERGING = "RdBu"
#: A choice's actions, in their order (the car: left, neutral, right).
SWATCHES = ("#d62728", "#7f7f7f", "#1f77b4", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b", "#e377c2")
#: The charts' series, one colour each in this order (Plotly's default qualitative colours, then more).
SERIES = ("#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2", "#7f7f7f", "#bcbd22",
          "#17becf", "#393b79", "#ad494a")
FONT = {"size": 13}
MARGIN = {"l": 60, "r": 20, "t": 40, "b": 50}


def action_colour(control: Control, action: Any) -> str:
    """The colour of an action, the same wherever it is drawn."""
    if isinstance(control, Amount):
        t = (float(action) - control.low) / ((control.high - control.low) or 1.0)
        return sample_colorscale(DIVERGING, [min(1.0, max(0.0, t))])[0]
    actions = list(control.actions)
    return SWATCHES[actions.index(action) % len(SWATCHES)] if action in actions else "#000000"


def axis_title(signal: str, units: dict[str, str]) -> str:
    return f"{signal} ({units[signal]})" if units.get(signal) else signal


def policy_map(panels: Sequence[dict[str, Any]], controls: dict[str, Control], x: str, y: str,
               units: dict[str, str], trajectory: Sequence[tuple[float, float]] = (), world: str = "") -> go.Figure:
    """``panels``: per learner ``{"learner", "agents", "lit" (ids valid or validable now), "domains", "now"}``
    (agents with ``id, action, confidence, ranges``); ``world`` is named in the title."""
    fig = make_subplots(rows=1, cols=max(1, len(panels)), subplot_titles=[p["learner"] for p in panels],
                        horizontal_spacing=0.12)
    shown_legend: set[Any] = set()
    for col, p in enumerate(panels, start=1):
        control = controls[p["learner"]]
        dx, dy = p["domains"].get(x, (0.0, 1.0)), p["domains"].get(y, (0.0, 1.0))
        cx, cy, text, colours = [], [], [], []
        for a in p["agents"]:
            rx, ry = a.ranges.get(x), a.ranges.get(y)
            if rx is None or ry is None:
                continue
            colour = action_colour(control, a.action)
            lit = a.id in p["lit"]
            outline = {"width": 2, "color": "#111"} if lit else {"width": 0.5, "color": colour}
            fig.add_shape(type="rect", x0=rx.lo, x1=rx.hi, y0=ry.lo, y1=ry.hi, fillcolor=colour,
                          opacity=0.85 if lit else 0.45, line=outline, row=1, col=col)
            cx.append((rx.lo + rx.hi) / 2)
            cy.append((ry.lo + ry.hi) / 2)
            colours.append(colour)
            text.append(f"agent {a.id}: action {a.action}, confidence {a.confidence:.2f}<br>"
                        f"{x} [{rx.lo:.3g}, {rx.hi:.3g}]<br>{y} [{ry.lo:.3g}, {ry.hi:.3g}]"
                        + ("<br><b>valid or validable now</b>" if lit else ""))
        fig.add_trace(go.Scatter(x=cx, y=cy, mode="markers", marker={"size": 4, "color": colours, "opacity": 0.6},
                                 hovertext=text, hoverinfo="text", showlegend=False), row=1, col=col)
        if trajectory:
            tx, ty = zip(*trajectory)
            fig.add_trace(go.Scatter(x=list(tx), y=list(ty), mode="lines", line={"color": "#222", "width": 1.5},
                                     name="recent situations", showlegend=col == 1, hoverinfo="skip"), row=1, col=col)
        if p["now"] is not None:
            fig.add_trace(go.Scatter(x=[p["now"][0]], y=[p["now"][1]], mode="markers",
                                     marker={"symbol": "x", "size": 12, "color": "#000"}, name="now",
                                     showlegend=col == 1), row=1, col=col)
        if isinstance(control, Choice):  # a swatch per action, named by the control's labels
            for action, label in zip(control.actions, control.labels):
                if action in shown_legend:
                    continue
                shown_legend.add(action)
                fig.add_trace(go.Scatter(x=[None], y=[None], mode="markers", name=f"{label} ({action})",
                                         marker={"symbol": "square", "size": 14, "color": action_colour(control, action)}),
                              row=1, col=col)
        elif col == 1:  # the diverging scale, as a colour bar with the amount's values
            fig.add_trace(go.Scatter(x=[None], y=[None], mode="markers", showlegend=False, marker={
                "colorscale": DIVERGING, "cmin": control.low, "cmax": control.high, "color": [control.rest],
                "showscale": True, "colorbar": {"title": {"text": control.unit or "action"}, "thickness": 14,
                                                "x": 1.02, "len": 0.9}}), row=1, col=col)
        fig.update_xaxes(title_text=axis_title(x, units), range=list(dx), row=1, col=col)
        fig.update_yaxes(title_text=axis_title(y, units), range=list(dy), row=1, col=col)
    title = f"Policy map{f' of {world}' if world else ''}: agents on {x} x {y}"
    fig.update_layout(height=380, margin=MARGIN, font=FONT, legend={"orientation": "h", "y": -0.25},
                      plot_bgcolor="#fafafa", title={"text": title, "x": 0.02})
    return fig


def ranges_chart(agent: Any, observations: dict[str, float], domains: dict[str, tuple[float, float]],
                 units: dict[str, str]) -> go.Figure:
    """Figure 10 for one agent: a row per signal, each on its own axis."""
    signals = sorted(agent.ranges)
    fig = make_subplots(rows=max(1, len(signals)), cols=1, vertical_spacing=0.5 / max(1, len(signals)),
                        subplot_titles=[axis_title(s, units) for s in signals])
    for row, s in enumerate(signals, start=1):
        r = agent.ranges[s]
        first = row == 1
        fig.add_trace(go.Bar(x=[r.validable_hi - r.validable_lo], base=[r.validable_lo], y=[""], orientation="h",
                             marker={"color": "#c6dbef", "pattern": {"shape": "/", "fgcolor": "#3182bd"}},
                             name="validable", legendgroup="validable", showlegend=first,
                             hovertemplate=f"validable [{r.validable_lo:.4g}, {r.validable_hi:.4g}]<extra></extra>"),
                      row=row, col=1)
        fig.add_trace(go.Bar(x=[r.hi - r.lo], base=[r.lo], y=[""], orientation="h", marker={"color": "#08519c"},
                             name="valid", legendgroup="valid", showlegend=first, width=0.5,
                             hovertemplate=f"valid [{r.lo:.4g}, {r.hi:.4g}]<extra></extra>"), row=row, col=1)
        if s in observations:
            v = observations[s]
            fig.add_trace(go.Scatter(x=[v], y=[""], mode="markers", name="value now", legendgroup="now",
                                     showlegend=first, marker={"symbol": "diamond", "size": 14, "color": "#ff7f0e",
                                                               "line": {"color": "#000", "width": 1}},
                                     hovertemplate=f"now {v:.4g}<extra></extra>"), row=row, col=1)
        lo, hi = domains.get(s, (r.validable_lo, r.validable_hi))
        pad = 0.05 * ((hi - lo) or 1.0)
        fig.update_xaxes(range=[lo - pad, hi + pad], row=row, col=1)
    fig.update_layout(barmode="overlay", height=110 * max(1, len(signals)) + 90, margin=MARGIN, font=FONT,
                      legend={"orientation": "h", "y": 1.0 + 0.35 / max(1, len(signals)), "x": 0},
                      title={"text": f"agent {agent.id}: action {agent.action}, confidence {agent.confidence:.2f}",
                             "x": 0.02, "y": 0.99})
    return fig


def _chart_title(world: str) -> str:
    return f"Teaching{f' {world}' if world else ''}, minute by minute"


def _series(rows: Sequence[dict[str, Any]], learners: Sequence[str], tallies: Sequence[str],
            episodes: Sequence[dict[str, Any]] = ()) -> list[tuple[str, int, list[Any], list[Any]]]:
    """The charts' series in their order: (name, row of the plot, minutes or episodes, values)."""
    minutes = [r["minute"] + 1 for r in rows]
    numbers = [e["episode"] for e in episodes]
    # Per episode: what the kind tallies (a reset starts the boxes at 0 again: here each episode keeps its
    # own), or, for a kind that tallies nothing, how long the episode took.
    series = [(f"{k} in the episode", 1, numbers, [e["tally"].get(k, 0) for e in episodes]) for k in tallies] \
        or [("decisions in the episode", 1, numbers, [e["steps"] for e in episodes])]
    for k in tallies:
        for mode, name in (("autonomy", f"{k}: ALEX alone"), ("demonstration", f"{k}: demonstration")):
            # A minute with no decision in the mode has no rate in it (a gap, not a zero).
            ys = [r["gained"].get(k, {}).get(mode, 0) if r["decisions"].get(mode) else None for r in rows]
            series.append((name, 2, minutes, ys))
    series.append(("demonstrated", 3, minutes, [r["demonstrated"] for r in rows]))
    series.append(("corrections", 3, minutes, [r["corrected"] for r in rows]))
    series += [(f"agents: {name}", 4, minutes, [r["agents"].get(name) for r in rows]) for name in learners]
    return series


def _tallies(rows: Sequence[dict[str, Any]], episodes: Sequence[dict[str, Any]]) -> list[str]:
    return sorted({k for r in rows for k in r["gained"]} | {k for e in episodes for k in e["tally"]})


def teaching_chart(rows: Sequence[dict[str, Any]], learners: Sequence[str], world: str = "",
                   episodes: Sequence[dict[str, Any]] = ()) -> go.Figure:
    """Episode by episode, what the kind tallies (:meth:`app.ownership.owner.WorldOwner.episodes`); then minute
    by minute: the tally per mode, demonstrations and corrections, agents per learner (of ``world``, named
    in the title: a glance tells which world the charts are of).

    Every series has a colour of its own (:data:`SERIES`, given in order: no two lines look alike),
    every plot its axis titles, and before the first minute the plots say so instead of showing empty
    frames."""
    tallies = _tallies(rows, episodes)
    series = _series(rows, learners, tallies, episodes)
    colours = iter(SERIES * (1 + len(series) // len(SERIES)))
    per_episode = f"{', '.join(tallies)} per episode" if tallies else "decisions per episode"
    fig = make_subplots(rows=4, cols=1, vertical_spacing=0.08, row_heights=[0.7, 1, 1, 1],
                        subplot_titles=[per_episode, f"{', '.join(tallies) or 'tally'} per minute",
                                        "tutor's actions per minute", "Context agents"])
    for name, row, xs, ys in series:
        colour = next(colours)
        if row in (1, 3):
            fig.add_trace(go.Bar(x=xs, y=ys, name=name, marker={"color": colour}), row=row, col=1)
        else:
            fig.add_trace(go.Scatter(x=xs, y=ys, mode="lines+markers", name=name, line={"color": colour}),
                          row=row, col=1)
    fig.update_xaxes(title_text="episode", row=1, col=1, dtick=1)
    for row in (2, 3):  # the minutes' plots share their axis (zoom one, the others follow)
        fig.update_xaxes(matches="x2", showticklabels=False, row=row, col=1)
    fig.update_xaxes(matches="x2", title_text="minute of the world's time", row=4, col=1)
    for row, title in enumerate((", ".join(tallies) or "decisions", f"{', '.join(tallies) or 'tally'} per minute",
                                 "actions", "agents"), start=1):
        fig.update_yaxes(title_text=title, row=row, col=1, rangemode="tozero")
    if not rows and not episodes:
        fig.add_annotation(text="no data yet: the charts begin with the world's first minute", showarrow=False,
                           xref="paper", yref="paper", x=0.5, y=0.5, font={"size": 15, "color": "#555"})
    fig.update_layout(height=700, margin=MARGIN, font=FONT, barmode="group", legend={"orientation": "h", "y": -0.12},
                      title={"text": _chart_title(world), "x": 0.02})
    return fig


class TeachingChart:
    """:func:`teaching_chart` for one tab, its figures kept: a new minute, or a world of the same learners
    and tallies, only gives the kept figure its new numbers and title. Making a figure of its four plots
    takes Plotly about 80 ms of Python (under the interpreter's lock the worlds step with); new numbers,
    about 5."""

    def __init__(self) -> None:
        self._figures: dict[tuple[Any, ...], go.Figure] = {}

    def figure(self, rows: Sequence[dict[str, Any]], learners: Sequence[str], world: str = "",
               episodes: Sequence[dict[str, Any]] = ()) -> go.Figure:
        tallies = _tallies(rows, episodes)
        key = (tuple(learners), tuple(tallies), bool(rows or episodes))
        fig = self._figures.get(key)
        if fig is None:
            fig = self._figures[key] = teaching_chart(rows, learners, world, episodes)
            return fig
        with fig.batch_update():
            for trace, (_, _, xs, ys) in zip(fig.data, _series(rows, learners, tallies, episodes), strict=True):
                trace.x, trace.y = xs, ys
            fig.layout.title.text = _chart_title(world)
        return fig
