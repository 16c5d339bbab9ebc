// The controls on the page, built from the kind's declaration: a pad per amount, buttons per choice, one
// stick for a differential drive in arcade mode. What a pointer holds is read by inputs.js; what the keys
// or a gamepad hold is shown on the same controls (the stick's knob and the pads' follow them).
"use strict";

import { $, page } from "./page.js";
import { arcadeOn, positionOf, release, settle, unmix, wheels } from "./amounts.js";

const KNOB_PX = 32;  // half a knob: how far short of a pad's edge its centre stops

/** What the pointers hold now: pads by learner, the arcade stick, buttons held down. */
export const held = { pads: {}, stick: null, buttons: {}, built: null };

function setPad(name, value) {
  const pad = held.pads[name];
  const el = $(`pad-${name}`);
  if (el.dataset.shown === String(value)) return;  // drawn already (this runs 30 times a second)
  el.dataset.shown = String(value);
  const raw = positionOf(pad.control, value) * (pad.control.invert ? -1 : 1);  // as a stick's axis
  const travel = (pad.control.vertical ? el.clientHeight : el.clientWidth) / 2 - KNOB_PX;
  el.querySelector(".knob").style.transform = pad.control.vertical
    ? `translateY(${raw * travel}px)` : `translateX(${raw * travel}px)`;
  el.querySelector("output").textContent = String(value);
}

function padValue(name, e) {
  const pad = held.pads[name];
  const rect = $(`pad-${name}`).getBoundingClientRect();
  // Read as a stick's axis (down, right positive), then as the gamepad's: "invert" for the same sense.
  const raw = pad.control.vertical
    ? (e.clientY - rect.top - rect.height / 2) / (rect.height / 2 - KNOB_PX)
    : (e.clientX - rect.left - rect.width / 2) / (rect.width / 2 - KNOB_PX);
  const v = Math.max(-1, Math.min(1, raw)) * (pad.control.invert ? -1 : 1);
  return settle(`pad-${name}`, pad.control, v);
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
  held.pads[name] = { value: c.rest, pointer: null, control: c };
  const pad = held.pads[name];
  capture(el, (e) => { pad.pointer = e.pointerId; pad.value = padValue(name, e); setPad(name, pad.value); },
    (e) => { pad.value = padValue(name, e); setPad(name, pad.value); },
    () => { pad.pointer = null; pad.value = c.rest; release(`pad-${name}`); setPad(name, c.rest); });  // springs back
}

// The stick's knob at [x (turn), y (forward)], and its caption: the two wheels' commands it gives (`w`,
// `whose` drives: the page's own hand, or ALEX in autonomy).
function placeStick(kind, x, y, w = null, whose = "") {
  const el = $("pad-arcade");
  const shown = `${x},${y},${whose}`;
  if (el.dataset.shown === shown) return;
  el.dataset.shown = shown;
  el.dataset.alex = String(whose === "ALEX");
  const reach = el.clientWidth / 2 - KNOB_PX;
  el.querySelector(".knob").style.transform = x || y ? `translate(${x * reach}px, ${-y * reach}px)` : "";
  const wheel = w || wheels(kind, y, x);
  const [ln, rn] = kind.arcade;
  el.querySelector("output").textContent = x || y || whose
    ? `${whose ? `${whose}: ` : ""}${ln} ${wheel[ln]} %, ${rn} ${wheel[rn]} %` : "–";
}

