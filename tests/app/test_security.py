"""Safe defaults: no serving beyond this machine without a token, the token on every change, bounded bodies,
and no viser unless the UI runs."""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import pytest
from fastapi.testclient import TestClient
from starlette.websockets import WebSocketDisconnect

from app.main import Settings, create_app

from .support import JSON, create, everything, mountain_car_tutor, pushed, serve, step, teach_mountain_car

ROOT = Path(__file__).resolve().parents[2]
TOKEN = "s3cret"
AUTH = {"Authorization": f"Bearer {TOKEN}"}


@pytest.mark.parametrize("host", ["0.0.0.0", "::", "192.168.1.20", "example.org"])
def test_no_token_beyond_this_machine_is_refused(host: str, tmp_path: Path) -> None:
    with pytest.raises(SystemExit) as refused:
        Settings(host=host, token=None).check()
    assert "ALEX_TOKEN" in str(refused.value.code)
    with pytest.raises(SystemExit):
        create_app(Settings(host=host, token=None, db=str(tmp_path / "t.db"), ui=False))
    Settings(host=host, token=TOKEN).check()  # with a token it may


@pytest.mark.parametrize("host", ["127.0.0.1", "localhost", "::1"])
def test_loopback_needs_no_token(host: str) -> None:
    Settings(host=host, token=None).check()


def test_the_default_is_loopback() -> None:
    assert Settings(token=None).host == "127.0.0.1"


@contextmanager
def guarded_server(tmp_path: Path) -> Iterator[tuple[TestClient, str]]:
    """A server with a token, and a taught Mountain Car world on it."""
    with serve(tmp_path, token=TOKEN) as client:
        wid = create(client, "mountain_car", headers=AUTH)["id"]
        state = client.get(f"/api/worlds/{wid}", headers=AUTH).json()
        for _ in range(20):
            state = step(client, wid, mountain_car_tutor(state["observations"]), headers=AUTH)
        yield client, wid


@pytest.fixture(scope="module")
def guarded(tmp_path_factory: pytest.TempPathFactory) -> Iterator[tuple[TestClient, str]]:
    """Shared by the tests that change nothing (each checks that it did not)."""
    with guarded_server(tmp_path_factory.mktemp("guarded")) as server:
        yield server


CHANGES = [("POST", "", {"json": {"kind": "arena"}}), ("POST", "/{id}/step", {"json": {"tutor": {"motor": 1}}}),
           ("PUT", "/{id}/mode", {"json": {"mode": "autonomy"}}), ("POST", "/{id}/reset", {"json": {}}),
           ("PUT", "/{id}/paused", {"json": {"paused": True}}), ("DELETE", "/{id}", {}),
           ("PUT", "/{id}/learners/motor/snapshot", {"json": "<its own snapshot>"}),
           ("POST", "/{id}/replay", {"json": {}})]


@pytest.mark.parametrize(("method", "path", "options"), CHANGES, ids=[f"{m} {p}" for m, p, _ in CHANGES])
@pytest.mark.parametrize("authorization", [None, "Bearer wrong", TOKEN, f"Bearer {TOKEN}x"])
def test_a_change_without_the_token_is_a_401(guarded: tuple[TestClient, str], method: str, path: str,
                                              options: dict[str, Any], authorization: str | None) -> None:
    client, wid = guarded
    if options.get("json") == "<its own snapshot>":
        options = {"json": client.get(f"/api/worlds/{wid}/learners/motor/snapshot", headers=AUTH).json()}
    headers = {} if authorization is None else {"Authorization": authorization}
    before, listed = everything(client, wid, AUTH), client.get("/api/worlds", headers=AUTH).content
    r = client.request(method, "/api/worlds" + path.format(id=wid), headers=headers, **options)
    assert r.status_code == 401, r.text
    assert "token" in r.json()["detail"]
    assert everything(client, wid, AUTH) == before and client.get("/api/worlds", headers=AUTH).content == listed


