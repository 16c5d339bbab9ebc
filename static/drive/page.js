// What every module of the drive page shares: the page's address (its world, token, whether it is embedded
// in the teaching UI), the state it last heard, the REST helper.
"use strict";

export const params = new URLSearchParams(location.search);
export const token = params.get("token");
export const embedded = params.get("embedded") === "1";
/** In the teaching UI's frame: the tab whose choice of world this page follows (`WS /api/views/{view}/live`). */
export const view = params.get("view");

export const $ = (id) => document.getElementById(id);

/** An input default, overridden by the page's address (`?ramp=0.8&turn=0.5`): how the inputs' defaults
 * were studied (bench/browser_teaching.py --tuning), and a way to try another. */
export function tuning(name, fallback) {
  const v = params.get(name);
  if (v === null || v === "") return fallback;
  const n = Number(v);
  return Number.isFinite(n) ? n : fallback;
}

// Kept in the browser where it may (a third-party frame, as in the viser panel, may be refused storage).
export function stored(key, value = undefined) {
  try {
    if (value === undefined) return localStorage.getItem(key);
    localStorage.setItem(key, value);
  } catch (err) { /* not kept: the page works the same */ }
  return value;
}

// A mouse holds one pad at a time, so on a screen without touch one stick drives both wheels (arcade);
// on a touch screen two thumbs hold a pad each (a control per wheel). The choice made is kept.
const MOUSE_ONLY = matchMedia("(pointer: fine)").matches && !matchMedia("(any-pointer: coarse)").matches;

/** The page's own state: what the modules read and the connection writes. */
export const page = {
  kinds: {},              // kind -> its declaration (GET /api/kinds)
  lastState: null,        // the world's state last pushed
  worldId: null,          // the world this page is connected to
  me: null,               // this connection's name, as the server calls it
  ignored: null,          // the server's last word that this page's input is not used
  takeOver: false,        // the next message asks for the controls
  shownAt: null,          // when this page first showed the world it is on (ms since the epoch)
  sent: 0,
  lastSent: null,
  drawnStep: null,        // the step of the last state drawn, and when it was first drawn (performance.now())
  drawnAt: 0,
  reaction: stored("alex-reaction-ms") || null,  // the reaction time its person set (ms, a string); null: estimated
  driveMode: stored("alex-drive-mode") || (MOUSE_ONLY ? "arcade" : "tank"),
};

export function kindNow() { return page.lastState && page.kinds[page.lastState.kind]; }

export function socketUrl(path) {
  return `${location.protocol === "https:" ? "wss" : "ws"}://${location.host}${path}`
    + (token ? `?token=${encodeURIComponent(token)}` : "");
}

export async function api(path, method = "GET", body = undefined) {
  const headers = { "content-type": "application/json" };
  if (token) headers.authorization = `Bearer ${token}`;
  const r = await fetch(path, { method, headers, body: body === undefined ? undefined : JSON.stringify(body) });
  const data = r.status === 204 ? null : await r.json();
  if (!r.ok) throw new Error(data && data.detail ? data.detail : `HTTP ${r.status}`);
  return data;
}
