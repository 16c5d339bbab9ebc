// The drive page: a live tutor's controls, streamed to the world's WebSocket, and the world drawn from
// its kind's declaration.
//
// Everything kind-specific comes from GET /api/kinds: each learner's control (an "amount", a number in
// [low, high], becomes a pad, a gamepad axis and two keys; a "choice", a few actions, becomes buttons,
// keys, gamepad buttons and an axis), its rest value, the view (bounds, fixed scenery) over which the
// state's "drawing" is drawn, and for a differential drive ("arcade": its left and right learners) an
// arcade mode: one stick, one pad or the arrow keys give forward and turn, mixed into the two wheels.
// A new kind of world needs nothing here.
//
// Intent, not presence: the page sends what is *held* (a pad pressed, a key down, a stick out of its
// deadzone, a button), a control held at rest included (Space holds every control at rest: a stop);
// nothing held is sent as `null`, an idle tutor. It sends SEND_HZ times a second while connected: the
// server counts 0.5 s of silence as hands off. Keys ramp while held (from RAMP_START to full in RAMP_S),
// Shift halves them. The first page holding a control tutors the world; the others are told, and can
// take over.
"use strict";

const SEND_HZ = 30;
const DEADZONE = 0.15;
const RAMP_START = 0.25;   // a tap moves a little...
const RAMP_S = 0.8;        // ... a key held reaches full speed in this time
const TURN = 0.6;          // arcade: a full turn's share of a wheel's range (aiming needs a slow turn)
const STOP_KEY = " ";
const STOP_BUTTON = 1;     // the standard mapping's right face button (B, circle): every control at rest
const params = new URLSearchParams(location.search);
const token = params.get("token");
const embedded = params.get("embedded") === "1";
const view = params.get("view");  // in the teaching UI's frame: the tab whose choice of world this page follows

const $ = (id) => document.getElementById(id);
let kinds = {};            // kind -> its declaration
let built = null;          // the kind whose controls are on the page
let pads = {};             // learner -> { value, pointer, control }
let stick = null;          // the arcade pad: { x, y, pointer }
let held = {};             // learner -> the action of a button held down
const keys = new Map();    // key -> when it went down (ms)
let shift = false;
let lastState = null;
let ws = null;
let worldId = null;
let me = null;             // this connection's name, as the server calls it
let sent = 0;
let lastSent = null;
let ignored = null;        // the server's last word that this page's input is not used
let takeOver = false;
let shownAt = null;        // when this page first showed the world it is on (ms since the epoch)
// Kept in the browser where it may (a third-party frame, as in the viser panel, may be refused storage).
function stored(key, value = undefined) {
  try {
    if (value === undefined) return localStorage.getItem(key);
    localStorage.setItem(key, value);
  } catch (err) { /* not kept: the page works the same */ }
  return value;
}
// A mouse holds one pad at a time, so on a screen without touch one stick drives both wheels (arcade);
// on a touch screen two thumbs hold a pad each (a control per wheel). The choice made is kept.
const MOUSE_ONLY = matchMedia("(pointer: fine)").matches && !matchMedia("(any-pointer: coarse)").matches;
let driveMode = stored("alex-drive-mode") || (MOUSE_ONLY ? "arcade" : "tank");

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
  v = Math.max(-1, Math.min(1, v));
  const raw = v >= 0 ? c.rest + v * (c.high - c.rest) : c.rest + v * (c.rest - c.low);
  const q = quantum(c);
  return Math.round(raw / q) * q === 0 ? 0 : Number((Math.round(raw / q) * q).toFixed(6));
}

function positionOf(c, value) {
  return value >= c.rest ? (value - c.rest) / ((c.high - c.rest) || 1) : -(c.rest - value) / ((c.rest - c.low) || 1);
}

// Arcade: forward and turn in [-1, 1] as the two wheels' positions (turning right: the left wheel faster).
function mix(forward, turn) {
  let l = forward + TURN * turn;
  let r = forward - TURN * turn;
  const m = Math.max(1, Math.abs(l), Math.abs(r));
  return [l / m, r / m];
}

function arcadeOn(kind) { return !!kind.arcade && driveMode === "arcade"; }

function wheels(kind, forward, turn) {
  const [l, r] = mix(forward, turn);
  const [ln, rn] = kind.arcade;
  return { [ln]: amountOf(kind.controls[ln], l), [rn]: amountOf(kind.controls[rn], r) };
}

