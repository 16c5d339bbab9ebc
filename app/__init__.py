"""The ALEX teaching server: worlds and their learners behind a REST API, a WebSocket and a viser UI.

The learner (:mod:`alex`) and the simulations (:mod:`sim`) know nothing of this package. Its packages,
from the bottom up (each imports only those below it):

- :mod:`app.worlds`: what a world is: a simulation and its learners stepped as one (the base every kind
  declares itself on), the typed record of a step, the one interface to learners in this process or on
  devices, and what a world may hold;
- :mod:`app.kinds`: every kind of world, one module each (found by name);
- :mod:`app.store`: persistence (SQLite): the worlds, their records and their learners' snapshots;
- :mod:`app.ownership`: each world's one owner and its parts (commands, tutoring, the clock, what waits
  to be saved, live connections, history), and the registry of a server's worlds;
- :mod:`app.api`: the REST and WebSocket API: routes, schemas, security, and how uvicorn serves it;
- :mod:`app.ui`: the viser teaching UI;
- :mod:`app.main`: the application and the ``alex-server`` command.
"""
