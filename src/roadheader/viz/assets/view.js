"use strict";
const D = JSON.parse(document.getElementById("rh-data").textContent);
const n = D.n, P = D.pick_names.length;
const g3 = document.getElementById("g3"), ts = document.getElementById("ts");
const tooltip = document.getElementById("tooltip");
const UNITS = {H: "mm", theta1: "rad", l_Y: "mm", l_S: "mm", theta3: "rad", theta2: "deg", theta4: "deg"};
const view = {ready: false, frame: 0, frameCount: n, drawn: 0, picks: P};
window.rhView = view;
document.getElementById("note").textContent = D.note;
const slider = document.getElementById("slider"); slider.max = n - 1;

function pt(name, i) { const a = D.points[name]; return [a[3 * i], a[3 * i + 1], a[3 * i + 2]]; }
function axes(key, i) { const a = D[key]; const o = 9 * i;
  return [[a[o], a[o + 1], a[o + 2]], [a[o + 3], a[o + 4], a[o + 5]], [a[o + 6], a[o + 7], a[o + 8]]]; }
function pick(i, j) { const o = 3 * (i * P + j); return [D.picks[o], D.picks[o + 1], D.picks[o + 2]]; }
// the plot's axes X, Y, Z are the inertial axes D.plot_order (viz/face.py: right-handed, y up)
const [OX, OY, OZ] = D.plot_order;
function line(points) { const X = [], Y = [], Z = [];
  for (const p of points) { if (p === null) { X.push(null); Y.push(null); Z.push(null); }
    else { X.push(p[OX]); Y.push(p[OY]); Z.push(p[OZ]); } } return [X, Y, Z]; }
function add(a, b, s) { return [a[0] + s * b[0], a[1] + s * b[1], a[2] + s * b[2]]; }

function machine(i) {
  const [tx, , tz] = axes("turntable_axes", i), o1 = pt("O1", i), turn = [];
  for (let k = 0; k <= 36; k++) { const a = 2 * Math.PI * k / 36;
    turn.push(add(add(o1, tx, D.turntable_radius * Math.cos(a)), tz, D.turntable_radius * Math.sin(a))); }
  turn.push(null, o1, pt("O2", i), null, o1, pt("O4", i));
  const [bx, by, bz] = axes("boom_axes", i), o3 = pt("O3", i), rings = [];
  for (let r = 0; r < D.rings.length / 2; r++) {
    const rad = D.rings[2 * r], z = D.rings[2 * r + 1], c = add(o3, bz, z);
    for (let k = 0; k <= 24; k++) { const a = 2 * Math.PI * k / 24;
      rings.push(add(add(c, bx, rad * Math.cos(a)), by, rad * Math.sin(a))); }
    rings.push(null); }
  const picks = []; for (let j = 0; j < P; j++) picks.push(pick(i, j));
  return [line(turn), line([pt("O2", i), pt("O6", i)]), line([pt("O6", i), pt("O7", i), o3]),
          line([pt("O4", i), pt("barrel_end", i)]), line([pt("rod_start", i), pt("O5", i)]), line(rings), line(picks)];
}
const NAMES = ["turntable", "boom", "slip sleeve", "lift cylinder barrel", "lift cylinder rod", "cutting head", "picks"];
const STYLE = [{color: "#555", width: 4}, {color: "#d98c1f", width: 12}, {color: "#3b7dd8", width: 8},
               {color: "#444", width: 14}, {color: "#aaa", width: 6}, {color: "#8a5a2b", width: 3}];
const speedAt = i => D.speed.slice(i * P, (i + 1) * P);
let vmin = Infinity, vmax = -Infinity; for (const v of D.speed) { vmin = Math.min(vmin, v); vmax = Math.max(vmax, v); }

// the picks whose names start with one of the comma-separated entries of the "picks named" box
function chosen() { const want = document.getElementById("pickset").value.split(",").map(s => s.trim()).filter(s => s);
  return [...Array(P).keys()].filter(j => want.some(w => D.pick_names[j].startsWith(w))); }