// -- inputs: each gives the actions of the controls it holds (null: it holds none) --------------------------

function deadzone(v) { return Math.abs(v) < DEADZONE ? 0 : v; }

function gamepad() {
  const all = navigator.getGamepads ? navigator.getGamepads() : [];
  for (const g of all) if (g && g.connected !== false && g.axes && g.axes.length >= 2) return g;
  return null;
}

function fromPointers(kind) {
  const tutor = {};
  if (stick && stick.pointer !== null) Object.assign(tutor, wheels(kind, stick.y, stick.x));
  for (const [name, pad] of Object.entries(pads)) if (pad.pointer !== null) tutor[name] = pad.value;
  for (const [name, action] of Object.entries(held)) tutor[name] = action;
  return Object.keys(tutor).length ? tutor : null;
}

function fromGamepad(kind) {
  const g = gamepad();
  if (!g) return null;
  const pressed = (i) => i >= 0 && g.buttons && g.buttons[i] && g.buttons[i].pressed;
  if (pressed(STOP_BUTTON)) return { ...kind.rest };
  const tutor = {};
  if (arcadeOn(kind)) {  // the left stick: up is forward, right turns right
    const forward = -deadzone(g.axes[1] || 0);
    const turn = deadzone(g.axes[0] || 0);
    if (forward || turn) Object.assign(tutor, wheels(kind, forward, turn));
  }
  for (const [name, c] of Object.entries(kind.controls)) {
    if (name in tutor) continue;
    const axis = c.axis === null || c.axis === undefined ? 0 : deadzone(g.axes[c.axis] || 0);
    if (c.type === "amount") {
      if (!arcadeOn(kind) && axis !== 0) tutor[name] = amountOf(c, c.invert ? -axis : axis);
    } else {
      const b = (c.buttons || []).findIndex(pressed);
      if (b >= 0) tutor[name] = c.actions[b];
      else if (c.axis !== null && axis !== 0) tutor[name] = axis < 0 ? c.actions[0] : c.actions[c.actions.length - 1];
    }
  }
  return Object.keys(tutor).length ? tutor : null;
}

// How far a key held since `t0` has ramped (Shift: half).
function ramp(t0, now) { return Math.min(1, RAMP_START + (now - t0) / 1000 / RAMP_S) * (shift ? 0.5 : 1); }

function axisOf(low, high, now) {
  const a = keys.has(high) ? ramp(keys.get(high), now) : 0;
  const b = keys.has(low) ? ramp(keys.get(low), now) : 0;
  return a - b;
}

function fromKeyboard(kind) {
  if (keys.has(STOP_KEY)) return { ...kind.rest };
  const now = performance.now();
  const tutor = {};
  if (arcadeOn(kind)) {
    const forward = axisOf("arrowdown", "arrowup", now);
    const turn = axisOf("arrowleft", "arrowright", now);
    if (["arrowup", "arrowdown", "arrowleft", "arrowright"].some((k) => keys.has(k))) {
      Object.assign(tutor, wheels(kind, forward, turn));
    }
  }
  for (const [name, c] of Object.entries(kind.controls)) {
    if (name in tutor) continue;
    if (c.type === "amount") {
      if (c.keys.length !== 2 || !(keys.has(c.keys[0]) || keys.has(c.keys[1]))) continue;
      tutor[name] = amountOf(c, axisOf(c.keys[0], c.keys[1], now));
    } else {
      const i = c.keys.findIndex((k) => k && keys.has(k));
      if (i >= 0) tutor[name] = c.actions[i];
    }
  }
  return Object.keys(tutor).length ? tutor : null;
}

