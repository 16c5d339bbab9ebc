"""The FastAPI application and the ``alex-server`` command.

``create_app()`` builds the application and starts nothing; its lifespan opens the database, brings
back every saved world (or, on a fresh database, creates the real-time worlds of :data:`DEFAULT_KINDS`),
starts the clock that steps the real-time worlds (:mod:`app.ownership.clock`), the store's flusher and the viser UI,
and stops them all on shutdown.
"""

from __future__ import annotations

import argparse
import contextlib
import os
import sys
import threading
from collections.abc import AsyncIterator
from dataclasses import dataclass, field

from fastapi import FastAPI, Request, Response
from fastapi.exception_handlers import http_exception_handler
from fastapi.exceptions import RequestValidationError
from fastapi.middleware.cors import CORSMiddleware
from fastapi.responses import HTMLResponse, JSONResponse
from fastapi.staticfiles import StaticFiles
from fastapi_offline import FastAPIOffline
from starlette.exceptions import HTTPException as StarletteHTTPException

from devices.topics import Broker

from .api.routes import router
from .kinds import RATES
from .ownership.clock import Clock
from .ownership.owner import WorldOwner
from .ownership.registry import Registry
from .ownership.views import Views
from .api.serving import HEADER_TIMEOUT_S, Connections, connection_cap
from .api.security import (MAX_BODY_BYTES, BodyLimit, FiniteJSON, KnownHosts, LocalOnly, OriginGuard, TokenGate, hostname,
                       is_loopback, normal_origin, own_origins)
from .store import Store, StoreFailing

DEFAULT_DB = "alex.db"
#: Dataset exports a server writes at once (each reads a whole record; 40 at once held every thread).
EXPORTS_AT_ONCE = 1
#: The default bound on one world's record: a real-time car in autonomy for 14 hours, about 300 MB.
MAX_RECORDS = 1_000_000
#: The browser assets (the drive page), served at ``/static``.
STATIC = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "static")


def _number(variable: str, default: float) -> float:
    """A positive number from the environment (``default`` when unset); a bad one stops the server, naming it."""
    raw = os.environ.get(variable, "").strip()
    if not raw:
        return default
    try:
        value = float(raw)
    except ValueError:
        value = float("nan")
    if not value > 0 or value == float("inf"):
        raise SystemExit(f"{variable} must be a positive number, not {raw!r}")
    return value


def _listed(variable: str) -> tuple[str, ...]:
    """A comma-separated environment variable's items (empty ones left out)."""
    return tuple(v.strip() for v in os.environ.get(variable, "").split(",") if v.strip())


