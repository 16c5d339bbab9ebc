"""A bounded schemathesis run over the server's OpenAPI document, in-process (ASGI).

Every operation gets a few dozen generated requests (valid and invalid, derandomized). Checks: no 5xx, every
response fits its documented schema, every status code is documented. Around each case: a response of 400 or
more (and any GET) left the list of worlds, the targeted world's state, its record and its learners'
snapshots byte-identical ("a refused request changes nothing").

The generated world ids and learner names are random strings, which only ever reach the 404 branch; so most
cases are retargeted (deterministically, from a hash of the generated case) at two live, taught,
non-real-time worlds (a Mountain Car and an arena), with their learners' names, their signals as policy axes,
tutor inputs keyed by their learners and real snapshots (the learner's own, another kind's, a truncated one)
as bodies, so the deeper code runs too.
"""

from __future__ import annotations

import atexit
import copy
import json
import shutil
import tempfile
import zlib
from collections.abc import Iterator
from pathlib import Path
from typing import Any
from urllib.parse import quote

import pytest
import schemathesis
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from schemathesis.checks import not_a_server_error
from schemathesis.python import asgi
from schemathesis.specs.openapi.checks import response_schema_conformance, status_code_conformance

from app.kinds import WORLDS
from app.main import Settings, create_app

CHECKS = [not_a_server_error, response_schema_conformance, status_code_conformance]
#: A pool world is replaced by a fresh one past this many steps (a replay feeds every recorded step again).
RECYCLE_AFTER_STEPS = 3000
KINDS = tuple(WORLDS)

_DIR = Path(tempfile.mkdtemp(prefix="alex-fuzz-"))
atexit.register(shutil.rmtree, _DIR, ignore_errors=True)
APP = create_app(Settings(db=str(_DIR / "fuzz.db"), token=None, ui=False, default_worlds=False,
                          max_worlds=len(KINDS) + 2))

# Loading the document starts the application's lifespan (schemathesis keeps it running across requests and
# ends it after each test; the next request starts it again, and the worlds come back from the database).
schema = schemathesis.openapi.from_asgi("/openapi.json", APP)


def _client() -> asgi.ASGIClient:
    """A client of the lifespan that serves the cases (the same application state as the cases see)."""
    return asgi.get_client(APP)


def _teach(client: Any, world_id: str, kind: str, steps: int = 40) -> None:
    state = client.get(f"/api/worlds/{world_id}").json()
    tutor = WORLDS[kind].scripted_tutor()
    for _ in range(steps):
        r = client.post(f"/api/worlds/{world_id}/step", json={"tutor": tutor(state["observations"])})
        assert r.status_code == 200, r.text
        state = r.json()


def _new_world(client: Any, kind: str) -> str:
    r = client.post("/api/worlds", json={"kind": kind, "seed": 0})
    assert r.status_code == 201, r.text
    world_id = r.json()["id"]
    _teach(client, world_id, kind)
    return world_id


# The worlds the cases are retargeted at (replaced when a case deletes one).
with _client() as _c:
    POOL: dict[str, str] = {kind: _new_world(_c, kind) for kind in KINDS}
assert POOL == {kind: f"{kind.replace('_', '-')}-{i}" for i, kind in enumerate(KINDS, 1)}


def _worlds(client: Any) -> list[dict[str, Any]]:
    r = client.get("/api/worlds")
    assert r.status_code == 200, r.text
    return r.json()


def _ensure_pool(client: Any) -> None:
    """Both pool worlds alive (a case may have deleted one) and not too long; every other world gone."""
    worlds = {w["id"]: w for w in _worlds(client)}
    for world_id, w in worlds.items():
        if world_id not in POOL.values() or w["step"] > RECYCLE_AFTER_STEPS or w["realtime"]:
            assert client.delete(f"/api/worlds/{quote(world_id, safe='')}").status_code == 204
    for kind in KINDS:
        w = worlds.get(POOL[kind])
        if w is None or w["step"] > RECYCLE_AFTER_STEPS or w["realtime"]:
            POOL[kind] = _new_world(client, kind)


def _pick(h: int, shift: int, n: int) -> int:
    return (h >> shift) % n