function currentInput() {
  const kind = lastState && kinds[lastState.kind];
  if (!kind) return { source: "none", tutor: null };
  for (const [source, read] of [["pads", fromPointers], ["gamepad", fromGamepad], ["keyboard", fromKeyboard]]) {
    const tutor = read(kind);
    if (tutor) {
      const label = source === "pads" && Object.keys(held).length ? "buttons" : source;
      return { source: arcadeOn(kind) && label !== "buttons" ? `${label}, arcade` : label, tutor };
    }
  }
  return { source: "none", tutor: null };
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

// One pointer holds a control from pointerdown to pointerup: captured, so a drag may leave the pad.
function capture(el, onDown, onMove, onUp) {
  let pointer = null;
  el.addEventListener("pointerdown", (e) => {
    if (pointer !== null) return;
    pointer = e.pointerId;
    el.setPointerCapture(e.pointerId);
    el.classList.add("active");
    onDown(e);
    e.preventDefault();
  });
  el.addEventListener("pointermove", (e) => { if (e.pointerId === pointer) onMove(e); });
  const release = (e) => {
    if (e.pointerId !== pointer) return;
    pointer = null;
    el.classList.remove("active");
    onUp(e);
  };
  for (const type of ["pointerup", "pointercancel", "lostpointercapture"]) el.addEventListener(type, release);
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
  capture(el, (e) => { pads[name].pointer = e.pointerId; setPad(name, padValue(name, e)); },
    (e) => setPad(name, padValue(name, e)),
    () => { pads[name].pointer = null; setPad(name, c.rest); });  // springs back to rest
}

function addStick(box, kind) {
  const el = document.createElement("div");
  el.className = "pad stick";
  el.id = "pad-arcade";
  el.setAttribute("touch-action", "none");
  el.innerHTML = `<div class="track"></div><div class="track across"></div><div class="knob"></div>`
    + `<div class="label">forward / turn <output>–</output></div>`;
  box.appendChild(el);
  stick = { x: 0, y: 0, pointer: null };
  const place = (e) => {
    const rect = el.getBoundingClientRect();
    const reach = rect.width / 2 - 32;
    stick.x = Math.max(-1, Math.min(1, (e.clientX - rect.left - rect.width / 2) / reach));
    stick.y = Math.max(-1, Math.min(1, -(e.clientY - rect.top - rect.height / 2) / reach));
    el.querySelector(".knob").style.transform = `translate(${stick.x * reach}px, ${-stick.y * reach}px)`;
    const w = wheels(kind, stick.y, stick.x);
    el.querySelector("output").textContent = kind.arcade.map((n) => w[n]).join(" / ");
  };
  capture(el, (e) => { stick.pointer = e.pointerId; place(e); }, place, () => {
    stick.pointer = null;
    stick.x = stick.y = 0;
    el.querySelector(".knob").style.transform = "";
    el.querySelector("output").textContent = "–";
  });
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
    capture(b, () => { held[name] = action; b.classList.add("pressed"); }, () => {},
      () => { delete held[name]; b.classList.remove("pressed"); });
    group.appendChild(b);
  });
  box.appendChild(group);
}

function keyName(k) {
  return { arrowleft: "←", arrowright: "→", arrowup: "↑", arrowdown: "↓", " ": "Space" }[k] || k.toUpperCase();
}

function buildControls(kind) {
  const box = $("controls");
  box.innerHTML = "";
  box.dataset.kind = kind.kind;
  box.dataset.drive = arcadeOn(kind) ? "arcade" : "tank";
  pads = {};
  held = {};
  stick = null;
  $("drive-mode").hidden = !kind.arcade;
  $("drive-mode").textContent = arcadeOn(kind) ? "mode: arcade (one stick)" : "mode: one control per wheel";
  const help = [];
  if (arcadeOn(kind)) {
    addStick(box, kind);
    help.push("↑ ↓ forward and back, ← → turn");
  }
  for (const [name, c] of Object.entries(kind.controls)) {
    if (c.type === "amount") {
      if (arcadeOn(kind) && kind.arcade.includes(name)) continue;
      addPad(box, name, c);
      if (c.keys.length === 2) help.push(`${c.label}: ${keyName(c.keys[1])} / ${keyName(c.keys[0])}`);
    } else {
      addButtons(box, name, c);
      const k = c.labels.map((l, i) => (c.keys[i] ? `${l} (${keyName(c.keys[i])})` : null)).filter(Boolean);
      if (k.length) help.push(`${name}: ${k.join(", ")}`);
    }
  }
  $("help").textContent = `Hold a control to teach; let go and the tutor is idle. Pads: press and drag with `
    + `mouse, finger or pen (a pad pressed at its centre holds it at rest). Keyboard: ${help.join("; ")}; `
    + `keys ramp up while held, Shift for half speed, Space holds everything at rest (stop). Gamepad: the `
    + `standard mapping${kind.arcade ? ", left stick in arcade mode, both sticks per wheel" : ""}; B holds `
    + `everything at rest.`;
  built = `${kind.kind}/${box.dataset.drive}`;
}

