// An amount's values (a number in [low, high] with a rest value) from a position in [-1, 1], and the arcade
// mix of forward and turn into a differential drive's two wheels.
"use strict";

import { page } from "./page.js";

export const DEADZONE = 0.15;
export const TURN = 0.6;  // arcade: a full turn's share of a wheel's range (aiming needs a slow turn)

export function deadzone(v) { return Math.abs(v) < DEADZONE ? 0 : v; }

function quantum(c) { return (c.high - c.low) / 200; }

// A stick or pad position in [-1, 1] as the control's value: 0 is rest, 1 the high end, -1 the low end.
export function amountOf(c, v) {
  v = Math.max(-1, Math.min(1, v));
  const raw = v >= 0 ? c.rest + v * (c.high - c.rest) : c.rest + v * (c.rest - c.low);
  const q = quantum(c);
  return Math.round(raw / q) * q === 0 ? 0 : Number((Math.round(raw / q) * q).toFixed(6));
}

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

export function arcadeOn(kind) { return !!kind.arcade && page.driveMode === "arcade"; }

export function wheels(kind, forward, turn) {
  const [l, r] = mix(forward, turn);
  const [ln, rn] = kind.arcade;
  return { [ln]: amountOf(kind.controls[ln], l), [rn]: amountOf(kind.controls[rn], r) };
}
