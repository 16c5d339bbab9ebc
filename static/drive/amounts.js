// An amount's values (a number in [low, high] with a rest value) from a position in [-1, 1], and the arcade
// mix of forward and turn into a differential drive's two wheels.
//
// What is sent is what the learner is to learn: a value on the control's grid (its `resolution`, the
// learner's tolerance: 20 % for the rover's wheels), so that a person who holds one command teaches one
// action. A stick or a pad held by a hand is never still: `settle` keeps the value it gave until the hand
// moves past three quarters of a step from it, so a held hand does not flicker between two neighbours.
"use strict";

import { page, tuning } from "./page.js";

export const DEADZONE = tuning("deadzone", 0.15);
export const TURN = tuning("turn", 0.6);  // arcade: a full turn's share of a wheel's range (aiming needs a slow turn)
const HYSTERESIS = 0.75;

export function deadzone(v) { return Math.abs(v) < DEADZONE ? 0 : v; }

function quantum(c) {
  const q = tuning("quantum", null);
  if (q !== null) return q > 0 ? q : (c.high - c.low) / 200;
  return c.resolution > 0 ? c.resolution : (c.high - c.low) / 200;
}

function raw(c, v) {
  v = Math.max(-1, Math.min(1, v));
  return v >= 0 ? c.rest + v * (c.high - c.rest) : c.rest + v * (c.rest - c.low);
}

// The grid's nearest value to `x`, halves away from rest (so that -50 and 50 are 60 apart from rest alike).
function onGrid(c, x) {
  const q = quantum(c);
  const d = x - c.rest;
  const g = Math.sign(d) * Math.round(Math.abs(d) / q) * q + c.rest;
  const v = Math.max(c.low, Math.min(c.high, g));
  return v === 0 ? 0 : Number(v.toFixed(6));
}

// A stick or pad position in [-1, 1] as the control's value on its grid: 0 is rest, 1 the high end, -1 the low end.
export function amountOf(c, v) { return onGrid(c, raw(c, v)); }

const settled = new Map();  // control key -> the value it last gave

/** As `amountOf`, for a hand's input that goes on (`key` names it: a pad, a wheel of the stick): the value
 * it gave last until the hand moves past HYSTERESIS of a step from it. */
export function settle(key, c, v) {
  const x = raw(c, v);
  const last = settled.get(key);
  if (last !== undefined && Math.abs(x - last) <= HYSTERESIS * quantum(c)) return last;
  const value = onGrid(c, x);
  settled.set(key, value);
  return value;
}

/** The hand let go of `key`: its next input starts afresh. */
export function release(key) { settled.delete(key); }

export function positionOf(c, value) {
  return value >= c.rest ? (value - c.rest) / ((c.high - c.rest) || 1) : -(c.rest - value) / ((c.rest - c.low) || 1);
}

// Arcade: forward and turn in [-1, 1] as the two wheels' positions (turning right: the left wheel faster).
export function mix(forward, turn) {
  const l = forward + TURN * turn;
  const r = forward - TURN * turn;
  const m = Math.max(1, Math.abs(l), Math.abs(r));
  return [l / m, r / m];
}

// The stick's place [turn, forward] for the wheels' positions `l`, `r` (the mix undone, within the stick).
export function unmix(l, r) {
  const clamp = (v) => Math.max(-1, Math.min(1, v));
  return [clamp((l - r) / (2 * TURN)), clamp((l + r) / 2)];
}

export function arcadeOn(kind) { return !!kind.arcade && page.driveMode === "arcade"; }

/** The two wheels' values for forward and turn; `held`: a hand's (settled, `settle`), not a key's. */
export function wheels(kind, forward, turn, held = false) {
  const [l, r] = mix(forward, turn);
  const [ln, rn] = kind.arcade;
  const value = (n, v) => (held ? settle(`arcade-${n}`, kind.controls[n], v) : amountOf(kind.controls[n], v));
  return { [ln]: value(ln, l), [rn]: value(rn, r) };
}
