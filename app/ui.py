"""The viser UI. For now it lists the server's worlds; the teaching panel is the next step.

viser calls its callbacks from its own threads: the UI reads worlds only through their owners.
"""

from __future__ import annotations

import viser

from .registry import Registry


class TeachingUI:
    """A viser server showing the worlds' names (kept up to date as worlds come and go)."""

    def __init__(self, registry: Registry, host: str, port: int) -> None:
        self.registry = registry
        self.server = viser.ViserServer(host=host, port=port, label="ALEX", verbose=False)
        self.worlds = self.server.gui.add_markdown(self._worlds_text())
        registry.on_change(self.refresh)

    def _worlds_text(self) -> str:
        rows = [f"- **{w['id']}** ({w['kind'].replace('_', ' ')}{', real time' if w['realtime'] else ''})"
                for w in self.registry.summary()]
        return "### Worlds\n" + ("\n".join(rows) if rows else "_none yet_")

    def refresh(self) -> None:
        self.worlds.content = self._worlds_text()

    def stop(self) -> None:
        self.server.stop()