def test_a_change_with_the_token_goes_through(tmp_path: Path) -> None:
    with guarded_server(tmp_path) as (client, wid):
        for method, path, options in sorted(CHANGES, key=lambda change: change[0] == "DELETE"):  # delete last
            if options.get("json") == "<its own snapshot>":
                options = {"json": client.get(f"/api/worlds/{wid}/learners/motor/snapshot", headers=AUTH).json()}
            r = client.request(method, "/api/worlds" + path.format(id=wid), headers=AUTH, **options)
            assert r.status_code in (200, 201, 204), (method, path, r.text)
        assert client.get(f"/api/worlds/{wid}", headers=AUTH).status_code == 404
        assert [w["kind"] for w in client.get("/api/worlds", headers=AUTH).json()] == ["arena"]


READS = [("/api/worlds", {}), ("/api/worlds/{id}", {}), ("/api/worlds/{id}/learners/motor/agents", {}),
         ("/api/worlds/{id}/learners/motor/policy", {"x": "position", "y": "velocity"}),
         ("/api/worlds/{id}/learners/motor/snapshot", {}), ("/api/worlds/{id}/demonstrations", {}),
         ("/api/worlds/{id}/episodes", {}), ("/api/clock", {}), ("/api/kinds", {})]


@pytest.mark.parametrize(("url", "params"), READS, ids=[u for u, _ in READS])
def test_with_a_token_reading_needs_it_too(guarded: tuple[TestClient, str], url: str, params: dict[str, str]) -> None:
    """The trained model, the record and the worlds are what a token protects as much as the changes."""
    client, wid = guarded
    url = url.format(id=wid)
    for authorization in (None, "Bearer wrong", TOKEN):
        headers = {} if authorization is None else {"Authorization": authorization}
        r = client.get(url, params=params, headers=headers)
        assert r.status_code == 401, (url, authorization, r.text)
        assert "token" in r.json()["detail"] and "snapshot" not in r.text
    r = client.get(url, params=params, headers=AUTH)
    assert r.status_code == 200, (url, r.text)


def test_with_a_token_the_health_check_and_the_pages_stay_open(guarded: tuple[TestClient, str]) -> None:
    client, wid = guarded
    assert client.get("/api/health").json() == {"status": "ok"}
    for page in ("/", "/static/drive.html", "/docs", "/openapi.json"):
        assert client.get(page).status_code == 200, page
    for asset in re.findall(r'(?:src|href)="(/[^"]+)"', client.get("/docs").text):
        assert client.get(asset).status_code == 200, asset  # the docs' scripts, served by the server
    assert client.get(f"/api/worlds/{wid}/demonstrations", headers=AUTH).json()["total"] == 20


@pytest.mark.parametrize("scheme", ["bearer", "BEARER", "Bearer", "bEaReR"])
def test_the_bearer_scheme_is_read_in_any_case(guarded: tuple[TestClient, str], scheme: str) -> None:
    """RFC 9110: the authentication scheme is case-insensitive (the token itself is not)."""
    client, wid = guarded
    assert client.get(f"/api/worlds/{wid}", headers={"Authorization": f"{scheme} {TOKEN}"}).status_code == 200
    assert client.get(f"/api/worlds/{wid}", headers={"Authorization": f"{scheme} {TOKEN.upper()}"}).status_code == 401
    with client.websocket_connect(f"/api/worlds/{wid}/live", headers={"Authorization": f"{scheme} {TOKEN}"}) as ws:
        assert ws.receive_json()["id"] == wid


@pytest.mark.parametrize("url", ["/api/worlds/{id}/live", "/api/worlds/{id}/live?token=wrong",
                                 "/api/worlds/no-such-world/live"])
def test_the_live_socket_without_the_token_closes_with_4401(guarded: tuple[TestClient, str], url: str) -> None:
    client, wid = guarded
    with pytest.raises(WebSocketDisconnect) as closed:
        with client.websocket_connect(url.format(id=wid)) as ws:
            ws.receive_json()
    assert closed.value.code == 4401


def test_the_live_socket_with_the_token(guarded: tuple[TestClient, str]) -> None:
    client, wid = guarded
    state = client.get(f"/api/worlds/{wid}", headers=AUTH).json()
    with client.websocket_connect(f"/api/worlds/{wid}/live?token={TOKEN}") as ws:
        assert pushed(ws) == state
        ws.send_json({"tutor": {"motor": 9}})
        assert "motor" in ws.receive_json()["error"]
    with client.websocket_connect(f"/api/worlds/{wid}/live", headers=AUTH) as ws:
        assert pushed(ws) == state