@dataclass
class Settings:
    """Everything a server is started with (the command line and the environment fill it)."""

    host: str = "127.0.0.1"
    port: int = 8000
    viser_port: int = 8080
    db: str = field(default_factory=lambda: os.environ.get("ALEX_DB", DEFAULT_DB))
    token: str | None = field(default_factory=lambda: os.environ.get("ALEX_TOKEN") or None)
    ui: bool = True
    default_worlds: bool = True
    max_worlds: int = 16
    max_body: int = MAX_BODY_BYTES
    rates: dict[str, float] = field(default_factory=lambda: dict(RATES))
    #: Web pages, beyond the server's own, whose requests and WebSockets are served (``ALEX_ORIGINS``,
    #: comma-separated, e.g. ``https://teach.example.org``); see :class:`app.api.security.OriginGuard`.
    origins: tuple[str, ...] = field(default_factory=lambda: _listed("ALEX_ORIGINS"))
    #: Beyond loopback, the names the server answers under besides its address (``ALEX_HOSTS``,
    #: comma-separated, e.g. ``rover.lab``): a request naming another ``Host`` is a 421 (DNS rebinding;
    #: :class:`app.api.security.KnownHosts`).
    hosts: tuple[str, ...] = field(default_factory=lambda: tuple(hostname(h) for h in _listed("ALEX_HOSTS")))
    #: An MQTT broker (``ALEX_BROKER``, ``mqtt://[user[:password]@]host[:port]``) for worlds created with
    #: ``devices: true``: their learners are ``alex-device`` processes on it (:mod:`app.worlds.device_team`).
    #: None (the default): every learner is in the server, and no broker is needed.
    broker: str | None = field(default_factory=lambda: os.environ.get("ALEX_BROKER") or None)
    #: Device worlds' devices are started by the user, not by the server.
    external_devices: bool = False
    #: Steps one world's record may hold (``ALEX_MAX_RECORDS``; a record is about 300 bytes in the database):
    #: past it, steps are refused (409) and a real-time world pauses, until episodes are discarded.
    max_records: int = field(default_factory=lambda: int(_number("ALEX_MAX_RECORDS", MAX_RECORDS)))
    #: Seconds a connection has to send a complete request head (``ALEX_HEADER_TIMEOUT``; :mod:`app.api.serving`).
    header_timeout: float = field(default_factory=lambda: _number("ALEX_HEADER_TIMEOUT", HEADER_TIMEOUT_S))
    #: Connections served at once (``ALEX_MAX_CONNECTIONS``); by default the descriptor limit less a quarter.
    max_connections: int = field(default_factory=lambda: int(_number("ALEX_MAX_CONNECTIONS", connection_cap())))

    def devices_folder(self) -> str | None:
        """Where the devices the server starts keep their snapshots: beside the database."""
        return None if self.db == ":memory:" else f"{self.db}-devices"

    def check(self) -> None:
        """Refuse to serve beyond this machine without an access token, or with a broker URL that is not one."""
        if self.broker is not None:
            try:
                Broker.parse(self.broker)
            except ValueError as e:
                raise SystemExit(f"--broker / ALEX_BROKER: {e}") from None
        if not is_loopback(self.host) and not self.token:
            raise SystemExit(f"refusing to listen on {self.host} without an access token: set ALEX_TOKEN "
                             "(clients then send 'Authorization: Bearer <token>')")


#: The worlds a new database starts with (real time, seed 0), in this order: ``mountain-car-1``,
#: ``arena-2``, ``pendulum-3``.
DEFAULT_KINDS = ("mountain_car", "arena", "pendulum")