view.chosen = chosen;
view.pick = pick;
view.o3z = () => [...Array(n).keys()].map(i => pt("O3", i)[2]);
function paths(mode) {
  const X = [], Y = [], Z = [], C = [];
  const js = mode === "all" ? [...Array(P).keys()] : mode === "first" ? [0] : mode === "set" ? chosen() : [];
  for (const j of js) { for (let i = 0; i < n; i++) { const p = pick(i, j); X.push(p[OX]); Y.push(p[OY]); Z.push(p[OZ]);
    C.push(D.speed[i * P + j]); } X.push(null); Y.push(null); Z.push(null); C.push(null); }
  return {x: [X], y: [Y], z: [Z], "line.color": [C]};
}

const first = machine(0), traces = first.map((xyz, k) => k < 6 ? {
  type: "scatter3d", mode: "lines", name: NAMES[k], x: xyz[0], y: xyz[1], z: xyz[2], line: STYLE[k], hoverinfo: "skip"}
  : {type: "scatter3d", mode: "markers", name: NAMES[k], x: xyz[0], y: xyz[1], z: xyz[2], hoverinfo: "none",
     marker: {size: 4, color: speedAt(0), cmin: vmin, cmax: vmax, colorscale: "Viridis",
              colorbar: {title: {text: "|v| mm/s"}, len: 0.5, x: 1.0}}});
const p0 = paths("first");
traces.push({type: "scatter3d", mode: "lines", name: "pick paths", x: p0.x[0], y: p0.y[0], z: p0.z[0], hoverinfo: "skip",
  line: {width: 2, color: p0["line.color"][0], cmin: vmin, cmax: vmax, colorscale: "Viridis"}, opacity: 0.7});
// fixed axis ranges over the whole run, so that the view does not jump
const all = [[], [], []];
for (let i = 0; i < n; i += Math.max(1, Math.floor(n / 200))) for (const xyz of machine(i)) for (let c = 0; c < 3; c++)
  for (const v of xyz[c]) if (v !== null) all[c].push(v);
const range = a => { let lo = Infinity, hi = -Infinity; for (const v of a) { lo = Math.min(lo, v); hi = Math.max(hi, v); }
  const pad = 0.05 * (hi - lo + 1); return [lo - pad, hi + pad]; };
const R = all.map(range), span = R.map(r => r[1] - r[0]), big = Math.max(...span);
// true proportions, the longest side 1; the camera far enough that the axes and their titles stay in view
const axis3 = k => ({title: {text: D.axis_labels_3d[k]}, range: R[k]});
const layout3 = {margin: {l: 0, r: 0, t: 0, b: 0}, showlegend: true, legend: {x: 0, y: 1, font: {size: 11}},
  scene: {xaxis: axis3(0), yaxis: axis3(1), zaxis: axis3(2), aspectmode: "manual",
          aspectratio: {x: span[0] / big, y: span[1] / big, z: span[2] / big},
          // behind the machine and to its right, looking forward and down (plot axes: D.plot_order)
          camera: {eye: {x: 0.9, y: -1.6, z: 0.8}}}};

// time series: actuators (mm), angles (deg), pick speed (mm/s)
const tsTraces = [], A = Object.keys(D.actuators), G = Object.keys(D.angles);
for (const k of A) tsTraces.push({x: D.t, y: D.actuators[k], name: k + " (" + UNITS[k] + ")", yaxis: "y", line: {width: 1.5}});
for (const k of G) tsTraces.push({x: D.t, y: D.angles[k], name: k + " (deg)", yaxis: "y2", line: {width: 1.5}});
const vmaxT = [], v0 = []; for (let i = 0; i < n; i++) { const s = speedAt(i); vmaxT.push(Math.max(...s)); v0.push(s[0]); }
tsTraces.push({x: D.t, y: vmaxT, name: "max |v| (mm/s)", yaxis: "y3", line: {width: 1.5}});
tsTraces.push({x: D.t, y: v0, name: "|v| " + D.pick_names[0], yaxis: "y3", line: {width: 1, dash: "dot"}});
const layoutTs = {margin: {l: 55, r: 10, t: 10, b: 35}, showlegend: true, legend: {font: {size: 10}, orientation: "h", y: -0.18},
  xaxis: {title: {text: "t (s)"}, anchor: "y3"}, yaxis: {domain: [0.68, 1], title: {text: "mm"}},
  yaxis2: {domain: [0.35, 0.63], title: {text: "deg"}}, yaxis3: {domain: [0, 0.3], title: {text: "mm/s"}}};