const boundKeys = () => new Set([STOP_KEY, "arrowup", "arrowdown", "arrowleft", "arrowright",
  ...Object.values(kinds).flatMap((k) => Object.values(k.controls).flatMap((c) => c.keys))]);

window.addEventListener("keydown", (e) => {
  shift = e.shiftKey;
  const k = e.key.toLowerCase();
  if (e.target && e.target.tagName === "SELECT") return;
  if (boundKeys().has(k)) {
    if (!keys.has(k)) keys.set(k, performance.now());
    e.preventDefault();
  }
});
window.addEventListener("keyup", (e) => { shift = e.shiftKey; keys.delete(e.key.toLowerCase()); });
window.addEventListener("blur", () => { keys.clear(); shift = false; });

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
  // In the teaching UI's panel the scene beside it shows the world: drawing it twice, 20 times a second,
  // only slowed a browser without a GPU.
  if (!kind || !canvas.getContext || embedded) return;
  const [x0, y0, x1, y1] = kind.view.bounds;
  const ratio = window.devicePixelRatio || 1;
  const width = canvas.clientWidth || 320;
  const height = Math.min(width * (y1 - y0) / (x1 - x0), window.innerHeight * (window.innerWidth >= 900 ? 0.8 : 0.5));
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

// -- who tutors, and what the world does --------------------------------------------------------------------

function showTutoring(state) {
  const t = state.tutor;
  const badge = $("tutor");
  const mine = t && t.by === me;
  badge.dataset.state = !t ? "free" : mine ? "you" : "other";
  badge.textContent = !t ? "nobody is tutoring: hold a control to teach"
    : mine ? `you are tutoring (${t.source || "input"})${t.holding ? "" : ", hands off"}`
      : `${t.by} is tutoring (${t.source || "input"}): your input is not used`;
  $("take").hidden = !t || mine;
  const banner = [];
  if (state.paused_after_restart) banner.push("Paused after restart (it was left in autonomy): press resume to go on.");
  if (state.waiting) banner.push("Waiting for you: hold a control to demonstrate, or switch autonomy on.");
  if (state.mode === "autonomy" && (state.unsure || []).length) {
    banner.push(`ALEX does not know what to do here (${state.unsure.join(", ")}): show it.`);
  }
  // Shown or not, it keeps its place: the controls must not move under a finger when it comes and goes.
  $("banner").textContent = banner.join(" ") || "–";
  $("banner").dataset.shown = String(banner.length > 0);
  $("banner").dataset.unsure = String(state.mode === "autonomy" && (state.unsure || []).length > 0);
  const recording = !state.paused && !state.done && !state.waiting;
  $("rec").dataset.on = String(recording);
  $("rec").textContent = recording ? `● recording episode ${state.episode}` : `episode ${state.episode}`;
  showDevices(state.devices);
}

// A world whose learners are devices on a broker: are they all there?
function showDevices(d) {
  const badge = $("devices");
  badge.hidden = !d;
  if (!d) return;
  const off = Object.keys(d.online).filter((n) => !d.online[n]);
  const late = Object.values(d.late).reduce((a, b) => a + b, 0);
  badge.dataset.ok = String(d.connected && off.length === 0);
  badge.textContent = !d.connected ? "devices: the broker is away"
    : off.length ? `devices: ${off.join(", ")} offline` : `devices: all online (${late} late)`;
}

function showFocus() {
  const ready = document.hasFocus();
  $("keys").dataset.ready = String(ready);
  $("keys").textContent = ready ? "keyboard: ready" : "keyboard: click this page to drive with keys";
}

// -- the connection --------------------------------------------------------------------------------------

function connect(id) {
  if (ws) { ws.onclose = null; ws.close(); }
  worldId = id;
  lastState = null;
  me = null;
  const url = `${location.protocol === "https:" ? "wss" : "ws"}://${location.host}/api/worlds/${encodeURIComponent(id)}/live`
    + (token ? `?token=${encodeURIComponent(token)}` : "");
  ws = new WebSocket(url);
  $("connection").dataset.state = "connecting";
  $("connection").textContent = "connecting";
  ws.onopen = () => { $("connection").dataset.state = "open"; $("connection").textContent = "connected"; };
  ws.onmessage = (e) => {
    const msg = JSON.parse(e.data);
    if (msg.error) { $("state").textContent = `refused: ${msg.error}`; return; }
    if (msg.ignored) { ignored = msg.ignored; return; }
    if (msg.you) me = msg.you;
    showState(msg);
  };
  ws.onclose = () => {
    $("connection").dataset.state = "closed";
    $("connection").textContent = "disconnected";
    // What the last state said no longer holds: nobody's input reaches the world from here, nothing is
    // recorded for this page (the server frees the controls of a connection that drops).
    $("tutor").dataset.state = "unknown";
    $("tutor").textContent = "not connected: your input does not reach the world";
    $("take").hidden = true;
    $("rec").dataset.on = "false";
    $("rec").textContent = "not recording (disconnected)";
    setTimeout(() => { if (worldId === id) connect(id); }, 1000);
  };
}

