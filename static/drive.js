// The drive page: a live tutor's controls, streamed to the world's WebSocket at a fixed rate.
//
// The stream is the heartbeat: the server counts 0.5 s of silence as an idle tutor, so the page sends
// the controls (at rest too) SEND_HZ times a second while connected. Inputs, by priority: the pads
// (Pointer Events, one pointer per pad, captured, springing back to rest), a gamepad (standard mapping:
// left stick vertical = left wheel, right stick vertical = right wheel; the car: d-pad or left stick
// horizontal), the keyboard (W/S and I/K; the car: arrow keys), for the car its three buttons.
"use strict";

const SEND_HZ = 30;
const DEADZONE = 0.15;
const params = new URLSearchParams(location.search);
const token = params.get("token");

const $ = (id) => document.getElementById(id);
const pads = { left: { value: 0, pointer: null }, right: { value: 0, pointer: null } };
const keys = new Set();
let heldMotor = null;      // a car button held down
let lastState = null;
let ws = null;
let worldId = null;
let sent = 0;
let lastSent = null;

// -- REST ------------------------------------------------------------------------------------------------

async function api(path, method = "GET", body = undefined) {
  const headers = { "content-type": "application/json" };
  if (token) headers.authorization = `Bearer ${token}`;
  const r = await fetch(path, { method, headers, body: body === undefined ? undefined : JSON.stringify(body) });
  const data = r.status === 204 ? null : await r.json();
  if (!r.ok) throw new Error(data && data.detail ? data.detail : `HTTP ${r.status}`);
  return data;
}

// -- inputs ----------------------------------------------------------------------------------------------

function deadzone(v) { return Math.abs(v) < DEADZONE ? 0 : v; }

function gamepad() {
  const all = navigator.getGamepads ? navigator.getGamepads() : [];
  for (const g of all) if (g && g.connected !== false && g.axes && g.axes.length >= 2) return g;
  return null;
}

function arenaInput() {
  if (pads.left.pointer !== null || pads.right.pointer !== null) {
    return { source: "pads", tutor: { left: pads.left.value, right: pads.right.value } };
  }
  const g = gamepad();
  if (g) {
    const l = Math.round(-deadzone(g.axes[1] || 0) * 100);
    const r = Math.round(-deadzone(g.axes.length > 3 ? g.axes[3] : 0) * 100);
    if (l !== 0 || r !== 0) return { source: "gamepad", tutor: { left: l, right: r } };
  }
  const l = (keys.has("w") ? 100 : 0) - (keys.has("s") ? 100 : 0);
  const r = (keys.has("i") ? 100 : 0) - (keys.has("k") ? 100 : 0);
  if (l !== 0 || r !== 0) return { source: "keyboard", tutor: { left: l, right: r } };
  return { source: "none", tutor: { left: 0, right: 0 } };
}

function carInput() {
  if (heldMotor !== null) return { source: "buttons", tutor: { motor: heldMotor } };
  const g = gamepad();
  if (g) {
    const b = (i) => g.buttons && g.buttons[i] && g.buttons[i].pressed;
    const x = deadzone(g.axes[0] || 0);
    const a = b(14) ? -1 : b(15) ? 1 : x < 0 ? -1 : x > 0 ? 1 : 0;
    if (a !== 0) return { source: "gamepad", tutor: { motor: a } };
  }
  const a = (keys.has("arrowright") ? 1 : 0) - (keys.has("arrowleft") ? 1 : 0);
  if (a !== 0) return { source: "keyboard", tutor: { motor: a } };
  return { source: "none", tutor: { motor: 0 } };
}

function currentInput() {
  if (!lastState) return { source: "none", tutor: null };
  return lastState.kind === "arena" ? arenaInput() : carInput();
}

// -- the pads --------------------------------------------------------------------------------------------

function setPad(wheel, value) {
  pads[wheel].value = value;
  const el = $(`pad-${wheel}`);
  const travel = el.clientHeight / 2 - 32;
  el.querySelector(".knob").style.transform = `translateY(${(-value / 100) * travel}px)`;
  el.querySelector("output").textContent = String(value);
}

function padValue(el, clientY) {
  const rect = el.getBoundingClientRect();
  const half = rect.height / 2 - 32;
  const v = (rect.top + rect.height / 2 - clientY) / half;
  return Math.round(Math.max(-1, Math.min(1, v)) * 100);
}

for (const wheel of ["left", "right"]) {
  const el = $(`pad-${wheel}`);
  el.addEventListener("pointerdown", (e) => {
    if (pads[wheel].pointer !== null) return;
    pads[wheel].pointer = e.pointerId;
    el.setPointerCapture(e.pointerId);
    el.classList.add("active");
    setPad(wheel, padValue(el, e.clientY));
    e.preventDefault();
  });
  el.addEventListener("pointermove", (e) => {
    if (e.pointerId === pads[wheel].pointer) setPad(wheel, padValue(el, e.clientY));
  });
  const release = (e) => {
    if (e.pointerId !== pads[wheel].pointer) return;
    pads[wheel].pointer = null;
    el.classList.remove("active");
    setPad(wheel, 0);  // spring back to rest
  };
  el.addEventListener("pointerup", release);
  el.addEventListener("pointercancel", release);
  el.addEventListener("lostpointercapture", release);
}