const values = document.getElementById("values");
for (const k of [...A, ...G]) { const tr = document.createElement("tr");
  tr.innerHTML = "<td>" + k + "</td><td class='v' id='val-" + k + "'></td><td>" + UNITS[k] + "</td>"; values.appendChild(tr); }

let face = null;
if (D.face) {
  const ring = (r, name, fill, color) => { const x = [], y = [];
    for (let k = 0; k < r.length; k += 2) { x.push(r[k]); y.push(r[k + 1]); }
    return {x, y, name, mode: "lines", fill: fill ? "toself" : "none", fillcolor: fill, line: {color, width: 1}, hoverinfo: "skip"}; };
  face = document.getElementById("face");
  document.getElementById("face-dot").style.display = "block";
  const ft = [...D.face.envelope.map((r, k) => ring(r, "head envelope", "rgba(74,134,197,0.25)", "#4a86c5")),
    ...D.face.uncovered.map(r => ring(r, "uncovered", "rgba(208,2,27,0.6)", "#d0021b")),
    ...D.face.section.map(r => ring(r, "design outline", null, "#000"))];
  ft.forEach((tr, k) => { tr.showlegend = ft.findIndex(o => o.name === tr.name) === k; });
  Plotly.newPlot(face, ft, {margin: {l: 55, r: 10, t: 25, b: 40}, title: {text: D.face.title, font: {size: 13}},
    ...D.face.axes}, {displaylogo: false});
}

function setFrame(i) {
  i = Math.max(0, Math.min(n - 1, Math.round(i)));
  view.frame = i; slider.value = i;
  const m = machine(i), upd = {x: [], y: [], z: []};
  for (const xyz of m) { upd.x.push(xyz[0]); upd.y.push(xyz[1]); upd.z.push(xyz[2]); }
  upd["marker.color"] = [null, null, null, null, null, null, speedAt(i)];
  Plotly.restyle(g3, upd, [0, 1, 2, 3, 4, 5, 6]);
  // the cursors are page elements over the 2-D panels: moving them costs nothing, re-drawing a panel would
  place(document.getElementById("ts-cursor"), ts, D.t[i], null);
  if (face) place(document.getElementById("face-dot"), face, D.face.o3[2 * i], D.face.o3[2 * i + 1]);
  document.getElementById("time").textContent = "t = " + D.t[i].toFixed(3) + " s";
  for (const k of A) document.getElementById("val-" + k).textContent = D.actuators[k][i].toFixed(3);
  for (const k of G) document.getElementById("val-" + k).textContent = D.angles[k][i].toFixed(3);
  view.drawn += 1;
}
view.setFrame = setFrame;

// put a cursor element at data (x, y) of a 2-D plot; y null: a vertical line over the whole plot area
function place(el, gd, x, y) {
  const fl = gd._fullLayout, b = gd.getBoundingClientRect(), xa = fl.xaxis, sz = fl._size;
  const px = b.left + window.scrollX + xa._offset + xa.l2p(x);
  if (y === null) { el.style.left = (px - 1) + "px"; el.style.top = (b.top + window.scrollY + sz.t) + "px";
    el.style.height = sz.h + "px"; return; }
  const ya = fl.yaxis;
  el.style.left = (px - 5) + "px"; el.style.top = (b.top + window.scrollY + ya._offset + ya.l2p(y) - 5) + "px";
}

