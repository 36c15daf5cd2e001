"""One standalone HTML page of a replay: meshcat's viewer (its JavaScript inlined, so the page works
offline), the recorded scene commands, a time slider, and the curves beside the scene as inline SVG
with a cursor at the slider's time. ``#t=SECONDS`` in the address opens the page at that time.
"""

from __future__ import annotations

import base64
import html
import json
import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import InputError

PLOT_W, PLOT_H = 460, 150  # one curve's SVG [px]
MARGIN_L, MARGIN_R, MARGIN_T, MARGIN_B = 56, 10, 22, 24  # [px]
LOG_FLOOR = 1e-3  # smallest value shown on a log axis (errors reach 0 only at the goal itself)


def meshcat_js() -> str:
    """The meshcat viewer's bundled JavaScript, as the installed package ships it.

    Raises:
        InputError: meshcat is not installed or its bundle is missing.
    """
    try:
        import meshcat
    except ImportError:
        raise InputError("qpsoft view needs the meshcat package (pip install meshcat)") from None
    path = Path(meshcat.__file__).parent / "viewer" / "dist" / "main.min.js"
    if not path.is_file():
        raise InputError(f"meshcat's viewer bundle {path} is missing; reinstall meshcat")
    return path.read_text(encoding="utf-8")


def _ticks(lo: float, hi: float, log: bool) -> list[float]:
    if log:
        return [float(e) for e in range(math.floor(lo), math.ceil(hi) + 1)]
    return [float(v) for v in np.linspace(lo, hi, 5)]


def nice_step(span: float, n: int = 5) -> float:
    """A 1, 2 or 5 × 10^k step giving about ``n`` intervals over ``span`` (> 0)."""
    raw = span / n
    base = 10.0 ** math.floor(math.log10(raw))
    return next(m * base for m in (1.0, 2.0, 5.0, 10.0) if m * base >= raw)


def _label(v: float, log: bool) -> str:
    return f"{10 ** v:g}" if log else f"{v:.3g}"


def svg_curve(t: np.ndarray, values: np.ndarray, name: str, unit: str, log: bool) -> str:
    """One curve as an SVG plot with axes, ticks and a ``cursor`` line (moved by the page)."""
    y = np.log10(np.maximum(values, LOG_FLOOR)) if log else np.asarray(values, dtype=float)
    lo, hi = float(np.nanmin(y)), float(np.nanmax(y))
    if log:
        lo, hi = math.floor(lo), max(math.ceil(hi), math.floor(lo) + 1)
    elif hi - lo < 1e-9:
        lo, hi = lo - 1.0, hi + 1.0
    t_end = float(t[-1]) if t[-1] > 0 else 1.0
    x0, x1, y0, y1 = MARGIN_L, PLOT_W - MARGIN_R, PLOT_H - MARGIN_B, MARGIN_T

    def px(tt: float, yy: float) -> tuple[float, float]:
        return x0 + (x1 - x0) * tt / t_end, y0 + (y1 - y0) * (yy - lo) / (hi - lo)

    pts = " ".join(f"{a:.1f},{b:.1f}" for a, b in (px(tt, yy) for tt, yy in zip(t, y)) if math.isfinite(b))
    parts = [(f'<svg class="curve" width="{PLOT_W}" height="{PLOT_H}" data-x0="{x0}" data-x1="{x1}" '
              f'data-tend="{t_end}" xmlns="http://www.w3.org/2000/svg">'),
             (f'<text x="{x0}" y="14" class="title">{html.escape(name)} [{html.escape(unit)}]'
              f'{" (log)" if log else ""}</text>'),
             f'<rect x="{x0}" y="{y1}" width="{x1 - x0}" height="{y0 - y1}" class="frame"/>']
    for v in _ticks(lo, hi, log):
        _, yy = px(0.0, v)
        parts.append(f'<line x1="{x0}" x2="{x1}" y1="{yy:.1f}" y2="{yy:.1f}" class="grid"/>'
                     f'<text x="{x0 - 4}" y="{yy + 4:.1f}" class="tick" text-anchor="end">{_label(v, log)}</text>')
    for v in np.arange(0.0, t_end + 1e-9, nice_step(t_end)):
        xx, _ = px(float(v), lo)
        parts.append(f'<text x="{xx:.1f}" y="{PLOT_H - 8}" class="tick" text-anchor="middle">{v:.3g} s</text>')
    parts.append(f'<polyline points="{pts}" class="series"/>')
    parts.append(f'<line class="cursor" x1="{x0}" x2="{x0}" y1="{y1}" y2="{y0}"/></svg>')
    return "".join(parts)