def test_a_token_in_the_query_is_only_for_the_socket(guarded: tuple[TestClient, str]) -> None:
    """Browsers cannot set a WebSocket's headers; REST clients can, and a URL ends up in logs."""
    client, wid = guarded
    before = everything(client, wid, AUTH)
    r = client.post(f"/api/worlds/{wid}/step?token={TOKEN}", json={})
    assert r.status_code == 401
    assert client.get(f"/api/worlds/{wid}?token={TOKEN}").status_code == 401
    assert everything(client, wid, AUTH) == before


@pytest.fixture
def small(tmp_path: Path) -> Iterator[tuple[TestClient, str]]:
    with serve(tmp_path, max_body=1000) as client:
        wid = create(client, "mountain_car")["id"]
        teach_mountain_car(client, wid, 10)
        yield client, wid


def padded(size: int) -> bytes:
    """A step request of ``size`` bytes that would be a valid one but for its length (spaces are JSON)."""
    body = json.dumps({"tutor": {"motor": 1}}).encode()
    return body[:-1] + b" " * (size - len(body)) + b"}"


def test_a_body_over_the_limit_is_a_413(small: tuple[TestClient, str]) -> None:
    client, wid = small
    before = everything(client, wid)
    r = client.post(f"/api/worlds/{wid}/step", content=padded(1001), headers=JSON)
    assert r.status_code == 413 and "1000" in r.json()["detail"], r.text
    assert r.headers["content-type"].startswith("application/json")
    snap = client.get(f"/api/worlds/{wid}/learners/motor/snapshot").json()
    r = client.put(f"/api/worlds/{wid}/learners/motor/snapshot", json=snap | {"padding": "x" * 1000})
    assert r.status_code == 413 and "1000" in r.json()["detail"], r.text
    assert everything(client, wid) == before
    # at the limit it is read
    r = client.post(f"/api/worlds/{wid}/step", content=padded(1000), headers=JSON)
    assert r.status_code == 200 and r.json()["step"] == 11


def test_a_chunked_body_over_the_limit_is_a_413(small: tuple[TestClient, str]) -> None:
    client, wid = small
    before = everything(client, wid)
    body = padded(5000)

    def chunks() -> Iterator[bytes]:  # no content-length: the limit is found while reading
        for i in range(0, len(body), 500):
            yield body[i:i + 500]

    r = client.post(f"/api/worlds/{wid}/step", content=chunks(), headers=JSON)
    assert r.status_code == 413 and "1000" in r.json()["detail"], r.text
    assert everything(client, wid) == before


def test_viser_is_imported_only_for_the_ui(tmp_path: Path) -> None:
    script = f"""
import sys
import app.main
assert "viser" not in sys.modules, "importing app.main imported viser"
from fastapi.testclient import TestClient
application = app.main.create_app(app.main.Settings(db={str(tmp_path / 't.db')!r}, ui=False, token=None))
assert "viser" not in sys.modules, "create_app imported viser"
with TestClient(application) as client:
    assert client.get("/api/health").json() == {{"status": "ok"}}
    assert len(client.get("/api/worlds").json()) == 3  # the default worlds
assert "viser" not in sys.modules, "the lifespan without the UI imported viser"
"""
    env = {k: v for k, v in os.environ.items() if k not in ("ALEX_TOKEN", "ALEX_DB")}
    done = subprocess.run([sys.executable, "-c", script], cwd=ROOT, env=env, capture_output=True, text=True,
                          timeout=120)
    assert done.returncode == 0, done.stderr


def test_without_the_token_a_bad_body_is_refused_as_unauthorised_before_it_is_read(tmp_path):
    from fastapi.testclient import TestClient

    from app.main import Settings, create_app

    app = create_app(Settings(db=str(tmp_path / "g.db"), ui=False, default_worlds=False, token="s3cret"))
    with TestClient(app) as client:
        r = client.post("/api/worlds", content=b"{not json", headers={"content-type": "application/json"})
        assert r.status_code == 401 and "token" in r.json()["detail"]
        assert client.get("/api/worlds", headers={"Authorization": "Bearer s3cret"}).json() == []


