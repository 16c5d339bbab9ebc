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


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def rover_trajectory_figure(xs: Sequence[float], ys: Sequence[float], created: Sequence[tuple[float, float, str]],
                            path: str, *, size: float = 2.0, blue: tuple[float, float, float, float] = (0, 1.5, 0.5, 2)
                            ) -> None:
    """Figure 8: the demonstration's trajectory, with a mark where each learner created a Context agent."""
    plt = _pyplot()
    from matplotlib.patches import Rectangle

    fig, ax = plt.subplots(figsize=(6, 6))
    x0, y0, x1, y1 = blue
    ax.add_patch(Rectangle((x0, y0), x1 - x0, y1 - y0, color="#1f77b4", alpha=0.3, label="blue area"))
    ax.plot(xs, ys, color="black", linewidth=0.6, label="rover")
    for wheel, marker, colour in (("left", "o", "#d62728"), ("right", "x", "#2ca02c")):
        pts = [(x, y) for x, y, w in created if w == wheel]
        if pts:
            ax.scatter(*zip(*pts), marker=marker, s=14, color=colour, label=f"agent created ({wheel})")
    ax.set_xlim(0, size)
    ax.set_ylim(0, size)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title(f"Figure 8: the demonstration, {len(created)} Context agents created")
    ax.legend(loc="lower right", fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def boxes_figure(tutor_boxes: int, alex_boxes: Sequence[int], path: str, *, corrections: int | None = None,
                 tutor_windows: Sequence[int] | None = None) -> None:
    """Figure 9: boxes collected per 5-minute window of autonomy, with the tutor's demonstration."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(6, 4))
    windows = list(range(1, len(alex_boxes) + 1))
    if tutor_windows is not None:
        ax.bar([w - 0.2 for w in windows], alex_boxes, width=0.4, color="#2ca02c", alpha=0.7, label="ALEX (autonomy)")
        ax.bar([w + 0.2 for w in windows], tutor_windows, width=0.4, color="#7f7f7f", alpha=0.7,
               label="the tutor itself, same windows")
    else:
        ax.bar(windows, alex_boxes, color="#2ca02c", alpha=0.7, label="ALEX (autonomy)")
    ax.axhline(tutor_boxes, color="black", linestyle="--", label=f"tutor's demonstration ({tutor_boxes})")
    ax.axhline(0.8 * tutor_boxes, color="grey", linestyle=":", label="80% of the tutor")
    ax.set_xticks(windows)
    ax.set_xlabel("5-minute window of complete autonomy")
    ax.set_ylabel("boxes collected")
    extra = f" after {corrections} corrections" if corrections is not None else ""
    ax.set_title(f"Figure 9: boxes per window{extra}")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def agent_ranges_figure(at_birth: dict, at_end: dict, path: str, *, title: str = "",
                        domains: dict[str, tuple[float, float]] | None = None,
                        values: dict[str, float] | None = None) -> None:
    """Figure 10: one agent's validity (filled) and validable (striped) ranges at birth and later.

    ``at_birth`` and ``at_end`` map signal names to :class:`alex.ValidityRange`; ``values`` marks the
    situation at the agent's birth (white boxes in the paper).
    """
    plt = _pyplot()
    from matplotlib.patches import Rectangle

    signals = sorted(set(at_birth) | set(at_end))
    fig, axes = plt.subplots(len(signals), 1, figsize=(7, 1.1 * len(signals) + 1), squeeze=False)
    for ax, s in zip(axes[:, 0], signals):
        for row, ranges in enumerate((at_end, at_birth)):
            r = ranges.get(s)
            if r is None:
                continue
            ax.add_patch(Rectangle((r.validable_lo, row + 0.15), r.validable_hi - r.validable_lo, 0.7,
                                   facecolor="none", edgecolor="#1f77b4", hatch="///", linewidth=0.5))
            ax.add_patch(Rectangle((r.lo, row + 0.15), r.hi - r.lo, 0.7, color="#1f77b4", alpha=0.8))
        if values and s in values:
            ax.plot([values[s]], [1.5], marker="s", color="white", markeredgecolor="black")
        lo, hi = (domains or {}).get(s, (min(r.validable_lo for r in (at_birth.get(s), at_end.get(s)) if r),
                                         max(r.validable_hi for r in (at_birth.get(s), at_end.get(s)) if r)))
        pad = 0.05 * (hi - lo or 1.0)
        ax.set_xlim(lo - pad, hi + pad)
        ax.set_ylim(0, 2)
        ax.set_yticks([0.5, 1.5], ["end", "birth"])
        ax.set_ylabel(s, rotation=0, ha="right", va="center")
    fig.suptitle(title or "Figure 10: a Context agent's ranges (filled: valid, striped: validable)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