_STYLE = """
body { margin: 0; display: flex; font-family: sans-serif; font-size: 13px; background: #fafafa; }
#scene-box { flex: 1 1 auto; height: 100vh; position: relative; }
#meshcat-pane { width: 100%; height: 100vh; overflow: hidden; }
#side { flex: 0 0 500px; overflow-x: hidden; height: 100vh; overflow-y: auto; padding: 8px; box-sizing: border-box; }
#time-slider { width: 100%; }
#readout { font-family: monospace; white-space: pre; margin: 6px 0; }
svg.curve .frame { fill: white; stroke: #888; } svg.curve .grid { stroke: #ddd; }
svg.curve .series { fill: none; stroke: #1f5fbf; stroke-width: 1.5; }
svg.curve .cursor { stroke: #e0301e; stroke-width: 1.5; } svg.curve .tick { font-size: 10px; fill: #444; }
svg.curve .title { font-size: 12px; font-weight: bold; }
"""

_SCRIPT = """
const data = JSON.parse(document.getElementById("replay-data").textContent);
const viewer = new MeshCat.Viewer(document.getElementById("meshcat-pane"));
for (const c of JSON.parse(document.getElementById("scene-commands").textContent)) {
  viewer.handle_command_bytearray(Uint8Array.from(atob(c), ch => ch.charCodeAt(0)));
}
// the actions must be scheduled for a seek to pose the scene; play then pause does that and leaves
// meshcat's own play button working
viewer.animator.play(); viewer.animator.pause();
const slider = document.getElementById("time-slider");
function show(k) {
  k = Math.max(0, Math.min(data.t.length - 1, k));
  const t = data.t[k];
  viewer.animator.seek(t);
  slider.value = k;
  let text = `t = ${t.toFixed(2)} s  (frame ${k} / ${data.t.length - 1})`;
  for (const c of data.curves) { text += `\\n${c.name}: ${c.values[k].toPrecision(4)} ${c.unit}`; }
  document.getElementById("readout").textContent = text;
  for (const svg of document.querySelectorAll("svg.curve")) {
    const x = +svg.dataset.x0 + (svg.dataset.x1 - svg.dataset.x0) * t / svg.dataset.tend;
    const cur = svg.querySelector(".cursor"); cur.setAttribute("x1", x); cur.setAttribute("x2", x);
  }
}
function frameAt(t) {
  let k = 0; while (k + 1 < data.t.length && data.t[k + 1] <= t + 1e-9) k++; return k;
}
let playing = false, last = 0, clock = 0;
function tick(now) {
  if (playing) {
    clock += (now - last) / 1000; last = now;
    if (clock >= data.t[data.t.length - 1]) { playing = false; }
    show(frameAt(clock));
  }
  requestAnimationFrame(tick);
}
document.getElementById("play").onclick = () => {
  clock = data.t[+slider.value]; if (clock >= data.t[data.t.length - 1]) clock = 0;
  playing = !playing; last = performance.now();
};
slider.oninput = () => { playing = false; show(+slider.value); };
const start = /t=([0-9.]+)/.exec(location.hash);
show(start ? frameAt(parseFloat(start[1])) : 0);
requestAnimationFrame(tick);
window.replayReady = true;
"""


def _script_json(value: Any) -> str:
    """JSON safe inside a ``<script>`` element (no ``</`` that would end it)."""
    return json.dumps(value).replace("</", "<\\/")


def page_html(title: str, commands: Sequence[bytes], t: np.ndarray, curves: Sequence[Any],
              notes: Sequence[str] = ()) -> str:
    """The standalone page: the scene ``commands`` (meshcat msgpack), ``t`` [s] of the frames and the
    ``curves`` (:class:`~qpsoft.viz.replay.Curve`, one value per frame) beside it."""
    t = np.asarray(t, dtype=float)
    for c in curves:
        if len(c.values) != len(t):
            raise InputError(f"curve '{c.name}' has {len(c.values)} values for {len(t)} frames")
    data = {"t": [round(float(v), 6) for v in t],
            "curves": [{"name": c.name, "unit": c.unit, "values": [float(v) for v in c.values]} for c in curves]}
    cmds = _script_json([base64.b64encode(c).decode("ascii") for c in commands])
    svgs = "\n".join(svg_curve(t, np.asarray(c.values, dtype=float), c.name, c.unit, c.log) for c in curves)
    note_html = "".join(f"<p>{html.escape(n)}</p>" for n in notes)
    return f"""<!DOCTYPE html>
<html><head><meta charset="utf-8"><title>{html.escape(title)}</title><style>{_STYLE}</style></head>
<body>
<div id="scene-box"><div id="meshcat-pane"></div></div>
<div id="side">
<h3>{html.escape(title)}</h3>
<button id="play">play / pause</button>
<input type="range" id="time-slider" min="0" max="{len(t) - 1}" step="1" value="0">
<div id="readout"></div>
{svgs}
{note_html}
</div>
<script>{meshcat_js()}</script>
<script type="application/json" id="scene-commands">{cmds}</script>
<script type="application/json" id="replay-data">{_script_json(data)}</script>
<script>{_SCRIPT}</script>
</body></html>
"""


def write_page(path: str | Path, text: str) -> Path:
    """Write the page to ``path`` (its folder created) and return the path."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text, encoding="utf-8")
    return path
