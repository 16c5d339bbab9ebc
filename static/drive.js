// The drive page: a live tutor's controls, streamed to the world's WebSocket at a fixed rate, and the
// world drawn from its kind's declaration.
//
// Everything kind-specific comes from GET /api/kinds: each learner's control (an "amount", a number in
// [low, high], becomes a pad, a gamepad axis and two keys; a "choice", a few actions, becomes buttons,
// keys, gamepad buttons and an axis), its rest value, and the view (bounds, fixed scenery) over which the
// state's "drawing" is drawn. A new kind of world needs nothing here.
//
// The stream is the heartbeat: the server counts 0.5 s of silence as an idle tutor, so the page sends
// the controls (at rest too) SEND_HZ times a second while connected. Inputs, by priority: the pads and
// buttons (Pointer Events, one pointer each, captured; pads spring back to rest), a gamepad (the standard
// mapping), the keyboard.
"use strict";

const SEND_HZ = 30;
const DEADZONE = 0.15;
const params = new URLSearchParams(location.search);
const token = params.get("token");

const $ = (id) => document.getElementById(id);
let kinds = {};            // kind -> its declaration
let built = null;          // the kind whose controls are on the page
let pads = {};             // learner -> { value, pointer, control }
let held = {};             // learner -> the action of a button held down
const keys = new Set();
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

// -- an amount's values ----------------------------------------------------------------------------------

function quantum(c) { return (c.high - c.low) / 200; }

// A stick or pad position in [-1, 1] as the control's value: 0 is rest, 1 the high end, -1 the low end.
function amountOf(c, v) {
  const raw = v >= 0 ? c.rest + v * (c.high - c.rest) : c.rest + v * (c.rest - c.low);
  const q = quantum(c);
  return Math.round(raw / q) * q === 0 ? 0 : Number((Math.round(raw / q) * q).toFixed(6));
}

function positionOf(c, value) {
  return value >= c.rest ? (value - c.rest) / ((c.high - c.rest) || 1) : -(c.rest - value) / ((c.rest - c.low) || 1);
}

// -- inputs ----------------------------------------------------------------------------------------------

function deadzone(v) { return Math.abs(v) < DEADZONE ? 0 : v; }

function gamepad() {
  const all = navigator.getGamepads ? navigator.getGamepads() : [];
  for (const g of all) if (g && g.connected !== false && g.axes && g.axes.length >= 2) return g;
  return null;
}

function restInput(kind) { return { ...kind.rest }; }

// Each source gives the learners' actions it moves away from rest (null: it touches nothing).
function fromPointers(kind) {
  let any = false;
  const tutor = restInput(kind);
  for (const [name, pad] of Object.entries(pads)) if (pad.pointer !== null) { tutor[name] = pad.value; any = true; }
  for (const [name, action] of Object.entries(held)) { tutor[name] = action; any = true; }
  return any ? tutor : null;
}

function fromGamepad(kind) {
  const g = gamepad();
  if (!g) return null;
  const pressed = (i) => i >= 0 && g.buttons && g.buttons[i] && g.buttons[i].pressed;
  let any = false;
  const tutor = restInput(kind);
  for (const [name, c] of Object.entries(kind.controls)) {
    const axis = c.axis === null || c.axis === undefined ? 0 : deadzone(g.axes[c.axis] || 0);
    if (c.type === "amount") {
      if (axis !== 0) { tutor[name] = amountOf(c, c.invert ? -axis : axis); any = true; }
    } else {
      const b = (c.buttons || []).findIndex(pressed);
      if (b >= 0) { tutor[name] = c.actions[b]; any = true; }
      else if (c.axis !== null && axis !== 0) { tutor[name] = axis < 0 ? c.actions[0] : c.actions[c.actions.length - 1]; any = true; }
    }
  }
  return any ? tutor : null;
}

function fromKeyboard(kind) {
  let any = false;
  const tutor = restInput(kind);
  for (const [name, c] of Object.entries(kind.controls)) {
    if (c.type === "amount") {
      if (c.keys.length !== 2) continue;
      const v = (keys.has(c.keys[1]) ? 1 : 0) - (keys.has(c.keys[0]) ? 1 : 0);
      if (v !== 0) { tutor[name] = v > 0 ? c.high : c.low; any = true; }
    } else {
      const i = c.keys.findIndex((k) => k && keys.has(k));
      if (i >= 0) { tutor[name] = c.actions[i]; any = true; }
    }
  }
  return any ? tutor : null;
}