def _retarget(case: schemathesis.Case, client: Any) -> None:
    """Point part of the cases at the pool's worlds, learners and signals (decided by a hash of the case)."""
    params = case.path_parameters or {}
    if "world_id" not in params:
        return
    h = zlib.crc32(repr((case.operation.label, params, case.query, case.body)).encode())
    choice = _pick(h, 0, 1 + 2 * len(KINDS))  # 0: as generated, 1-2: the Mountain Car, 3-4: the arena, ...
    if choice == 0:
        return
    kind = KINDS[(choice - 1) // 2]
    world_id = POOL[kind]
    params["world_id"] = world_id
    learners = client.get(f"/api/worlds/{world_id}").json()["learners"]
    if "name" in params and _pick(h, 4, 5) != 0:
        params["name"] = learners[_pick(h, 8, len(learners))]
    label = case.operation.label
    name = params.get("name")
    if label.endswith("/policy") and name in learners and _pick(h, 12, 4) != 0 and isinstance(case.query, dict):
        signals = client.get(f"/api/worlds/{world_id}/learners/{name}/snapshot").json()["signals"]["names"]
        if len(signals) >= 2:
            i = _pick(h, 16, len(signals))
            j = (i + 1 + _pick(h, 20, len(signals) - 1)) % len(signals)
            case.query["x"], case.query["y"] = signals[i], signals[j]
    if label.endswith("/step") and isinstance(case.body, dict) and isinstance(case.body.get("tutor"), dict) \
            and _pick(h, 12, 3) != 0:
        values = list(case.body["tutor"].values())
        case.body["tutor"] = {learners[i % len(learners)]: v for i, v in enumerate(values[:len(learners)])}
    if label.startswith("PUT") and label.endswith("/snapshot") and name in learners and _pick(h, 12, 3) != 0:
        variant = _pick(h, 16, 4)
        if variant == 1:  # a learner of another kind: another action space
            other = POOL[KINDS[(KINDS.index(kind) + 1) % len(KINDS)]]
            other_name = client.get(f"/api/worlds/{other}").json()["learners"][0]
            case.body = client.get(f"/api/worlds/{other}/learners/{other_name}/snapshot").json()
        else:
            snap = client.get(f"/api/worlds/{world_id}/learners/{name}/snapshot").json()
            if variant == 2:  # a required part missing
                snap.pop(sorted(snap)[_pick(h, 20, len(snap))])
            elif variant == 3:  # a part of the wrong shape
                key = sorted(snap)[_pick(h, 20, len(snap))]
                snap[key] = copy.deepcopy(case.body) if isinstance(case.body, (dict, list)) else [snap[key]]
            case.body = snap


def _capture(case: schemathesis.Case, client: Any) -> list[tuple[str, int, bytes]]:
    """The raw answers that describe what a case may touch: every world, and the targeted world in depth."""
    out = []
    urls = ["/api/worlds"]
    world_id = (case.path_parameters or {}).get("world_id")
    if isinstance(world_id, str):
        base = f"/api/worlds/{quote(world_id, safe='')}"
        urls.append(base)
        urls.append(f"{base}/demonstrations?offset=0&limit=1")
        r = client.get(base)
        if r.status_code == 200:
            urls += [f"{base}/learners/{n}/snapshot" for n in r.json()["learners"]]
    for url in urls:
        r = client.get(url)
        out.append((url, r.status_code, r.content))
    return out


#: One test per operation, each its own node (``operation.as_strategy()``, the cases schemathesis generates):
#: unlike ``schema.parametrize()``'s items, which share one node id, these survive ``make test``'s
#: pytest-xdist scheduling, which keeps one item per id.
OPERATIONS = [result.ok() for result in schema.get_all_operations()]


@pytest.mark.parametrize("operation", OPERATIONS, ids=[op.label for op in OPERATIONS])
@settings(max_examples=30, deadline=None, derandomize=True, database=None, suppress_health_check=list(HealthCheck))
@given(data=st.data())
def test_api(operation: Any, data: st.DataObject) -> None:
    case: schemathesis.Case = data.draw(operation.as_strategy())
    with _client() as client:
        _ensure_pool(client)
        _retarget(case, client)
        before = _capture(case, client)
        response = case.call(session=client)
        case.validate_response(response, checks=CHECKS)
        if response.status_code >= 400 or case.method.upper() == "GET":
            after = _capture(case, client)
            for (url, status, content), (_, status_after, content_after) in zip(before, after):
                assert (status, content) == (status_after, content_after), (
                    f"{case.operation.label} answered {response.status_code} ({response.text[:200]}) but changed "
                    f"GET {url}:\n  before {status} {content[:300]!r}\n  after  {status_after} {content_after[:300]!r}")


# -- what the run found, kept as plain cases -------------------------------------------------------------------


@pytest.fixture
def fresh(tmp_path: Path) -> Iterator[tuple[Any, str, dict[str, Any]]]:
    """A client of an application of its own, with a taught Mountain Car: (client, world id, motor's snapshot)."""
    app = create_app(Settings(db=str(tmp_path / "x.db"), token=None, ui=False, default_worlds=False, max_body=16384))
    with asgi.get_client(app) as client:
        world_id = client.post("/api/worlds", json={"kind": "mountain_car", "seed": 0}).json()["id"]
        _teach(client, world_id, "mountain_car", steps=30)
        yield client, world_id, client.get(f"/api/worlds/{world_id}/learners/motor/snapshot").json()
    asgi.shutdown_lifespans()


JSON = {"content-type": "application/json"}


def test_a_body_that_is_not_utf8_is_a_422(fresh: tuple[Any, str, dict[str, Any]]) -> None:
    client, world_id, _ = fresh
    for url in ("/api/worlds", f"/api/worlds/{world_id}/step"):
        r = client.post(url, data=b"#\xff\xfe\x10<", headers=JSON)
        assert r.status_code == 422 and "not valid JSON" in r.json()["detail"], r.text
    r = client.post("/api/worlds", data=b"[" * 1500 + b"]" * 1500, headers=JSON)
    assert r.status_code == 422 and "nested too deeply" in r.json()["detail"], r.text
    r = client.post("/api/worlds", data=b'{"kind": ', headers=JSON)
    assert r.status_code == 422 and "not valid JSON" in r.json()["detail"], r.text


def test_a_chunked_body_past_the_limit_is_a_413(fresh: tuple[Any, str, dict[str, Any]]) -> None:
    client, _, _ = fresh

    def chunks() -> Iterator[bytes]:  # no content-length: the limit is found while reading
        yield b'{"kind": "arena"'
        for _ in range(100):
            yield b" " * 200
        yield b"}"

    r = client.post("/api/worlds", data=chunks(), headers=JSON)
    assert r.status_code == 413 and "larger than 16384 bytes" in r.json()["detail"], r.text
    assert [w["kind"] for w in client.get("/api/worlds").json()] == ["mountain_car"]


SNAPSHOT_URL = "/api/worlds/{}/learners/motor/snapshot"


def put_with(fresh: tuple[Any, str, dict[str, Any]], path: tuple = (), text: str | None = None,
             change: Any = None) -> Any:
    """PUT the motor's snapshot with one change: ``change(copy)``, or the JSON ``text`` written at ``path``
    (a sequence of keys; text such as ``NaN`` that ``json`` would not write). The response."""
    client, world_id, snap = fresh
    bad = copy.deepcopy(snap)
    if change is not None:
        change(bad)
    if text is None:
        return client.put(SNAPSHOT_URL.format(world_id), json=bad)
    node = bad
    for key in path[:-1]:
        node = node[key]
    node[path[-1]] = "__HERE__"
    return client.put(SNAPSHOT_URL.format(world_id), data=json.dumps(bad).replace('"__HERE__"', text), headers=JSON)


def unchanged(fresh: tuple[Any, str, dict[str, Any]]) -> bool:
    client, world_id, snap = fresh
    return client.get(SNAPSHOT_URL.format(world_id)).json() == snap


@pytest.mark.parametrize("path", [("agents", 0, "confidence"), ("agents", 0, "ranges", "position", 0),
                                  ("signals", "low", 0), ("clamped_scale", 0), ("next_id",)])
@pytest.mark.parametrize("value", ["NaN", "Infinity", "-Infinity", "1e309", "-2.5E+400", "1" + "0" * 320 + ".0"])
def test_a_snapshot_with_a_non_finite_number_is_refused(fresh: tuple[Any, str, dict[str, Any]], path: tuple,
                                                        value: str) -> None:
    """Python reads NaN and Infinity in JSON text, and 1e309 as infinity; a learner holding one was served back
    with ``null`` there (and its snapshot then refused)."""
    r = put_with(fresh, path, value)
    why = "is not a JSON number" if value.strip("-").isalpha() else "is beyond the largest double"
    assert r.status_code == 422 and f"({value[:40]} {why})" in r.json()["detail"], r.text
    assert unchanged(fresh)


# Snapshots that Alex.from_dict rebuilds but the world cannot use. Before app/ownership/owner.py checked the learner first,
# each one ended in a 500:
BROKEN_SNAPSHOTS = {
    # accepted, then every read of the world (and GET /api/worlds) raised IndexError, after a restart too
    "agent action index past the actions": lambda s: s["agents"][0].__setitem__("action", len(s["actions"]) + 3),
    "no actions at all": lambda s: s.__setitem__("actions", []),
    # OverflowError out of from_dict; nothing changed
    "agent id past int64": lambda s: s["agents"][0].__setitem__("id", 2**70),
    # accepted, then a step that made an agent raised OverflowError
    "next_id past int64": lambda s: s.__setitem__("next_id", 2**70),
    # accepted (to_dict's null for a signal never observed), then GET policy raised ValueError (NaN grid)
    "signal without a domain": lambda s: s["signals"].update(low=[None, None], high=[None, None]),
}

# Snapshots that were accepted and served back as they were, learners whose parts do not fit together;
# each is refused now, naming the part (the value: a word the detail must hold).
ODD_SNAPSHOTS = {
    "tiebreak": lambda s: s["agents"][0].__setitem__("tiebreak", None),
    "clamped_scale": lambda s: s.__setitem__("clamped_scale", [1.0, 2.0, 3.0]),
    # found by the fuzzer: accepted, then every flush failed to write the learner (to_dict on a 2-D array)
    "clamped_scale nested": lambda s: s.__setitem__("clamped_scale", [[1.0], [2.0]]),
    "previous_id": lambda s: s.__setitem__("previous_id", s["next_id"] + 5),
    "action space": lambda s: s.__setitem__("actions", s["actions"] + [7]),
    "selections": lambda s: s["agents"][0].__setitem__("selections", -3),
}


@pytest.mark.parametrize("part", sorted(ODD_SNAPSHOTS))
def test_a_snapshot_whose_parts_do_not_fit_is_refused(fresh: tuple[Any, str, dict[str, Any]], part: str) -> None:
    r = put_with(fresh, change=ODD_SNAPSHOTS[part])
    assert r.status_code == 422 and part.split()[0] in r.json()["detail"], r.text
    assert unchanged(fresh)


@pytest.mark.filterwarnings("ignore::RuntimeWarning")  # numpy, on a domain of infinite bounds
@pytest.mark.parametrize("broken", sorted(BROKEN_SNAPSHOTS))
def test_a_snapshot_the_learner_cannot_use_is_refused(fresh: tuple[Any, str, dict[str, Any]], broken: str) -> None:
    client, world_id, _ = fresh
    r = put_with(fresh, change=BROKEN_SNAPSHOTS[broken])
    if r.status_code == 422:
        assert unchanged(fresh)
    else:  # accepted: then the world must still work
        assert r.status_code == 200, r.text
        policy = client.get(f"/api/worlds/{world_id}/learners/motor/policy", params={"x": "position", "y": "velocity"})
        assert policy.status_code in (200, 422), policy.text
        for tutor in (-1, 0, 1):
            assert client.post(f"/api/worlds/{world_id}/step", json={"tutor": {"motor": tutor}}).status_code == 200
        assert client.get("/api/worlds").status_code == 200


@pytest.mark.parametrize("where", ["rng", "rng.state", "stalls", "agents"])
def test_a_snapshot_nested_too_deeply_is_a_422(fresh: tuple[Any, str, dict[str, Any]], where: str) -> None:
    """900 nested lists in a snapshot's generator state ended in a RecursionError and a plain-text 500."""
    r = put_with(fresh, tuple(where.split(".")), "[" * 900 + "]" * 900)
    assert r.status_code == 422 and r.headers["content-type"] == "application/json", r.text
    assert "snapshot" in r.json()["detail"]
    assert unchanged(fresh)


def test_an_unforeseen_error_is_still_a_json_detail(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """A bug (here: listing the worlds raises) answers a JSON ``detail``, not Starlette's plain text."""
    from fastapi.testclient import TestClient

    from app.ownership.registry import Registry

    def broken(self: Registry) -> list[Any]:
        raise RuntimeError("a bug")

    app = create_app(Settings(db=str(tmp_path / "e.db"), token=None, ui=False, default_worlds=False))
    with TestClient(app, raise_server_exceptions=False) as client:
        with monkeypatch.context() as m:
            m.setattr(Registry, "owners", broken)
            r = client.get("/api/worlds")
    assert r.status_code == 500 and r.headers["content-type"] == "application/json"
    assert r.json() == {"detail": "internal error (RuntimeError): the server's log has it"}

