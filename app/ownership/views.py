"""Which world each view of the teaching UI shows, told to the pages embedded in it as it changes.

A tab of the viser UI embeds the drive page in a frame. When the tab's person chooses another world,
the frame must follow at once; a new frame (a new page: its script, the kinds, the worlds, a new
connection) took seconds in a browser without a GPU, during which the keys still drove the world the
frame was made for. So the frame is made once per tab, with the tab's *view* (a random name, told to
nobody else), and listens on ``WS /api/views/{view}/live``: the tab's choice is pushed to it, and the
page moves its own connection to the new world (:mod:`app.api.routes.views`).

Written from the UI's threads, read by the API's event loop: each listener is a mailbox of one
(:class:`app.ownership.mailboxes.Newest`) holding only the latest choice.
"""

from __future__ import annotations

import asyncio
import secrets
import threading

from .mailboxes import Newest


class Listener(Newest):
    """One page listening to a view: the world chosen last (``None``: none, or the view closed)."""


class Views:
    """The views and their worlds (``None``: the view shows no world), and who listens to each."""

    #: Pages one view may have listening at once (one frame per tab; a few reloads overlapping).
    LISTENERS = 8

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._worlds: dict[str, str | None] = {}
        self._listeners: dict[str, list[Listener]] = {}

    def open(self) -> str:
        """A new view, showing no world yet; its name is unguessable (a page must be told it)."""
        view = secrets.token_urlsafe(12)
        with self._lock:
            self._worlds[view] = None
            self._listeners[view] = []
        return view

    def close(self, view: str) -> None:
        """The view is gone (its tab closed): its pages are told ``None`` and no more."""
        with self._lock:
            self._worlds.pop(view, None)
            listeners = self._listeners.pop(view, [])
        for listener in listeners:
            listener.offer(None)

    def show(self, view: str, world_id: str | None) -> None:
        """The view shows ``world_id`` now: every page listening to it is told (unless it already was)."""
        with self._lock:
            if view not in self._worlds or self._worlds[view] == world_id:
                return
            self._worlds[view] = world_id
            listeners = list(self._listeners[view])
        for listener in listeners:
            listener.offer(world_id)

    def is_open(self, view: str) -> bool:
        with self._lock:
            return view in self._worlds

    def world(self, view: str) -> str | None:
        """The world the view shows; :class:`KeyError` for a view that is not open."""
        with self._lock:
            return self._worlds[view]

    def listen(self, view: str, loop: asyncio.AbstractEventLoop) -> Listener:
        """A listener with the view's world now in it. :class:`KeyError`: no such view;
        :class:`OverflowError`: the view has :data:`LISTENERS` pages already."""
        with self._lock:
            if view not in self._worlds:
                raise KeyError(view)
            if len(self._listeners[view]) >= self.LISTENERS:
                raise OverflowError(view)
            listener = Listener(loop)
            self._listeners[view].append(listener)
            listener.offer(self._worlds[view])
        return listener

    def unlisten(self, view: str, listener: Listener) -> None:
        with self._lock:
            if listener in self._listeners.get(view, []):
                self._listeners[view].remove(listener)