def test_a_loopback_server_refuses_other_sites_and_other_names(tmp_path):
    from fastapi.testclient import TestClient

    from app.main import Settings, create_app

    app = create_app(Settings(db=str(tmp_path / "o.db"), ui=False, default_worlds=False))
    with TestClient(app) as client:
        r = client.post("/api/worlds", json={"kind": "mountain_car"}, headers={"Origin": "http://evil.example"})
        assert r.status_code == 403 and "not allowed" in r.json()["detail"]
        assert client.get("/api/worlds", headers={"Host": "evil.example"}).status_code == 403  # DNS rebinding
        assert client.get("/api/worlds").json() == []
        ok = client.post("/api/worlds", json={"kind": "mountain_car"}, headers={"Origin": "http://127.0.0.1:8000"})
        assert ok.status_code == 201
        from starlette.websockets import WebSocketDisconnect

        live = f"/api/worlds/{ok.json()['id']}/live"
        with pytest.raises(WebSocketDisconnect) as refused:
            with client.websocket_connect(live, headers={"Origin": "http://evil.example"}) as ws:
                ws.receive_json()
        assert refused.value.code == 4403


FOREIGN = ["null", "http://evil.example", "http://127.0.0.1:9999", "https://127.0.0.1:8000", "http://localhost.evil.example:8000"]


@pytest.mark.parametrize("origin", FOREIGN)
def test_pages_of_other_sites_and_null_origins_are_refused_on_every_route(tmp_path: Path, origin: str) -> None:
    """A sandboxed frame (``Origin: null``) or another site's page can neither change, read nor watch a world."""
    with serve(tmp_path) as client:
        wid = create(client, "mountain_car")["id"]
        before = everything(client, wid)
        page = {"Origin": origin}
        for method, path, body in [("POST", f"/api/worlds/{wid}/reset", {}), ("POST", "/api/worlds", {"kind": "arena"}),
                                   ("PUT", f"/api/worlds/{wid}/mode", {"mode": "autonomy"}),
                                   ("GET", "/api/worlds", None), ("GET", f"/api/worlds/{wid}", None)]:
            r = client.request(method, path, json=body, headers=page)
            assert r.status_code == 403, (method, path, r.text)
            assert "not allowed" in r.json()["detail"]
        with pytest.raises(WebSocketDisconnect) as refused:
            with client.websocket_connect(f"/api/worlds/{wid}/live", headers=page) as ws:
                ws.receive_json()
        assert refused.value.code == 4403
        assert everything(client, wid) == before
        assert [w["id"] for w in client.get("/api/worlds").json()] == [wid]


@pytest.mark.parametrize("origin", ["http://127.0.0.1:8000", "http://localhost:8000", "http://[::1]:8000",
                                    "HTTP://LOCALHOST:8000/"])
def test_the_servers_own_pages_are_served(tmp_path: Path, origin: str) -> None:
    with serve(tmp_path) as client:
        wid = create(client, "mountain_car", headers={"Origin": origin})["id"]
        assert client.post(f"/api/worlds/{wid}/reset", json={}, headers={"Origin": origin}).status_code == 200
        with client.websocket_connect(f"/api/worlds/{wid}/live", headers={"Origin": origin}) as ws:
            assert ws.receive_json()["id"] == wid


def test_a_token_server_refuses_foreign_pages_even_with_the_token(tmp_path: Path) -> None:
    """Off loopback the token is not enough: a page of another site holding it (say, pasted in by its user) is
    refused too; the server's own pages, named by the Host they were sent to, and ALEX_ORIGINS are served."""
    with serve(tmp_path, host="0.0.0.0", token=TOKEN, origins=("https://teach.example.org",),
               hosts=("rover.lab",)) as client:
        mine = {**AUTH, "Host": "rover.lab:8000", "Origin": "http://rover.lab:8000"}
        wid = create(client, "mountain_car", headers=mine)["id"]
        added = {**AUTH, "Origin": "https://teach.example.org"}
        assert client.post(f"/api/worlds/{wid}/reset", json={}, headers=added).status_code == 200
        for origin in ("null", "http://evil.example", "http://rover.lab:8001"):
            r = client.post(f"/api/worlds/{wid}/reset", json={}, headers={**AUTH, "Host": "rover.lab:8000",
                                                                          "Origin": origin})
            assert r.status_code == 403, origin
            with pytest.raises(WebSocketDisconnect) as refused:
                with client.websocket_connect(f"/api/worlds/{wid}/live?token={TOKEN}", headers={"Origin": origin}) as ws:
                    ws.receive_json()
            assert refused.value.code == 4403