function addStick(box, kind) {
  const el = document.createElement("div");
  el.className = "pad stick";
  el.id = "pad-arcade";
  el.setAttribute("touch-action", "none");
  el.innerHTML = `<div class="track"></div><div class="track across"></div><div class="knob"></div>`
    + `<div class="label">wheels <output>–</output></div>`;
  box.appendChild(el);
  held.stick = { x: 0, y: 0, pointer: null };
  const stick = held.stick;
  const place = (e) => {
    const rect = el.getBoundingClientRect();
    const reach = rect.width / 2 - KNOB_PX;
    stick.x = Math.max(-1, Math.min(1, (e.clientX - rect.left - rect.width / 2) / reach));
    stick.y = Math.max(-1, Math.min(1, -(e.clientY - rect.top - rect.height / 2) / reach));
    placeStick(kind, stick.x, stick.y);
  };
  capture(el, (e) => { stick.pointer = e.pointerId; place(e); }, place, () => {
    stick.pointer = null;
    stick.x = stick.y = 0;
    for (const n of kind.arcade) release(`arcade-${n}`);
    placeStick(kind, 0, 0);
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
    capture(b, () => { held.buttons[name] = action; b.classList.add("pressed"); }, () => {},
      () => { delete held.buttons[name]; b.classList.remove("pressed"); });
    group.appendChild(b);
  });
  box.appendChild(group);
}

function keyName(k) {
  return { arrowleft: "←", arrowright: "→", arrowup: "↑", arrowdown: "↓", " ": "Space" }[k] || k.toUpperCase();
}

/** Whether the controls on the page are the ones of `kind` in the current drive mode. */
export function builtFor(kind) { return held.built === `${kind.kind}/${arcadeOn(kind) ? "arcade" : "tank"}`; }

export function buildControls(kind) {
  const box = $("controls");
  box.innerHTML = "";
  box.dataset.kind = kind.kind;
  box.dataset.drive = arcadeOn(kind) ? "arcade" : "tank";
  held.pads = {};
  held.buttons = {};
  held.stick = null;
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
    + `a key held is its command at once, Shift for half speed, Space holds everything at rest (stop). `
    + `In autonomy the controls show what ALEX commands. Gamepad: the `
    + `standard mapping${kind.arcade ? ", left stick in arcade mode, both sticks per wheel" : ""}; B holds `
    + `everything at rest.`;
  held.built = `${kind.kind}/${box.dataset.drive}`;
}

/** What drives, shown on the controls no pointer holds: the keys' or a gamepad's input (the stick's knob at
 * its forward and turn, each pad's knob at its value, the buttons of the actions held pressed); with the
 * page's person's hands off in autonomy, what ALEX commands (`alex`: the actions applied); at rest else. */
export function showInput(kind, input, alex = null) {
  const fromPointer = input.source.startsWith("pads") || input.source === "buttons";
  const shown = input.tutor || alex;
  const whose = input.tutor ? "" : alex ? "ALEX" : "";
  document.getElementById("controls").dataset.alex = String(!!whose);
  if (held.stick && held.stick.pointer === null) {
    if (!input.tutor && alex && kind.arcade.every((n) => typeof alex[n] === "number")) {
      const c = kind.controls;
      const [x, y] = unmix(positionOf(c[kind.arcade[0]], alex[kind.arcade[0]]),
        positionOf(c[kind.arcade[1]], alex[kind.arcade[1]]));
      placeStick(kind, x, y, alex, whose);
    } else {
      const [x, y] = !fromPointer && input.stick ? input.stick : [0, 0];
      placeStick(kind, x, y, !fromPointer && input.tutor ? input.tutor : null);
    }
  }
  for (const [name, pad] of Object.entries(held.pads)) {
    if (pad.pointer !== null) continue;
    const value = (!fromPointer || !input.tutor) && shown && typeof shown[name] === "number" ? shown[name]
      : pad.control.rest;
    setPad(name, value);
    $(`pad-${name}`).dataset.alex = String(!input.tutor && !!alex);
  }
  for (const b of document.querySelectorAll("#controls button.action")) {
    if (b.dataset.learner in held.buttons) continue;
    const action = (!fromPointer || !input.tutor) && shown ? shown[b.dataset.learner] : undefined;
    b.classList.toggle("pressed", action !== undefined && action !== null && String(action) === b.dataset.action);
    b.dataset.alex = String(!input.tutor && !!alex && action !== undefined && String(action) === b.dataset.action);
  }
}
