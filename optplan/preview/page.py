"""``preview.html``: one self-contained page (Plotly's script inlined, no tile server, no network) with the 3-D view,
the plan view and a time slider that moves the vehicle along the trajectory and reads out where it is."""

from __future__ import annotations

import html
import json
import logging
from pathlib import Path
from typing import TYPE_CHECKING, Any

from optplan._io import atomic_write

if TYPE_CHECKING:
    from optplan.preview.data import Preview

__all__ = ["render_page", "write_preview", "PREVIEW_FILE", "GENERATOR"]

log = logging.getLogger(__name__)

PREVIEW_FILE = "preview.html"
GENERATOR = '<meta name="generator" content="optplan preview">'
"""The mark of a page of ours in its head (``optplan view --out`` replaces only such a file)."""

_STYLE = """
body{font-family:system-ui,sans-serif;margin:0;color:#222;background:#fafafa}
header{padding:8px 16px;border-bottom:1px solid #ddd;background:#fff}
h1{font-size:18px;margin:4px 0}
.status{display:inline-block;padding:2px 8px;border-radius:4px;font-weight:600;color:#fff}
.ok{background:#2e7d32}.failed{background:#c62828}
#facts{font-size:13px;margin:4px 0;padding-left:18px}
main{display:grid;grid-template-columns:minmax(0,3fr) minmax(0,2fr);gap:8px;padding:8px}
#view3d{height:640px;background:#fff}#map{height:640px;background:#fff}
#timeline{padding:8px 16px;background:#fff;border-top:1px solid #ddd}
#slider{width:100%}#readout{font-family:ui-monospace,monospace;font-size:13px;white-space:pre}
footer{font-size:11px;color:#666;padding:4px 16px}
"""

_SCRIPT = """
const CONFIG = {responsive: true, displaylogo: false};
const D = DATA;
const v3 = document.getElementById('view3d'), vm = document.getElementById('map');
const readout = document.getElementById('readout'), slider = document.getElementById('slider');
function fmt(v, d) { return v === null ? 'none' : v.toFixed(d); }
function show(k) {
  Plotly.restyle(v3, {x: [[D.x[k]]], y: [[D.y[k]]], z: [[D.z[k]]]}, [v3.data.length - 1]);
  const mx = D.geodetic ? D.lon[k] : D.x[k], my = D.geodetic ? D.lat[k] : D.y[k];
  Plotly.restyle(vm, {x: [[mx]], y: [[my]]}, [vm.data.length - 1]);
  read(k);
}
function read(k) {
  let geo = D.geodetic ? `  lat ${D.lat[k].toFixed(7)}°  lon ${D.lon[k].toFixed(7)}°` : '  (no geodetic origin)';
  readout.textContent = `t ${D.t[k].toFixed(2)} s of ${D.t[D.t.length - 1].toFixed(1)} s   ` +
    `ENU ${D.x[k].toFixed(2)}, ${D.y[k].toFixed(2)}, ${D.z[k].toFixed(2)} m${geo}\\n` +
    `speed ${D.speed[k].toFixed(2)} m/s   distance to the nearest obstacle ${fmt(D.dist[k], 3)} m` +
    ` (clearance ${CLEARANCE} m)`;
  readout.dataset.index = k;
}
let playing = null;
function play() {
  const button = document.getElementById('play');
  if (playing) { clearInterval(playing); playing = null; button.textContent = 'play'; return; }
  button.textContent = 'pause';
  playing = setInterval(() => {
    const k = (+slider.value + 1) % D.t.length; slider.value = k; show(k);
  }, 50);
}
Promise.all([Plotly.newPlot(v3, F3.data, F3.layout, CONFIG), Plotly.newPlot(vm, FM.data, FM.layout, CONFIG)])
  .then(() => {
    if (D) { slider.addEventListener('input', e => show(+e.target.value)); read(0); }
    window.previewReady = true;
  });
"""


def _json(value: Any) -> str:
    """JSON safe inside a ``<script>`` element."""
    return json.dumps(value, separators=(",", ":")).replace("</", "<\\/")


def _figure(fig: Any) -> str:
    import plotly.io as pio

    return str(pio.to_json(fig, validate=False)).replace("</", "<\\/")


def render_page(preview: Preview) -> str:
    """The page's HTML."""
    from plotly.offline import get_plotlyjs

    from optplan.preview.figure import Geo, closest_approaches, map_figure, scene_figure, slider_data, speed_limits

    geo = Geo(preview.scene)
    fig3, figm = scene_figure(preview), map_figure(preview, geo)
    data = slider_data(preview, geo)
    facts = dict(preview.facts)
    facts["clearance"] = f"{preview.scene.clearance:g} m required; least by the judge: " + ", ".join(
        f"{name} {d:.3f} m" for name, d, _ in closest_approaches(preview)) or "no obstacles"
    if preview.track is not None:
        facts["vehicle limits"] = f"{preview.vehicle.name}: " + ", ".join(
            f"{label} {v:g} {unit}" for label, v, unit in speed_limits(preview))
    if not preview.success:
        facts["what failed"] = preview.reason + " (marked in the views: the least clearance and where the paths end)"
    if preview.scene.origin is None:
        facts["map"] = "the scene has no geodetic origin: the plan view is in ENU metres"
    items = "".join(f"<li><b>{html.escape(k)}</b>: {html.escape(v)}</li>" for k, v in facts.items())
    badge = "ok" if preview.success else "failed"
    timeline = ('<div id="timeline"><button id="play" onclick="play()">play</button> '
                f'<input type="range" id="slider" min="0" max="{len(data["t"]) - 1}" value="0" step="1">'
                '<div id="readout"></div></div>') if data else \
        '<div id="timeline"><div id="readout">no trajectory to fly: nothing is flyable from this folder</div></div>'
    script = (_SCRIPT.replace("DATA", _json(data)).replace("CLEARANCE", f"{preview.scene.clearance:g}"))
    return (f'<!DOCTYPE html>\n<html lang="en"><head><meta charset="utf-8">{GENERATOR}'
            f'<title>{html.escape(preview.title)}: optplan preview</title><style>{_STYLE}</style>'
            f'<script>{get_plotlyjs()}</script></head><body>'
            f'<header><h1>{html.escape(preview.title)} <span class="status {badge}">'
            f'{html.escape(preview.status)}</span></h1><ul id="facts">{items}</ul></header>'
            f'<main><div id="view3d"></div><div id="map"></div></main>{timeline}'
            '<footer>optplan preview: every script is in this file; it opens offline. Distances are exact (the '
            'judge), not the potential field.</footer>'
            f'\n<script>const F3 = {_figure(fig3)};\nconst FM = {_figure(figm)};\n{script}</script></body></html>\n')


def write_preview(preview: Preview, path: str | Path) -> Path:
    """Write ``preview.html`` (atomically) and return its path."""
    out = Path(path)
    page = render_page(preview)
    atomic_write(out, lambda fh: fh.write(page))
    log.info("wrote %s (%.1f MB)", out, out.stat().st_size / 1e6)
    return out
