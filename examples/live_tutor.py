"""A scripted tutor teaching a real-time world over its WebSocket, as the drive page does: the Mountain
Car shown to its goal, then ALEX alone.

    python examples/live_tutor.py [http://127.0.0.1:8000]

Needs the server running (``make run``) and the ``websockets`` package (installed with it).
"""

import json
import sys
import time
import urllib.request

from websockets.sync.client import connect

BASE = sys.argv[1] if len(sys.argv) > 1 else "http://127.0.0.1:8000"


def call(method, path, body=None):
    data = None if body is None else json.dumps(body).encode()
    request = urllib.request.Request(BASE + "/api" + path, data, {"content-type": "application/json"}, method=method)
    with urllib.request.urlopen(request) as answer:
        text = answer.read()
    return json.loads(text) if text else None


world = call("POST", "/worlds", {"kind": "mountain_car", "realtime": True})["id"]
with connect(BASE.replace("http", "ws", 1) + f"/api/worlds/{world}/live") as ws:
    state, drawn = json.loads(ws.recv()), time.monotonic()
    while not state["done"]:  # what is held now, and which state it answers (the step shown, and how long ago)
        push = 1 if state["observations"]["velocity"] >= 0 else -1
        ws.send(json.dumps({"tutor": {"motor": push}, "seen": state["step"],
                            "seen_ms": round(1000 * (time.monotonic() - drawn))}))
        message = json.loads(ws.recv(timeout=5))
        if "step" in message and message["step"] != state["step"]:
            state, drawn = message, time.monotonic()
    ws.send(json.dumps({"tutor": None}))  # hands off
shown = state["step"]
call("POST", f"/worlds/{world}/reset", {})
call("PUT", f"/worlds/{world}/mode", {"mode": "autonomy"})  # hands off in autonomy: ALEX drives
start, end = call("GET", f"/worlds/{world}")["step"], time.monotonic() + 60
while not (state := call("GET", f"/worlds/{world}"))["done"] and time.monotonic() < end:
    time.sleep(0.2)
print(f"tutor {shown} decisions to the goal; ALEX alone {state['step'] - start}, done: {state['done']}")
call("DELETE", f"/worlds/{world}")