function currentInput() {
  const kind = lastState && kinds[lastState.kind];
  if (!kind) return { source: "none", tutor: null };
  for (const [source, read] of [["pads", fromPointers], ["gamepad", fromGamepad], ["keyboard", fromKeyboard]]) {
    const tutor = read(kind);
    if (tutor) return { source: source === "pads" && Object.keys(held).length ? "buttons" : source, tutor };
  }
  return { source: "none", tutor: restInput(kind) };
}

// -- the controls, built from the kind's declaration --------------------------------------------------------

function setPad(name, value) {
  const pad = pads[name];
  pad.value = value;
  const el = $(`pad-${name}`);
  const raw = positionOf(pad.control, value) * (pad.control.invert ? -1 : 1);  // as a stick's axis
  const travel = (pad.control.vertical ? el.clientHeight : el.clientWidth) / 2 - 32;
  el.querySelector(".knob").style.transform = pad.control.vertical
    ? `translateY(${raw * travel}px)` : `translateX(${raw * travel}px)`;
  el.querySelector("output").textContent = String(value);
}

function padValue(name, e) {
  const pad = pads[name];
  const rect = $(`pad-${name}`).getBoundingClientRect();
  // Read as a stick's axis (down, right positive), then as the gamepad's: "invert" for the same sense.
  const raw = pad.control.vertical
    ? (e.clientY - rect.top - rect.height / 2) / (rect.height / 2 - 32)
    : (e.clientX - rect.left - rect.width / 2) / (rect.width / 2 - 32);
  const v = Math.max(-1, Math.min(1, raw)) * (pad.control.invert ? -1 : 1);
  return amountOf(pad.control, v);
}

function addPad(box, name, c) {
  const el = document.createElement("div");
  el.className = `pad ${c.vertical ? "vertical" : "horizontal"}`;
  el.id = `pad-${name}`;
  el.dataset.learner = name;
  el.setAttribute("touch-action", "none");
  el.innerHTML = `<div class="track"></div><div class="knob"></div>`
    + `<div class="label">${c.label}${c.unit ? ` (${c.unit})` : ""} <output>${c.rest}</output></div>`;
  box.appendChild(el);
  pads[name] = { value: c.rest, pointer: null, control: c };
  el.addEventListener("pointerdown", (e) => {
    if (pads[name].pointer !== null) return;
    pads[name].pointer = e.pointerId;
    el.setPointerCapture(e.pointerId);
    el.classList.add("active");
    setPad(name, padValue(name, e));
    e.preventDefault();
  });
  el.addEventListener("pointermove", (e) => { if (e.pointerId === pads[name].pointer) setPad(name, padValue(name, e)); });
  const release = (e) => {
    if (e.pointerId !== pads[name].pointer) return;
    pads[name].pointer = null;
    el.classList.remove("active");
    setPad(name, c.rest);  // spring back to rest
  };
  el.addEventListener("pointerup", release);
  el.addEventListener("pointercancel", release);
  el.addEventListener("lostpointercapture", release);
}

function addButtons(box, name, c) {
  const group = document.createElement("div");
  group.className = "choice";
  group.dataset.learner = name;
  c.actions.forEach((action, i) => {
    const b = document.createElement("button");
    b.className = "action";
    b.dataset.learner = name;
    b.dataset.action = String(action);
    b.textContent = c.labels[i];
    b.addEventListener("pointerdown", (e) => { held[name] = action; b.setPointerCapture(e.pointerId); b.classList.add("pressed"); });
    const up = () => { delete held[name]; b.classList.remove("pressed"); };
    b.addEventListener("pointerup", up);
    b.addEventListener("pointercancel", up);
    b.addEventListener("lostpointercapture", up);
    group.appendChild(b);
  });
  box.appendChild(group);
}

function keyName(k) { return { arrowleft: "←", arrowright: "→", arrowup: "↑", arrowdown: "↓" }[k] || k.toUpperCase(); }

