// The world drawn from its kind's declaration: the view's bounds, its fixed scenery, and the state's
// "drawing" (2-D shapes in the world's own units, y up) over it.
"use strict";

import { $, embedded, page } from "./page.js";

/** The page's small-screen layout (drive.css: the stage is the screen), where the world takes the room left. */
const FIT = matchMedia("(max-width: 899px), (max-height: 560px)");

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

export function draw(state) {
  const kind = page.kinds[state.kind];
  const canvas = $("view");
  // In the teaching UI's panel the scene beside it shows the world: drawing it twice, 20 times a second,
  // only slowed a browser without a GPU.
  if (!kind || !canvas.getContext || embedded) return;
  const [x0, y0, x1, y1] = kind.view.bounds;
  const ratio = window.devicePixelRatio || 1;
  const width = canvas.clientWidth || 320;
  let height;
  if (FIT.matches) {  // a phone: the stage gives the world what its controls leave (drive.css)
    canvas.style.height = "";
    height = canvas.clientHeight || width;
  } else {
    height = Math.min(width * (y1 - y0) / (x1 - x0), window.innerHeight * 0.8);
    canvas.style.height = `${height}px`;
  }
  if (canvas.width !== Math.round(width * ratio) || canvas.height !== Math.round(height * ratio)) {
    canvas.width = Math.round(width * ratio);
    canvas.height = Math.round(height * ratio);
  }
  // The whole drawing in sight, centred: what moves in it (the rover) can never leave the view.
  const scale = Math.min(canvas.width / (x1 - x0), canvas.height / (y1 - y0));
  const left = (canvas.width - scale * (x1 - x0)) / 2;
  const bottom = (canvas.height - scale * (y1 - y0)) / 2;
  const map = (x, y) => [left + (x - x0) * scale, canvas.height - bottom - (y - y0) * scale];  // y up
  map.scale = scale;
  const ctx = canvas.getContext("2d");
  ctx.clearRect(0, 0, canvas.width, canvas.height);
  drawShapes(ctx, kind.view.scenery, map);
  drawShapes(ctx, state.drawing || [], map);
  // The world's name and viewpoint, then its figures: a phone's narrow caption shows the figures alone.
  const caption = $("caption");
  if (!caption.firstChild || caption.firstChild.className !== "title") {
    caption.replaceChildren(Object.assign(document.createElement("span"), {className: "title"}),
                            Object.assign(document.createElement("span"), {className: "figures"}));
  }
  caption.firstChild.textContent = `${kind.title}, seen from ${kind.view.viewpoint}: `;
  caption.lastChild.textContent = state.caption || "";
}