for (const button of document.querySelectorAll("button.motor")) {
  const action = Number(button.dataset.action);
  button.addEventListener("pointerdown", (e) => {
    heldMotor = action;
    button.setPointerCapture(e.pointerId);
    button.classList.add("pressed");
  });
  const up = () => { heldMotor = null; button.classList.remove("pressed"); };
  button.addEventListener("pointerup", up);
  button.addEventListener("pointercancel", up);
  button.addEventListener("lostpointercapture", up);
}

window.addEventListener("keydown", (e) => {
  const k = e.key.toLowerCase();
  if (["w", "s", "i", "k", "arrowleft", "arrowright"].includes(k)) { keys.add(k); e.preventDefault(); }
});
window.addEventListener("keyup", (e) => keys.delete(e.key.toLowerCase()));
window.addEventListener("blur", () => keys.clear());

// -- the connection --------------------------------------------------------------------------------------

function connect(id) {
  if (ws) { ws.onclose = null; ws.close(); }
  worldId = id;
  lastState = null;
  const url = `${location.protocol === "https:" ? "wss" : "ws"}://${location.host}/api/worlds/${encodeURIComponent(id)}/live`
    + (token ? `?token=${encodeURIComponent(token)}` : "");
  ws = new WebSocket(url);
  $("connection").dataset.state = "connecting";
  $("connection").textContent = "connecting";
  ws.onopen = () => { $("connection").dataset.state = "open"; $("connection").textContent = "connected"; };
  ws.onmessage = (e) => {
    const msg = JSON.parse(e.data);
    if (msg.error) { $("state").textContent = `refused: ${msg.error}`; return; }
    showState(msg);
  };
  ws.onclose = () => {
    $("connection").dataset.state = "closed";
    $("connection").textContent = "disconnected";
    setTimeout(() => { if (worldId === id) connect(id); }, 1000);
  };
}

function showState(state) {
  lastState = state;
  $("arena-controls").hidden = state.kind !== "arena";
  $("car-controls").hidden = state.kind !== "mountain_car";
  $("mode").textContent = `mode: ${state.mode}${state.paused ? " (paused)" : ""}`;
  $("mode").dataset.mode = state.mode;
  $("autonomy").textContent = `autonomy: ${state.mode === "autonomy" ? "on" : "off"}`;
  $("autonomy").classList.toggle("on", state.mode === "autonomy");
  $("pause").textContent = state.paused ? "resume" : "pause";
  const what = state.kind === "arena"
    ? `t=${state.time_s.toFixed(2)} s, boxes ${state.boxes}, agents ${JSON.stringify(state.agents)}`
    : `position ${state.position.toFixed(3)}, velocity ${state.velocity.toFixed(4)}${state.done ? " (goal)" : ""}, agents ${JSON.stringify(state.agents)}`;
  $("state").textContent = `step ${state.step}: ${what}; applied ${JSON.stringify(state.actions)}`;
}

function send() {
  const input = currentInput();
  $("input").textContent = `input: ${input.source}`;
  if (!ws || ws.readyState !== WebSocket.OPEN || input.tutor === null) return;
  ws.send(JSON.stringify({ tutor: input.tutor }));
  sent += 1;
  lastSent = input.tutor;
  $("sending").textContent = JSON.stringify(input.tutor);
}
setInterval(send, 1000 / SEND_HZ);

// -- commands --------------------------------------------------------------------------------------------

async function command(fn) {
  try { showState(await fn()); } catch (err) { $("state").textContent = `refused: ${err.message}`; }
}
$("autonomy").addEventListener("click", () => command(() => api(`/api/worlds/${worldId}/mode`, "PUT",
  { mode: lastState && lastState.mode === "autonomy" ? "demonstration" : "autonomy" })));
$("pause").addEventListener("click", () => command(() => api(`/api/worlds/${worldId}/paused`, "PUT",
  { paused: !(lastState && lastState.paused) })));
$("reset").addEventListener("click", () => command(() => api(`/api/worlds/${worldId}/reset`, "POST", {})));

async function start() {
  const worlds = await api("/api/worlds");
  const select = $("world");
  select.innerHTML = "";
  for (const w of worlds) {
    const o = document.createElement("option");
    o.value = w.id;
    o.textContent = `${w.id}${w.realtime ? "" : " (stepped by hand)"}`;
    select.appendChild(o);
  }
  const wanted = params.get("world");
  const first = worlds.find((w) => w.id === wanted) || worlds.find((w) => w.realtime && w.kind === "arena") || worlds[0];
  if (first) { select.value = first.id; connect(first.id); }
  select.addEventListener("change", () => connect(select.value));
}
start().catch((err) => { $("state").textContent = `cannot list the worlds: ${err.message}`; });

// For tests and the curious: what the page would send now, and what it last heard.
window.drive = {
  current: currentInput,
  state: () => lastState,
  sent: () => sent,
  lastSent: () => lastSent,
  connected: () => !!ws && ws.readyState === WebSocket.OPEN,
};
