//! `--animate FILE`: the run as one self-contained HTML page (the data
//! inlined as JSON, an SVG drawn by a small script) that plays in any
//! browser from the file, with no server: the hoop and a mark on its rim,
//! the pendulum arm and mass, the contact point, the trace of the centre
//! of mass, the time; a time slider to scrub and buttons (and the arrow
//! keys) to step frame by frame; a scale bar in metres and body lengths;
//! the phase named and coloured (rolling, slipping, flight) and the
//! flight's number.
//!
//! URL parameters: `?t=5.3` shows that instant and holds it (for stills
//! and for the browser test); `?speed=0.1` overrides the playback speed the
//! page was written with (1 = real time). A speed outside [`SPEED_RANGE`]
//! is brought to its nearer end, one that is not a positive number (0,
//! negative, NaN, text) and a `t` that is not a number are ignored; either
//! way a note on the page says so.

use super::run::Row;
use crate::physics::Params;
use crate::sim::Phase;

/// At most this many frames are inlined (about 60 kB of numbers each way):
/// the 1 ms grid of an 8 s run is thinned to every few ms.
const MAX_FRAMES: usize = 4000;

/// The playback speeds the page plays at (times real time): from 100
/// times slower (an 8 s run in 13 minutes) to 100 times faster (an 8 s run
/// in a tenth of a second, the frame rate's limit).
pub const SPEED_RANGE: (f64, f64) = (0.01, 100.0);

/// The page for `rows` of a run with parameters `p`, playing at `speed`
/// times real time (brought into [`SPEED_RANGE`]).
pub fn html(rows: &[Row], p: &Params, speed: f64) -> String {
    let speed = speed.clamp(SPEED_RANGE.0, SPEED_RANGE.1);
    let grid: Vec<&Row> = rows.iter().filter(|r| r.event.is_none()).collect();
    let every = grid.len().div_ceil(MAX_FRAMES).max(1);
    let frames: Vec<&Row> = grid.iter().step_by(every).copied().collect();
    let col = |f: &dyn Fn(&Row) -> f64| -> String {
        let v: Vec<String> = frames.iter().map(|r| format!("{:.5}", f(r))).collect();
        format!("[{}]", v.join(","))
    };
    let ints = |f: &dyn Fn(&Row) -> u32| -> String {
        let v: Vec<String> = frames.iter().map(|r| f(r).to_string()).collect();
        format!("[{}]", v.join(","))
    };
    let data = format!(
        "{{\"R\":{},\"l_p\":{},\"speed\":{},\"t\":{},\"x\":{},\"y\":{},\"phi\":{},\"theta\":{},\"xc\":{},\"yc\":{},\"phase\":{},\"jumps\":{}}}",
        p.r,
        p.l_p,
        speed,
        col(&|r| r.outputs.time),
        col(&|r| r.outputs.x),
        col(&|r| r.outputs.y),
        col(&|r| r.outputs.phi),
        col(&|r| r.outputs.theta),
        col(&|r| r.outputs.x_com),
        col(&|r| r.outputs.y_com),
        ints(&|r| match r.outputs.phase {
            Phase::Rolling => 0,
            Phase::Slipping => 1,
            Phase::Flight => 2,
        }),
        ints(&|r| r.outputs.jumps),
    );
    TEMPLATE
        .replace("/*DATA*/", &data)
        .replace("/*SPEED_MIN*/", &SPEED_RANGE.0.to_string())
        .replace("/*SPEED_MAX*/", &SPEED_RANGE.1.to_string())
}