def test_extra_origins_come_from_the_environment(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("ALEX_ORIGINS", "https://a.example, https://b.example:8443,")
    assert Settings().origins == ("https://a.example", "https://b.example:8443")


@pytest.mark.parametrize("bind", ["0.0.0.0", "192.168.1.20"])
def test_beyond_loopback_an_unknown_host_is_a_421(tmp_path: Path, bind: str) -> None:
    """DNS rebinding on a network address: a page whose own name points at the server reads nothing, even
    with the token, unless the name is one the server was told it has (``ALEX_HOSTS``) or its bound address."""
    with serve(tmp_path, host=bind, token=TOKEN, hosts=("rover.lab",)) as client:
        wid = create(client, "mountain_car", headers=AUTH)["id"]
        before = everything(client, wid, AUTH)
        for host in ("evil.example", "evil.example:8000", "rover.lab.evil.example", "localhost.evil.example"):
            for method, path in (("GET", f"/api/worlds/{wid}/learners/motor/snapshot"), ("GET", "/api/worlds"),
                                 ("POST", f"/api/worlds/{wid}/reset"), ("GET", "/api/health")):
                r = client.request(method, path, headers={**AUTH, "Host": host}, json={} if method == "POST" else None)
                assert r.status_code == 421, (host, path, r.text)
                assert host.split(":")[0] in r.json()["detail"] and "ALEX_HOSTS" in r.json()["detail"]
            with pytest.raises(WebSocketDisconnect) as refused:
                with client.websocket_connect(f"/api/worlds/{wid}/live?token={TOKEN}", headers={"Host": host}) as ws:
                    ws.receive_json()
            assert refused.value.code == 4421
        assert everything(client, wid, AUTH) == before
        for host in ("rover.lab", "ROVER.LAB:8000", "127.0.0.1:8000", "localhost"):
            assert client.get(f"/api/worlds/{wid}", headers={**AUTH, "Host": host}).status_code == 200, host
        if bind != "0.0.0.0":
            assert client.get("/api/worlds", headers={**AUTH, "Host": f"{bind}:8000"}).status_code == 200


def test_known_hosts_come_from_the_environment(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("ALEX_HOSTS", "rover.lab, Teach.Example.org:8000,")
    assert Settings().hosts == ("rover.lab", "teach.example.org")


def test_pages_of_alex_origins_get_cors_answers(tmp_path: Path) -> None:
    """A page in ``ALEX_ORIGINS`` calls the API across sites: the browser's preflight is answered, and so is
    the request after it, with the headers that let the page read the answer; another site gets neither."""
    page = "https://teach.example.org"
    with serve(tmp_path, host="0.0.0.0", token=TOKEN, origins=(page,)) as client:
        wid = create(client, "mountain_car", headers=AUTH)["id"]
        preflight = client.options(f"/api/worlds/{wid}/step", headers={
            "Origin": page, "Access-Control-Request-Method": "POST",
            "Access-Control-Request-Headers": "authorization, content-type"})
        assert preflight.status_code == 200, preflight.text
        assert preflight.headers["access-control-allow-origin"] == page
        assert "POST" in preflight.headers["access-control-allow-methods"]
        assert "authorization" in preflight.headers["access-control-allow-headers"].lower()
        r = client.post(f"/api/worlds/{wid}/step", json={"tutor": {"motor": 1}}, headers={**AUTH, "Origin": page})
        assert r.status_code == 200 and r.headers["access-control-allow-origin"] == page
        refused = client.get(f"/api/worlds/{wid}", headers={"Origin": page})  # no token: the page may read why
        assert refused.status_code == 401 and refused.headers["access-control-allow-origin"] == page
        other = client.options(f"/api/worlds/{wid}/step", headers={
            "Origin": "https://evil.example", "Access-Control-Request-Method": "POST"})
        assert other.status_code == 403 and "access-control-allow-origin" not in other.headers
        assert client.get(f"/api/worlds/{wid}", headers=AUTH).json()["step"] == 1
