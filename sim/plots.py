"""Figures of the paper, drawn with matplotlib (imported only when a figure is asked for)."""

from __future__ import annotations

from collections.abc import Callable, Hashable, Sequence

from alex import Alex

ACTION_COLOURS = {-1: "#d62728", 0: "#7f7f7f", 1: "#1f77b4"}


def _colour(action: Hashable) -> str:
    return ACTION_COLOURS.get(action, "#2ca02c")  # type: ignore[arg-type]


def policy_figure(
    learner: Alex,
    tutor: Callable[[dict[str, float]], int],
    path: str,
    *,
    x: str = "position",
    y: str = "velocity",
    x_range: tuple[float, float] = (-1.2, 0.6),
    y_range: tuple[float, float] = (-0.07, 0.07),
    trajectory: tuple[Sequence[float], Sequence[float]] | None = None,
) -> None:
    """The paper's Figures 4 and 6 side by side: the tutor's policy, and the agents learnt.

    Left: the tutor's action over the whole state space (filled: 1, striped: -1). Right: each Context
    agent's validity range in (``x``, ``y``) as a rectangle coloured by its action, with the
    demonstration's trajectory on top.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np
    from matplotlib.patches import Patch, Rectangle

    fig, (left, right) = plt.subplots(1, 2, figsize=(12, 4.8), sharey=True)
    xs = np.linspace(*x_range, 200)
    ys = np.linspace(*y_range, 200)
    grid = np.array([[tutor({x: a, y: b}) for a in xs] for b in ys])
    left.contourf(xs, ys, grid, levels=[-1.5, 0, 1.5], colors=["white", ACTION_COLOURS[1]], alpha=0.6)
    left.contourf(xs, ys, grid, levels=[-1.5, 0], colors="none", hatches=["///"])
    left.set_title("Figure 4: the virtual tutor's policy (filled: 1, striped: -1)")
    for agent in learner.agents:
        if x in agent.ranges and y in agent.ranges:
            rx, ry = agent.ranges[x], agent.ranges[y]
            right.add_patch(Rectangle((rx.lo, ry.lo), rx.width, ry.width, facecolor=_colour(agent.action),
                                      edgecolor="black", linewidth=0.3, alpha=0.5))
    if trajectory is not None:
        right.plot(*trajectory, color="black", linewidth=0.8, label="demonstration")
    right.set_title(f"Figure 6: the learnt policy ({len(learner.agents)} Context agents)")
    right.legend(handles=[Patch(color=_colour(a), alpha=0.5, label=f"action {a}") for a in (-1, 1)]
                 + ([plt.Line2D([], [], color="black", label="demonstration")] if trajectory else []),
                 loc="lower right")
    for ax in (left, right):
        ax.set_xlim(*x_range)
        ax.set_ylim(*y_range)
        ax.set_xlabel(x)
    left.set_ylabel(y)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
