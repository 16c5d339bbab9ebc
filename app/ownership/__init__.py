"""The worlds' ownership: each world has one owner, and every input goes through it.

- :mod:`app.ownership.owner`: :class:`WorldOwner`, the world's commands under its lock;
- :mod:`app.ownership.tutoring`: the live tutor (who holds the controls, what they hold);
- :mod:`app.ownership.clock`: the real-time clock that steps the worlds;
- :mod:`app.ownership.batching`: what waits to be saved, batched for the store's flusher;
- :mod:`app.ownership.mailboxes`: the live connections' latest-state mailboxes;
- :mod:`app.ownership.history`: minute by minute, what was taught and done (the UI's charts);
- :mod:`app.ownership.registry`: every world of a server, created, restored and deleted.
"""
