"""The viser teaching UI: a panel and a scene per browser tab, only through the worlds' owners.

- :mod:`app.ui.server`: :class:`TeachingUI`, the viser server and its tabs;
- :mod:`app.ui.tab`: one tab's panel and scene;
- :mod:`app.ui.scene`: a kind's shapes drawn in viser's scene;
- :mod:`app.ui.agents`: the agents' inspector and the policy map;
- :mod:`app.ui.plots`: the Plotly figures (policy map, ranges, teaching charts);
- :mod:`app.ui.guard`: who may open the UI's WebSocket.
"""

from .server import TeachingUI

__all__ = ["TeachingUI"]
