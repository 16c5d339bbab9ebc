"""The UI's charts say what they show: a colour per series, every axis titled, "no data yet" before any."""

from __future__ import annotations

from app.ui.plots import TeachingChart, teaching_chart


def minute(m: int) -> dict:
    return {"minute": m, "gained": {"boxes": {"autonomy": 2, "demonstration": 1}},
            "decisions": {"autonomy": 100, "demonstration": 140}, "demonstrated": 140, "corrected": 6,
            "agents": {"left": 30 + m, "right": 25 + m}}


def episode(n: int, boxes: int) -> dict:
    return {"episode": n, "steps": 240, "tally": {"boxes": boxes}}


def colour(trace) -> str:
    return trace.line.color if trace.type == "scatter" else trace.marker.color


def test_every_series_has_a_colour_of_its_own_and_every_axis_a_title():
    fig = teaching_chart([minute(0), minute(1)], ["left", "right"], episodes=[episode(0, 3), episode(1, 1)])
    colours = [colour(t) for t in fig.data]
    assert len(fig.data) == 7 and len(set(colours)) == len(colours), colours  # (the agents of a wheel and ALEX's
    # tally were the same blue)
    titles = [fig.layout[f"yaxis{'' if i == 1 else i}"].title.text for i in (1, 2, 3, 4)]
    assert titles == ["boxes", "boxes per minute", "actions", "agents"]
    assert fig.layout.xaxis.title.text == "episode" and fig.layout.xaxis4.title.text == "minute of the world's time"
    assert not fig.layout.annotations or all("no data" not in a.text for a in fig.layout.annotations)


def test_before_the_first_minute_the_charts_say_no_data_yet():
    fig = teaching_chart([], ["motor"])
    assert any("no data yet" in a.text for a in fig.layout.annotations)


def test_a_kept_chart_takes_new_numbers_and_its_world_and_is_the_chart_made_afresh():
    charts = TeachingChart()
    first = charts.figure([minute(0)], ["left", "right"], "arena-2")
    again = charts.figure([minute(0), minute(1)], ["left", "right"], "arena-5")
    assert again is first  # kept: the same figure, given its new numbers
    fresh = teaching_chart([minute(0), minute(1)], ["left", "right"], "arena-5")
    assert again.to_plotly_json() == fresh.to_plotly_json()
    assert fresh.layout.title.text == "Teaching arena-5, minute by minute"
    other = charts.figure([], ["motor"], "car-1")  # other learners: a figure of their own
    assert other is not first and any("no data yet" in a.text for a in other.layout.annotations)


def test_each_episode_keeps_its_own_tally_though_a_reset_starts_it_again():
    """A reset zeroes the world's boxes; the charts keep what each episode collected."""
    fig = teaching_chart([minute(0)], ["left", "right"], "arena-2", [episode(0, 3), episode(1, 0), episode(2, 5)])
    bars = next(t for t in fig.data if t.name == "boxes in the episode")
    assert list(bars.x) == [0, 1, 2] and list(bars.y) == [3, 0, 5]
    car = teaching_chart([], ["motor"], "car", [{"episode": 0, "steps": 130, "tally": {}}])  # no tally: its length
    assert list(next(t for t in car.data if t.name == "decisions in the episode").y) == [130]