// project a point in the plot's axes (X, Y, Z) to page coordinates with plotly's camera
function plotScreenXY(p) {
  const sc = g3._fullLayout.scene._scene, cp = sc.glplot.cameraParams, ds = sc.dataScale;
  const mul = (m, v) => [0, 1, 2, 3].map(r => m[r] * v[0] + m[4 + r] * v[1] + m[8 + r] * v[2] + m[12 + r] * v[3]);
  const q = mul(cp.projection, mul(cp.view, mul(cp.model, [p[0] * ds[0], p[1] * ds[1], p[2] * ds[2], 1])));
  const b = sc.container.getBoundingClientRect();
  return [b.left + window.scrollX + (q[0] / q[3] + 1) / 2 * b.width, b.top + window.scrollY + (1 - q[1] / q[3]) / 2 * b.height];
}
const screenXY = p => plotScreenXY([p[OX], p[OY], p[OZ]]);   // a model point (x, y, z)
view.pickScreenXY = j => screenXY(pick(view.frame, j));
// the eight corners of the 3-D axes' box on the page
view.boxCorners = () => [0, 1, 2, 3, 4, 5, 6, 7].map(k => plotScreenXY([R[0][k & 1], R[1][(k >> 1) & 1], R[2][k >> 2]]));
g3.addEventListener("mousemove", ev => {
  let best = -1, dist = D.hover_px;
  for (let j = 0; j < P; j++) { const [x, y] = view.pickScreenXY(j);
    const d = Math.hypot(x - ev.pageX, y - ev.pageY); if (d < dist) { dist = d; best = j; } }
  if (best < 0) { tooltip.style.display = "none"; return; }
  const p = pick(view.frame, best), v = D.speed[view.frame * P + best];
  tooltip.textContent = "pick " + D.pick_names[best] + "\nx " + p[0].toFixed(1) + "  y " + p[1].toFixed(1) +
    "  z " + p[2].toFixed(1) + " mm\n|v| " + v.toFixed(1) + " mm/s";
  tooltip.style.left = (ev.pageX + 12) + "px"; tooltip.style.top = (ev.pageY + 12) + "px"; tooltip.style.display = "block";
});
g3.addEventListener("mouseleave", () => { tooltip.style.display = "none"; });

let playing = false, last = null, carry = 0;
const dtFrame = n > 1 ? (D.t[n - 1] - D.t[0]) / (n - 1) : 1;
function tick(now) {
  if (!playing) return;
  if (last !== null) { carry += (now - last) / 1000 * Number(document.getElementById("speed").value);
    const step = Math.floor(carry / dtFrame); if (step > 0) { carry -= step * dtFrame; setFrame((view.frame + step) % n); } }
  last = now; requestAnimationFrame(tick);
}
document.getElementById("play").addEventListener("click", () => {
  playing = !playing; last = null; document.getElementById("play").textContent = playing ? "Pause" : "Play";
  if (playing) requestAnimationFrame(tick); });
slider.addEventListener("input", () => setFrame(Number(slider.value)));
const redrawPaths = () => Plotly.restyle(g3, paths(document.getElementById("paths").value), [7]);
document.getElementById("paths").addEventListener("change", redrawPaths);
document.getElementById("pickset").addEventListener("change", () => {
  document.getElementById("paths").value = "set"; redrawPaths(); });
// frames drawn per second when every animation frame draws the next state (for the README's figures)
view.measureFps = ms => new Promise(resolve => { const start = performance.now(), d0 = view.drawn;
  function go(now) { if (now - start < ms) { setFrame((view.frame + 1) % n); requestAnimationFrame(go); }
    else resolve((view.drawn - d0) / ((now - start) / 1000)); } requestAnimationFrame(go); });

Promise.all([Plotly.newPlot(g3, traces, layout3, {displaylogo: false}), Plotly.newPlot(ts, tsTraces, layoutTs, {displaylogo: false})])
  .then(() => { setFrame(0); view.ready = true; });