function buildControls(kind) {
  const box = $("controls");
  box.innerHTML = "";
  box.dataset.kind = kind.kind;
  pads = {};
  held = {};
  const help = [];
  for (const [name, c] of Object.entries(kind.controls)) {
    if (c.type === "amount") {
      addPad(box, name, c);
      if (c.keys.length === 2) help.push(`${c.label}: ${keyName(c.keys[1])} / ${keyName(c.keys[0])}`);
    } else {
      addButtons(box, name, c);
      const k = c.labels.map((l, i) => (c.keys[i] ? `${l} (${keyName(c.keys[i])})` : null)).filter(Boolean);
      if (k.length) help.push(`${name}: ${k.join(", ")}`);
    }
  }
  $("help").textContent = `Pads: drag with mouse, finger or pen (several at once); they spring back when released. `
    + `Gamepad: the standard mapping. Keyboard: ${help.join("; ")}.`;
  built = kind.kind;
}

const boundKeys = () => new Set(Object.values(kinds).flatMap((k) => Object.values(k.controls).flatMap((c) => c.keys)));

window.addEventListener("keydown", (e) => {
  const k = e.key.toLowerCase();
  if (boundKeys().has(k)) { keys.add(k); e.preventDefault(); }
});
window.addEventListener("keyup", (e) => keys.delete(e.key.toLowerCase()));
window.addEventListener("blur", () => keys.clear());

// -- the view ----------------------------------------------------------------------------------------------

function drawShapes(ctx, shapes, map) {
  for (const s of shapes) {
    ctx.beginPath();
    if (s.shape === "circle") {
      const [x, y] = map(s.x, s.y);
      ctx.arc(x, y, s.r * map.scale, 0, 2 * Math.PI);
      ctx.fillStyle = s.fill;
      ctx.fill();
    } else {
      s.points.forEach(([px, py], i) => { const [x, y] = map(px, py); if (i) ctx.lineTo(x, y); else ctx.moveTo(x, y); });
      if (s.shape === "polygon") { ctx.closePath(); ctx.fillStyle = s.fill; ctx.fill(); }
      else { ctx.strokeStyle = s.stroke; ctx.lineWidth = Math.max(1, s.width * map.scale); ctx.lineJoin = "round"; ctx.stroke(); }
    }
  }
}

function draw(state) {
  const kind = kinds[state.kind];
  const canvas = $("view");
  if (!kind || !canvas.getContext) return;
  const [x0, y0, x1, y1] = kind.view.bounds;
  const ratio = window.devicePixelRatio || 1;
  const width = canvas.clientWidth || 320;
  const height = Math.min(width * (y1 - y0) / (x1 - x0), window.innerHeight * 0.55);
  if (canvas.width !== Math.round(width * ratio) || canvas.height !== Math.round(height * ratio)) {
    canvas.width = Math.round(width * ratio);
    canvas.height = Math.round(height * ratio);
    canvas.style.height = `${height}px`;
  }
  const scale = Math.min(canvas.width / (x1 - x0), canvas.height / (y1 - y0));
  const left = (canvas.width - scale * (x1 - x0)) / 2;
  const map = (x, y) => [left + (x - x0) * scale, canvas.height - (y - y0) * scale];  // y up
  map.scale = scale;
  const ctx = canvas.getContext("2d");
  ctx.clearRect(0, 0, canvas.width, canvas.height);
  drawShapes(ctx, kind.view.scenery, map);
  drawShapes(ctx, state.drawing || [], map);
  $("caption").textContent = `${kind.title}, seen from ${kind.view.viewpoint}: ${state.caption || ""}`;
}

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
  if (!state.kind) return;  // a message that is not a world's state (the world gone)
  lastState = state;
  if (built !== state.kind && kinds[state.kind]) buildControls(kinds[state.kind]);
  $("mode").textContent = `mode: ${state.mode}${state.paused ? " (paused)" : ""}`;
  $("mode").dataset.mode = state.mode;
  $("autonomy").textContent = `autonomy: ${state.mode === "autonomy" ? "on" : "off"}`;
  $("autonomy").classList.toggle("on", state.mode === "autonomy");
  $("pause").textContent = state.paused ? "resume" : "pause";
  $("state").textContent = `step ${state.step}: ${state.caption}${state.done ? " (done)" : ""}, `
    + `agents ${JSON.stringify(state.agents)}; applied ${JSON.stringify(state.actions)}`;
  draw(state);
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
window.addEventListener("resize", () => { if (lastState) draw(lastState); });

async function start() {
  kinds = Object.fromEntries((await api("/api/kinds")).map((k) => [k.kind, k]));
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
  const first = worlds.find((w) => w.id === wanted) || worlds.find((w) => w.realtime) || worlds[0];
  if (wanted && !worlds.some((w) => w.id === wanted)) $("state").textContent = `there is no world ${wanted}`;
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