function showState(state) {
  if (!state.kind) return;  // a message that is not a world's state (the world gone)
  if (state.id && state.id !== worldId) return;  // the world this page has just left
  lastState = state;
  if (document.body.dataset.world !== state.id) shownAt = Date.now();
  document.body.dataset.world = state.id;
  const kind = kinds[state.kind];
  if (kind && built !== `${state.kind}/${arcadeOn(kind) ? "arcade" : "tank"}`) buildControls(kind);
  $("mode").textContent = `mode: ${state.mode}${state.paused_after_restart ? " (paused after restart: resume to go on)"
    : state.paused ? " (paused)" : ""}`;
  $("mode").dataset.mode = state.mode;
  $("autonomy").textContent = `autonomy: ${state.mode === "autonomy" ? "on" : "off"}`;
  $("autonomy").classList.toggle("on", state.mode === "autonomy");
  $("pause").textContent = state.paused ? "resume" : "pause";
  $("state").textContent = `step ${state.step}: ${state.caption}${state.done ? " (done)" : ""}, `
    + `agents ${JSON.stringify(state.agents)}; applied ${JSON.stringify(state.actions)}`;
  showTutoring(state);
  draw(state);
}

function send() {
  const input = currentInput();
  $("input").textContent = `input: ${input.source}`;
  showFocus();
  if (!ws || ws.readyState !== WebSocket.OPEN || !lastState) return;
  const message = { tutor: input.tutor };
  if (input.tutor) message.source = input.source;
  if (takeOver) { message.take = true; takeOver = false; }
  ws.send(JSON.stringify(message));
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
$("take").addEventListener("click", () => { takeOver = true; ignored = null; });
$("drive-mode").addEventListener("click", () => {
  driveMode = driveMode === "arcade" ? "tank" : "arcade";
  stored("alex-drive-mode", driveMode);
  if (lastState && kinds[lastState.kind]) buildControls(kinds[lastState.kind]);
});
// Buttons never keep the keyboard's focus from the drive keys (Space would click them).
for (const b of document.querySelectorAll("button")) b.addEventListener("keydown", (e) => { if (e.key === " ") e.preventDefault(); });
window.addEventListener("resize", () => { if (lastState) draw(lastState); });

async function start() {
  if (embedded) document.body.classList.add("embedded");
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
  if (view) follow(view);
}

// In the teaching UI's frame: the tab's choice of world, pushed by the server as it changes; this page
// moves its connection there at once (a new page per choice took seconds, the keys still on the old world).
function follow(name) {
  const url = `${location.protocol === "https:" ? "wss" : "ws"}://${location.host}/api/views/${encodeURIComponent(name)}/live`
    + (token ? `?token=${encodeURIComponent(token)}` : "");
  const socket = new WebSocket(url);
  socket.onmessage = (e) => {
    const { world } = JSON.parse(e.data);
    if (!world || world === worldId) return;
    const select = $("world");
    if (![...select.options].some((o) => o.value === world)) {  // a world made since the page was
      const o = document.createElement("option");
      o.value = o.textContent = world;
      select.appendChild(o);
    }
    select.value = world;
    connect(world);
  };
  socket.onclose = (e) => {
    if (e.code === 4404 || e.code === 4401) return;  // the tab is gone (or never was): nothing to follow
    setTimeout(() => follow(name), 1000);
  };
}
start().catch((err) => { $("state").textContent = `cannot list the worlds: ${err.message}`; });

// For tests and the curious: what the page would send now, and what it last heard.
window.drive = {
  current: currentInput,
  state: () => lastState,
  sent: () => sent,
  lastSent: () => lastSent,
  me: () => me,
  ignored: () => ignored,
  connected: () => !!ws && ws.readyState === WebSocket.OPEN,
  shownAt: () => shownAt,
};
