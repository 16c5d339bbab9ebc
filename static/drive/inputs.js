// The inputs: each gives the actions of the controls it holds (null: it holds none). Pointers (pads, the
// stick, buttons), a gamepad in the standard mapping, the keyboard (a key held is its command at once;
// Shift halves it; Space holds every control at rest). The first that holds anything is the page's input.
//
// A key held is one action: what it means, at once, not a ramp through many values on the way there (a
// ramp made a held key teach a dozen different actions, and an agent for each; ?ramp=SECONDS brings one
// back, for a study). A hand's stick or pad is settled on the control's grid (amounts.js).
"use strict";

import { kindNow, page, tuning } from "./page.js";
import { amountOf, arcadeOn, deadzone, release, settle, wheels } from "./amounts.js";
import { held } from "./controls.js";

const RAMP_START = 0.25;            // with a ramp: a tap moves a little...
const RAMP_S = tuning("ramp", 0);   // ... a key held reaches full speed in this time (0: at once)
const STOP_KEY = " ";
const STOP_BUTTON = 1;     // the standard mapping's right face button (B, circle): every control at rest
const ARROWS = ["arrowup", "arrowdown", "arrowleft", "arrowright"];

const keys = new Map();    // key -> when it went down (ms)
let shift = false;

function gamepad() {
  const all = navigator.getGamepads ? navigator.getGamepads() : [];
  for (const g of all) if (g && g.connected !== false && g.axes && g.axes.length >= 2) return g;
  return null;
}

function fromPointers(kind) {
  const tutor = {};
  const stick = held.stick;
  if (stick && stick.pointer !== null) Object.assign(tutor, wheels(kind, stick.y, stick.x, true));
  for (const [name, pad] of Object.entries(held.pads)) if (pad.pointer !== null) tutor[name] = pad.value;
  for (const [name, action] of Object.entries(held.buttons)) tutor[name] = action;
  return Object.keys(tutor).length ? { tutor } : null;
}

function fromGamepad(kind) {
  const g = gamepad();
  if (!g) return null;
  const pressed = (i) => i >= 0 && g.buttons && g.buttons[i] && g.buttons[i].pressed;
  if (pressed(STOP_BUTTON)) return { tutor: { ...kind.rest }, stick: [0, 0] };
  const tutor = {};
  let stick = null;
  if (arcadeOn(kind)) {  // the left stick: up is forward, right turns right
    const forward = -deadzone(g.axes[1] || 0);
    const turn = deadzone(g.axes[0] || 0);
    if (forward || turn) {
      Object.assign(tutor, wheels(kind, forward, turn, true));
      stick = [turn, forward];
    } else {
      for (const n of kind.arcade) release(`arcade-${n}`);
    }
  }
  for (const [name, c] of Object.entries(kind.controls)) {
    if (name in tutor) continue;
    const axis = c.axis === null || c.axis === undefined ? 0 : deadzone(g.axes[c.axis] || 0);
    if (c.type === "amount") {
      if (!arcadeOn(kind) && axis !== 0) tutor[name] = settle(`axis-${name}`, c, c.invert ? -axis : axis);
      else release(`axis-${name}`);
    } else {
      const b = (c.buttons || []).findIndex(pressed);
      if (b >= 0) tutor[name] = c.actions[b];
      else if (c.axis !== null && axis !== 0) tutor[name] = axis < 0 ? c.actions[0] : c.actions[c.actions.length - 1];
    }
  }
  return Object.keys(tutor).length ? { tutor, stick } : null;
}

// How far a key held since `t0` drives (Shift: half): all the way at once, or along a ramp if one is asked for.
function ramp(t0, now) {
  const along = RAMP_S > 0 ? Math.min(1, RAMP_START + (now - t0) / 1000 / RAMP_S) : 1;
  return along * (shift ? 0.5 : 1);
}

function axisOf(low, high, now) {
  const a = keys.has(high) ? ramp(keys.get(high), now) : 0;
  const b = keys.has(low) ? ramp(keys.get(low), now) : 0;
  return a - b;
}

function fromKeyboard(kind) {
  if (keys.has(STOP_KEY)) return { tutor: { ...kind.rest }, stick: [0, 0] };
  const now = performance.now();
  const tutor = {};
  let stick = null;
  if (arcadeOn(kind) && ARROWS.some((k) => keys.has(k))) {
    const forward = axisOf("arrowdown", "arrowup", now);
    const turn = axisOf("arrowleft", "arrowright", now);
    Object.assign(tutor, wheels(kind, forward, turn));
    stick = [turn, forward];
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
  return Object.keys(tutor).length ? { tutor, stick } : null;
}

/** What the page holds now: `{source, tutor, stick}` (`stick`: the arcade stick's [turn, forward] the keys or
 * a gamepad give, for the page to show), `tutor` null when nothing is held. */
export function currentInput() {
  const kind = kindNow();
  if (!kind) return { source: "none", tutor: null, stick: null };
  for (const [source, read] of [["pads", fromPointers], ["gamepad", fromGamepad], ["keyboard", fromKeyboard]]) {
    const got = read(kind);
    if (got) {
      const label = source === "pads" && Object.keys(held.buttons).length ? "buttons" : source;
      return { source: arcadeOn(kind) && label !== "buttons" ? `${label}, arcade` : label, tutor: got.tutor,
        stick: got.stick || null };
    }
  }
  return { source: "none", tutor: null, stick: null };
}

const boundKeys = () => new Set([STOP_KEY, ...ARROWS,
  ...Object.values(page.kinds).flatMap((k) => Object.values(k.controls).flatMap((c) => c.keys))]);

/** The keys the page drives with, taken from the browser (and not scrolling it) while held. */
export function listenToKeys() {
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
}