const TEMPLATE: &str = r##"<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>wheelbot run</title>
<style>
body{font-family:sans-serif;margin:0;background:#fff;font-size:15px}
#bar{padding:6px 10px;display:flex;flex-wrap:wrap;gap:8px;align-items:center}
#bar button{font-size:15px}
#slider{flex:1 1 200px;min-width:150px}
#phase{padding:1px 8px;border-radius:4px;color:#fff;font-weight:bold}
#clock{font-variant-numeric:tabular-nums}
svg{display:block;width:100vw;height:calc(100vh - 48px)}
</style></head><body>
<div id="bar"><button id="play" title="play or pause (space)">pause</button>
<button id="back" title="one frame back (left arrow)">&#9664; frame</button>
<button id="fwd" title="one frame on (right arrow)">frame &#9654;</button>
<input id="slider" type="range" aria-label="time (s)">
<span id="clock"></span> <span id="phase"></span> <span id="flight"></span>
<span id="note" style="color:#b00000"></span></div>
<svg id="view" xmlns="http://www.w3.org/2000/svg">
 <g id="world">
  <line id="ground" stroke="#555" stroke-width="0.004"/>
  <polyline id="trace" fill="none" stroke="#1f77b4" stroke-width="0.003"/>
  <circle id="hoop" fill="none" stroke="#ff0000" stroke-width="0.008"/>
  <line id="rim" stroke="#ff0000" stroke-width="0.006"/>
  <line id="arm" stroke="#000" stroke-width="0.006"/>
  <circle id="mass" r="0.012" fill="#00a000"/>
  <circle id="contact" r="0.008"/>
 </g>
 <g id="scale"><line id="scaleline" stroke="#000"/><line id="tick0" stroke="#000"/><line id="tick1" stroke="#000"/><text id="scaletext" fill="#000"></text></g>
</svg>
<script>
"use strict";
const D = /*DATA*/;
const q = new URLSearchParams(location.search);
const SPEED_MIN = /*SPEED_MIN*/, SPEED_MAX = /*SPEED_MAX*/;
// The phases as the CSV's `phase` codes them, and their colours (also
// the contact point's).
const PHASES = [["rolling", "#0072b2"], ["slipping", "#d55e00"], ["flight", "#009e73"]];
const notes = [];
// Number(), not parseFloat(): "2x" is not a speed. textContent only: the
// query is shown, never parsed as markup.
function pickSpeed() {
  if (!q.has("speed")) return D.speed;
  const raw = q.get("speed"), v = Number(raw);
  if (raw.trim() === "" || !Number.isFinite(v) || v <= 0) {
    notes.push(`speed=${raw} ignored (not a positive number): playing at ${D.speed}`);
    return D.speed;
  }
  const c = Math.min(SPEED_MAX, Math.max(SPEED_MIN, v));
  if (c !== v) notes.push(`speed=${raw} brought to ${c} (speeds from ${SPEED_MIN} to ${SPEED_MAX})`);
  return c;
}
function pickTime() {
  if (!q.has("t")) return null;
  const raw = q.get("t"), v = Number(raw);
  if (raw.trim() === "" || !Number.isFinite(v)) {
    notes.push(`t=${raw} ignored (not a number)`);
    return null;
  }
  return v;
}
const speed = pickSpeed();
const fixed = pickTime();
document.getElementById("note").textContent = notes.join("; ");
document.body.dataset.speed = speed;
const n = D.t.length, R = D.R, T0 = D.t[0], T1 = D.t[n - 1];
// A fixed camera over the whole run (x right, height up; the ground at 0,
// the hoop centre at y + R), so that motion shows as motion.
const xs = D.x.concat(D.xc), x0 = Math.min(...xs) - 2 * R, x1 = Math.max(...xs) + 2 * R;
const h1 = Math.max(...D.y) + 3 * R, below = 0.35 * h1;
const $ = id => document.getElementById(id);
$("view").setAttribute("viewBox", `${x0} ${-h1} ${x1 - x0} ${h1 + below}`);
$("view").setAttribute("preserveAspectRatio", "xMidYMid meet");
$("world").setAttribute("transform", "scale(1,-1)");
const g = $("ground"); g.setAttribute("x1", x0); g.setAttribute("x2", x1); g.setAttribute("y1", 0); g.setAttribute("y2", 0);
$("hoop").setAttribute("r", R);
function set(el, a) { for (const k in a) el.setAttribute(k, a[k]); }
// The scale bar under the ground: the round length nearest a fifth of the
// view, in metres and in body lengths (the hoop's diameter, 2R).
(function scaleBar() {
  const want = (x1 - x0) / 5, p = Math.pow(10, Math.floor(Math.log10(want)));
  const len = [1, 2, 5, 10].map(k => k * p).reduce((a, b) => Math.abs(b - want) < Math.abs(a - want) ? b : a);
  const y = 0.12 * h1, a = x0 + 0.04 * (x1 - x0), b = a + len, tk = 0.02 * h1, w = 0.004 * h1;
  set($("scaleline"), {x1: a, x2: b, y1: y, y2: y, "stroke-width": w});
  set($("tick0"), {x1: a, x2: a, y1: y - tk, y2: y + tk, "stroke-width": w});
  set($("tick1"), {x1: b, x2: b, y1: y - tk, y2: y + tk, "stroke-width": w});
  const bl = len / (2 * R), fmt = v => Number(v.toPrecision(3)).toString();
  set($("scaletext"), {x: b + 0.02 * (x1 - x0), y: y + 0.35 * tk * 2, "font-size": 0.06 * h1});
  $("scaletext").textContent = `${fmt(len)} m = ${fmt(bl)} body lengths`;
  document.body.dataset.scaleMetres = len;
  document.body.dataset.scaleBodyLengths = bl;
})();
function index(t) { // last frame at or before t
  let lo = 0, hi = n - 1;
  if (t <= D.t[0]) return 0;
  while (lo < hi) { const m = (lo + hi + 1) >> 1; if (D.t[m] <= t) lo = m; else hi = m - 1; }
  return lo;
}
const slider = $("slider");
set(slider, {min: T0, max: T1, step: "any"});
let shown = 0;
function drawFrame(i) {
  i = Math.max(0, Math.min(n - 1, i));
  shown = i;
  const x = D.x[i], y = D.y[i] + R, ph = D.phi[i], th = D.theta[i], phase = D.phase[i];
  set($("hoop"), {cx: x, cy: y});
  // A mark fixed on the rim: at the bottom when phi = 0, turning with phi
  // in the sense that rolls towards +x (the model's convention).
  set($("rim"), {x1: x, y1: y, x2: x - R * Math.sin(ph), y2: y - R * Math.cos(ph)});
  const xp = x - D.l_p * Math.sin(th), yp = y - D.l_p * Math.cos(th);
  set($("arm"), {x1: x, y1: y, x2: xp, y2: yp});
  set($("mass"), {cx: xp, cy: yp});
  set($("contact"), {cx: x, cy: 0, fill: PHASES[phase][1], visibility: phase === 2 ? "hidden" : "visible"});
  const pts = [];
  const step = Math.max(1, Math.floor(i / 1500));
  for (let k = 0; k <= i; k += step) pts.push(D.xc[k] + "," + (D.yc[k] + R));
  pts.push(D.xc[i] + "," + (D.yc[i] + R));
  $("trace").setAttribute("points", pts.join(" "));
  $("clock").textContent = `t = ${D.t[i].toFixed(3)} s  (x ${speed} real time)`;
  const badge = $("phase");
  badge.textContent = PHASES[phase][0];
  badge.style.background = PHASES[phase][1];
  // The flight under way, or the last one ended.
  const k = D.jumps[i];
  $("flight").textContent = phase === 2 ? `flight ${k}` : (k === 0 ? "before the first flight" : `after flight ${k}`);
  slider.value = D.t[i];
  const b = document.body.dataset;
  b.t = D.t[i]; b.frame = i; b.phase = PHASES[phase][0]; b.flight = phase === 2 ? k : 0;
  b.hoopX = x; b.hoopY = y;
}
function draw(t) { drawFrame(index(t)); }
let playing = fixed === null, start = null, offset = fixed === null ? T0 : fixed;
$("play").textContent = playing ? "pause" : "play";
function setPlaying(on) {
  playing = on; start = null;
  $("play").textContent = playing ? "pause" : "play";
  if (playing) requestAnimationFrame(tick); else offset = D.t[shown];
}
function tick(now) {
  if (!playing) return;
  if (start === null) start = now - 0;
  let t = offset + (now - start) / 1000 * speed;
  if (t > T1) { offset = T0; start = now; t = T0; }
  draw(t);
  requestAnimationFrame(tick);
}
function stepFrames(k) { setPlaying(false); drawFrame(shown + k); offset = D.t[shown]; }
$("play").onclick = () => setPlaying(!playing);
$("back").onclick = () => stepFrames(-1);
$("fwd").onclick = () => stepFrames(1);
slider.addEventListener("input", () => { setPlaying(false); draw(Number(slider.value)); offset = D.t[shown]; });
document.addEventListener("keydown", e => {
  if (e.target === slider) return; // the slider's own arrow keys
  if (e.key === "ArrowLeft") { stepFrames(-1); e.preventDefault(); }
  else if (e.key === "ArrowRight") { stepFrames(1); e.preventDefault(); }
  else if (e.key === " ") { setPlaying(!playing); e.preventDefault(); }
});
draw(offset);
if (playing) requestAnimationFrame(tick);
</script></body></html>
"##;
