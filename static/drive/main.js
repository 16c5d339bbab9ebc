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
// server counts 0.5 s of silence as hands off. The first page holding a control tutors the world; the
// others are told, and can take over.
//
// The modules: page.js (what they share), amounts.js (values of a control), controls.js (the controls on
// the page), inputs.js (pointers, gamepad, keyboard), view.js (the world drawn), status.js (badges); this
// one connects them to the world.
"use strict";

import { $, api, embedded, kindNow, page, params, socketUrl, stored, view } from "./page.js";
import { arcadeOn } from "./amounts.js";
import { buildControls, builtFor, showInput } from "./controls.js";
import { currentInput, listenToKeys } from "./inputs.js";
import { draw } from "./view.js";
import { showConnected, showConnecting, showDisconnected, showFocus, showMode, showTutoring } from "./status.js";

const SEND_HZ = 30;
let ws = null;

function connect(id) {
  if (ws) { ws.onclose = null; ws.close(); }
  page.worldId = id;
  page.lastState = null;
  page.me = null;
  ws = new WebSocket(socketUrl(`/api/worlds/${encodeURIComponent(id)}/live`));
  showConnecting();
  ws.onopen = showConnected;
  ws.onmessage = (e) => {
    const msg = JSON.parse(e.data);
    if (msg.error) { $("state").textContent = `refused: ${msg.error}`; return; }
    if (msg.ignored) { page.ignored = msg.ignored; return; }
    if (msg.you) page.me = msg.you;
    showState(msg);
  };
  ws.onclose = () => {
    showDisconnected();
    setTimeout(() => { if (page.worldId === id) connect(id); }, 1000);
  };
}

function showState(state) {
  if (!state.kind) return;  // a message that is not a world's state (the world gone)
  if (state.id && state.id !== page.worldId) return;  // the world this page has just left
  page.lastState = state;
  if (state.step !== page.drawnStep) {  // a new frame: what a command from now on answers (with its age)
    page.drawnStep = state.step;
    page.drawnAt = performance.now();
  }
  if (document.body.dataset.world !== state.id) page.shownAt = Date.now();
  document.body.dataset.world = state.id;
  const kind = page.kinds[state.kind];
  if (kind && !builtFor(kind)) buildControls(kind);
  showMode(state);
  $("state").textContent = `step ${state.step}: ${state.caption}${state.done ? " (done)" : ""}, `
    + `agents ${JSON.stringify(state.agents)}; applied ${JSON.stringify(state.actions)}`;
  showTutoring(state);
  draw(state);
}

// What ALEX commands now, to show on the controls: the actions applied, when the world is in autonomy and
// moving (not waiting, paused or done) and this page holds nothing.
function alexCommands() {
  const s = page.lastState;
  return s && s.mode === "autonomy" && !s.paused && !s.done && !s.waiting ? s.actions : null;
}

function send() {
  const input = currentInput();
  const kind = kindNow();
  if (kind && builtFor(kind)) showInput(kind, input, input.tutor ? null : alexCommands());
  $("input").textContent = `input: ${input.source}`;
  showFocus();
  if (!ws || ws.readyState !== WebSocket.OPEN || !page.lastState) return;
  // What the command answers: the frame drawn last, and how long it has been on the screen (the server
  // learns the command with the frame its person was answering: app/ownership/reaction.py).
  const message = { tutor: input.tutor, seen: page.drawnStep, seen_ms: Math.round(performance.now() - page.drawnAt) };
  if (page.reaction !== null) message.reaction_ms = Number(page.reaction);
  if (input.tutor) message.source = input.source;
  if (page.takeOver) { message.take = true; page.takeOver = false; }
  ws.send(JSON.stringify(message));
  page.sent += 1;
  page.lastSent = input.tutor;
  $("sending").textContent = JSON.stringify(input.tutor);
}

// In the teaching UI's frame: the tab's choice of world, pushed by the server as it changes; this page
// moves its connection there at once (a new page per choice took seconds, the keys still on the old world).
function follow(name) {
  const socket = new WebSocket(socketUrl(`/api/views/${encodeURIComponent(name)}/live`));
  socket.onmessage = (e) => {
    const { world } = JSON.parse(e.data);
    if (!world || world === page.worldId) return;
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

// -- commands --------------------------------------------------------------------------------------------

async function command(fn) {
  try { showState(await fn()); } catch (err) { $("state").textContent = `refused: ${err.message}`; }
}

function listenToCommands() {
  const world = () => encodeURIComponent(page.worldId);
  $("autonomy").addEventListener("click", () => command(() => api(`/api/worlds/${world()}/mode`, "PUT",
    { mode: page.lastState && page.lastState.mode === "autonomy" ? "demonstration" : "autonomy" })));
  $("pause").addEventListener("click", () => command(() => api(`/api/worlds/${world()}/paused`, "PUT",
    { paused: !(page.lastState && page.lastState.paused) })));
  $("reset").addEventListener("click", () => command(() => api(`/api/worlds/${world()}/reset`, "POST", {})));
  $("take").addEventListener("click", () => { page.takeOver = true; page.ignored = null; });
  const reaction = $("reaction");
  reaction.value = page.reaction === null ? "auto" : page.reaction;
  reaction.addEventListener("change", () => {
    page.reaction = reaction.value === "auto" ? null : reaction.value;
    stored("alex-reaction-ms", page.reaction === null ? "" : page.reaction);
  });
  $("drive-mode").addEventListener("click", () => {
    page.driveMode = page.driveMode === "arcade" ? "tank" : "arcade";
    stored("alex-drive-mode", page.driveMode);
    const kind = kindNow();
    if (kind) buildControls(kind);
  });
  // Buttons never keep the keyboard's focus from the drive keys (Space would click them).
  for (const b of document.querySelectorAll("button")) {
    b.addEventListener("keydown", (e) => { if (e.key === " ") e.preventDefault(); });
  }
  window.addEventListener("resize", () => { if (page.lastState) draw(page.lastState); });
}

async function start() {
  if (embedded) document.body.classList.add("embedded");
  listenToKeys();
  listenToCommands();
  setInterval(send, 1000 / SEND_HZ);
  page.kinds = Object.fromEntries((await api("/api/kinds")).map((k) => [k.kind, k]));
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

// For tests and the curious: what the page would send now, and what it last heard.
window.drive = {
  current: () => { const { source, tutor } = currentInput(); return { source, tutor }; },
  state: () => page.lastState,
  sent: () => page.sent,
  lastSent: () => page.lastSent,
  me: () => page.me,
  ignored: () => page.ignored,
  connected: () => !!ws && ws.readyState === WebSocket.OPEN,
  shownAt: () => page.shownAt,
  arcade: () => { const kind = kindNow(); return !!kind && arcadeOn(kind); },
};

start().catch((err) => { $("state").textContent = `cannot list the worlds: ${err.message}`; });
