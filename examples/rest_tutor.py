"""A scripted tutor teaching a world over REST: the Mountain Car shown to its goal once, then ALEX alone.

    python examples/rest_tutor.py [http://127.0.0.1:8000]

Needs the server running (``make run``); only the standard library.
"""

import json
import sys
import urllib.request

API = (sys.argv[1] if len(sys.argv) > 1 else "http://127.0.0.1:8000") + "/api"


def call(method, path, body=None):
    data = None if body is None else json.dumps(body).encode()
    request = urllib.request.Request(API + path, data, {"content-type": "application/json"}, method=method)
    with urllib.request.urlopen(request) as answer:
        text = answer.read()
    return json.loads(text) if text else None


world = call("POST", "/worlds", {"kind": "mountain_car"})  # stepped by hand: one decision per step
state, shown = world, 0
while not state["done"]:  # the tutor: push the way the car is already going
    push = 1 if state["observations"]["velocity"] >= 0 else -1
    state = call("POST", f"/worlds/{world['id']}/step", {"tutor": {"motor": push}})
    shown += 1
call("POST", f"/worlds/{world['id']}/reset", {})
state, alone = call("GET", f"/worlds/{world['id']}"), 0
while not state["done"] and alone < 500:  # the tutor idle: ALEX drives
    state = call("POST", f"/worlds/{world['id']}/step", {})
    alone += 1
agents = state["agents"]["motor"]
print(f"world {world['id']}: tutor {shown} steps to the goal; ALEX alone {alone} steps, with {agents} Context agents")