def create_app(settings: Settings | None = None, clock: Clock | None = None) -> FastAPI:
    """The application (see the module docstring); nothing runs until its lifespan starts. ``clock``:
    what steps its real-time worlds (tests give a manual one and advance it: :mod:`app.ownership.clock`)."""
    settings = settings or Settings()
    settings.check()

    @contextlib.asynccontextmanager
    async def lifespan(app: FastAPI) -> AsyncIterator[None]:
        store = Store(settings.db)
        registry = Registry(store, max_worlds=settings.max_worlds, rates=settings.rates,
                            broker=Broker.parse(settings.broker) if settings.broker else None,
                            devices_folder=settings.devices_folder(), spawn_devices=not settings.external_devices,
                            max_records=settings.max_records, clock=clock)
        app.state.registry = registry
        if registry.restore(say=lambda line: print(line, file=sys.stderr, flush=True)) == 0 and settings.default_worlds:
            for kind in DEFAULT_KINDS:
                registry.create(kind, seed=0, realtime=True)
        store.start(registry.collect, registry.requeue, registry.save_learners)
        ui = None
        if settings.ui:
            from .ui.server import TeachingUI  # viser is imported only when the UI runs

            app.state.views = Views()
            ui = TeachingUI(registry, settings.host, settings.viser_port, api_port=settings.port, token=settings.token,
                            origins=settings.origins, views=app.state.views)
        stopped = threading.Lock()

        def stop() -> None:
            """Once, whoever comes first: the lifespan's end, or a second Ctrl-C (:func:`serving.run`)."""
            if not stopped.acquire(blocking=False):
                return
            if ui is not None:
                ui.stop()
            worlds = len(registry.owners())
            registry.stop()
            store.close()
            print(f"stopped: {worlds} worlds saved in {settings.db}", file=sys.stderr, flush=True)

        app.state.stop = stop
        try:
            yield
        finally:
            stop()

    # FastAPIOffline: FastAPI with /docs (Swagger UI) served from the package's own copy of its script,
    # not from a CDN: the API's page works on a machine with no internet. No /redoc: ReDoc's page still
    # fetches its logo from redoc.ly.
    app = FastAPIOffline(redoc_url=None, title="ALEX teaching server", version="0.1",
                  description="Worlds taught by demonstration: REST for scripted tutors, a WebSocket for live "
                              "state and input. The routes are the README's *The server*.", lifespan=lifespan)
    app.state.settings = settings
    #: Dataset exports under way (``POST /api/worlds/{id}/dataset``): one at a time, the others a 503.
    app.state.exports = threading.Semaphore(EXPORTS_AT_ONCE)
    app.add_middleware(FiniteJSON)
    app.add_middleware(BodyLimit, limit=settings.max_body)  # added after FiniteJSON: outside it, bounds what it reads
    app.add_middleware(TokenGate, token=settings.token)  # no body is read for someone without the token
    if settings.origins:  # outside the token: a browser's preflight carries none; its answers carry CORS headers
        app.add_middleware(CORSMiddleware, allow_origins=[normal_origin(o) for o in settings.origins],
                           allow_methods=["GET", "POST", "PUT", "DELETE"],
                           allow_headers=["authorization", "content-type"], max_age=600)
    app.add_middleware(OriginGuard, allowed=own_origins(settings.host, settings.port) | set(settings.origins))
    if is_loopback(settings.host):
        app.add_middleware(LocalOnly, names={settings.host})  # outermost: no other name
    else:
        app.add_middleware(KnownHosts, bound=settings.host, names=set(settings.hosts))
    app.include_router(router)

    @app.exception_handler(RequestValidationError)
    async def validation_error(request: Request, exc: RequestValidationError) -> JSONResponse:
        parts = []
        for e in exc.errors():
            if e.get("type") == "json_invalid":
                at = e.get("loc", ())[-1]
                parts.append(f"body: not valid JSON ({(e.get('ctx') or {}).get('error', 'decode error')} at "
                             f"character {at})")
                continue
            where = ".".join(str(p) for p in e.get("loc", ()) if p != "body") or "body"
            parts.append(f"{where}: {e.get('msg', 'invalid').removeprefix('Value error, ')}")
        return JSONResponse(status_code=422, content={"detail": "; ".join(parts) or "invalid request"})

    @app.exception_handler(StarletteHTTPException)
    async def http_error(request: Request, exc: StarletteHTTPException) -> Response:
        # FastAPI answers 400 for a body it cannot decode at all (not UTF-8, nested too deeply): for the
        # contract that is a body that does not fit, 422.
        if exc.status_code == 400:
            cause = exc.__cause__
            why = ("not UTF-8 text" if isinstance(cause, UnicodeError) else
                   "nested too deeply" if isinstance(cause, RecursionError) else "it cannot be decoded")
            return JSONResponse(status_code=422, content={"detail": f"body: not valid JSON ({why})"})
        return await http_exception_handler(request, exc)

    @app.exception_handler(StoreFailing)
    async def store_failing(request: Request, exc: StoreFailing) -> JSONResponse:
        return JSONResponse(status_code=503, content={"detail": f"{exc}: try again once it can"})

    @app.exception_handler(Exception)
    async def server_error(request: Request, exc: Exception) -> JSONResponse:
        # Whatever no route foresaw still answers JSON (the error itself goes to the server's log).
        if isinstance(exc, RecursionError):
            return JSONResponse(status_code=422, content={"detail": "body: nested too deeply"})
        return JSONResponse(status_code=500, content={"detail": f"internal error ({type(exc).__name__}): "
                                                                "the server's log has it"})

    app.mount("/static", StaticFiles(directory=STATIC, html=True), name="static")

    @app.get("/", include_in_schema=False)
    def root(request: Request) -> HTMLResponse:
        """Where to go: the drive page, the viser UI, the API's docs."""
        host = request.url.hostname or "127.0.0.1"
        ui = f'<li><a href="http://{host}:{settings.viser_port}">the teaching UI</a> (viser)</li>' if settings.ui else ""
        return HTMLResponse(f"""<!doctype html><html lang="en"><head><meta charset="utf-8"><title>ALEX</title></head>
<body style="font-family: system-ui, sans-serif"><h1>ALEX teaching server</h1><ul>
<li><a href="/static/drive.html">drive</a>: joysticks, gamepad or keyboard</li>{ui}
<li><a href="/docs">the API</a> (interactive docs)</li></ul></body></html>""")

    return app


