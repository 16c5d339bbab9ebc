"""``python -m app.kinds``: every kind of world the server runs, as a Markdown table (the README's copy is
this output; ``tests/app/test_kinds.py`` checks that it is current)."""

from __future__ import annotations

from . import WORLDS
from ..worlds import Amount, Choice


def _control(name: str, control: Choice | Amount) -> str:
    if isinstance(control, Choice):
        rest = "no rest" if control.rest is None else f"rest {control.rest}"
        return f"`{name}` {', '.join(str(a) for a in control.actions)} ({rest})"
    return f"`{name}` in [{control.low:g}, {control.high:g}]{' ' + control.unit if control.unit else ''}"


def table() -> str:
    """The kinds, one row each, from their declarations."""
    rows = ["| kind | what | learners (actions) | signals | decisions per second | state adds |",
            "| --- | --- | --- | --- | --- | --- |"]
    for kind, cls in WORLDS.items():
        rows.append(f"| `{kind}` | {cls.title} | {'; '.join(_control(n, c) for n, c in cls.controls.items())} | "
                    f"{', '.join(f'`{s}`' for s in cls.signals)} | {cls.rate:g} | "
                    f"{', '.join(f'`{f}`' for f in cls.fields)} |")
    return "\n".join(rows)


if __name__ == "__main__":
    print(table())
