// The badges and the banner: the connection, the mode, who tutors, whether the world records, its devices,
// whether the page has the keyboard, and what the world needs of its tutor now.
"use strict";

import { $, embedded, page } from "./page.js";

export function showTutoring(state) {
  const t = state.tutor;
  const badge = $("tutor");
  const mine = t && t.by === page.me;
  badge.dataset.state = !t ? "free" : mine ? "you" : "other";
  // How late this page's person answers what it shows, as their commands are learnt (estimated, or set).
  const late = mine && typeof t.reaction_ms === "number"
    ? `; you answer about ${t.reaction_ms} ms late${t.reaction_set ? " (as set)" : ""}` : "";
  badge.textContent = !t ? "nobody is tutoring: hold a control to teach"
    : mine ? `you are tutoring (${t.source || "input"}${late})${t.holding ? "" : ", hands off"}`
      : `${t.by} is tutoring (${t.source || "input"}): your input is not used`;
  $("take").hidden = !t || mine;
  const banner = [];
  // In the teaching UI's panel this page's own commands are the panel's (Pause, Reset): it names those.
  const resume = embedded ? "untick Pause in the Teach tab" : "press resume";
  const reset = embedded ? "press Reset in the Teach tab" : "press reset";
  if (state.paused_after_restart) banner.push(`Paused after restart (it was left in autonomy): ${resume} to go on.`);
  if (state.done) banner.push(`The episode is over (${state.caption}): ${reset} to go on.`);
  else if (state.waiting) banner.push("Waiting for you: hold a control to demonstrate, or switch autonomy on.");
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

export function showMode(state) {
  $("mode").textContent = `mode: ${state.mode}${state.paused_after_restart
    ? ` (paused after restart: ${embedded ? "untick Pause" : "resume"} to go on)`
    : state.paused ? " (paused)" : ""}`;
  $("mode").dataset.mode = state.mode;
  $("autonomy").textContent = `autonomy: ${state.mode === "autonomy" ? "on" : "off"}`;
  $("autonomy").classList.toggle("on", state.mode === "autonomy");
  $("pause").textContent = state.paused ? "resume" : "pause";
}

export function showFocus() {
  const ready = document.hasFocus();
  if ($("keys").dataset.ready === String(ready)) return;
  $("keys").dataset.ready = String(ready);
  $("keys").textContent = ready ? "keyboard: ready" : "keyboard: click this page to drive with keys";
}

export function showConnecting() {
  $("connection").dataset.state = "connecting";
  $("connection").textContent = "connecting";
}

export function showConnected() {
  $("connection").dataset.state = "open";
  $("connection").textContent = "connected";
}

// What the last state said no longer holds: nobody's input reaches the world from here, nothing is
// recorded for this page (the server frees the controls of a connection that drops).
export function showDisconnected() {
  $("connection").dataset.state = "closed";
  $("connection").textContent = "disconnected";
  $("tutor").dataset.state = "unknown";
  $("tutor").textContent = "not connected: your input does not reach the world";
  $("take").hidden = true;
  $("rec").dataset.on = "false";
  $("rec").textContent = "not recording (disconnected)";
}