def main(argv: list[str] | None = None) -> int:
    """``alex-server``: serve the API (and the viser UI) until interrupted.

    Every default is :class:`Settings`' own (the environment's ``ALEX_DB``, ``ALEX_TOKEN``, ``ALEX_ORIGINS``,
    ``ALEX_HOSTS``, ``ALEX_HEADER_TIMEOUT``, ``ALEX_MAX_CONNECTIONS`` and ``ALEX_MAX_RECORDS`` included); the
    flags override them.
    """
    d = Settings()
    parser = argparse.ArgumentParser(prog="alex-server", description="The ALEX teaching server.")
    parser.add_argument("--host", default=d.host, help=f"address of the API (default {d.host}; any other needs "
                                                       "ALEX_TOKEN)")
    parser.add_argument("--port", type=int, default=d.port, help=f"port of the API (default {d.port})")
    parser.add_argument("--viser-port", type=int, default=d.viser_port,
                        help=f"port of the viser UI (default {d.viser_port})")
    parser.add_argument("--db", default=d.db, help=f"SQLite database (default $ALEX_DB or {DEFAULT_DB})")
    parser.add_argument("--no-ui", action="store_true", help="do not start the viser UI")
    parser.add_argument("--max-worlds", type=int, default=d.max_worlds,
                        help=f"worlds the server runs at once (default {d.max_worlds})")
    car = d.rates["mountain_car"]
    parser.add_argument("--car-rate", type=float, default=car, metavar="HZ",
                        help=f"decisions per second of a real-time Mountain Car (default {car:g})")
    parser.add_argument("--broker", default=d.broker, metavar="mqtt://HOST:PORT",
                        help="an MQTT broker for worlds whose learners are alex-device processes (default "
                             "$ALEX_BROKER or none: every learner in the server)")
    parser.add_argument("--external-devices", action="store_true",
                        help="with --broker: device worlds wait for devices started by you, not by the server")
    args = parser.parse_args(argv)
    low, high = WorldOwner.MIN_RATE, WorldOwner.MAX_RATE
    if not low <= args.car_rate <= high:
        parser.error(f"--car-rate must be in [{low:g}, {high:g}] decisions per second, not {args.car_rate}")
    if args.max_worlds < 1:
        parser.error(f"--max-worlds must be at least 1, not {args.max_worlds}")
    settings = Settings(host=args.host, port=args.port, viser_port=args.viser_port, db=args.db, ui=not args.no_ui,
                        max_worlds=args.max_worlds, rates={**d.rates, "mountain_car": args.car_rate},
                        broker=args.broker, external_devices=args.external_devices)
    app = create_app(settings)

    from .api import serving

    base = f"http://{args.host}:{args.port}"
    print(f"ALEX server on {base} (API docs at {base}/docs, drive page at {base}/static/drive.html)"
          + ("" if args.no_ui else f"; teaching UI on http://{args.host}:{args.viser_port}"), file=sys.stderr,
          flush=True)
    serving.run(app, args.host, args.port, connections=Connections(settings.max_connections, settings.header_timeout),
                at_once=lambda: getattr(app.state, "stop", lambda: None)())
    return 0


if __name__ == "__main__":
    sys.exit(main())
