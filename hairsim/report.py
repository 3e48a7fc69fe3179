"""The HTML run report (issue 17): ``DIR/report.html``, one self-contained page.

``hairsim report DIR`` writes it for a saved run; ``hairsim run`` writes it as the last
stage of a completed or diverged run (``[output] report = true``, ``hairsim.pipeline``).
The page needs no network: everything is inline.

* the video: ``video.mp4`` (or ``video.gif``) as a base64 data URI, with the first frame
  as its poster; a video over ``VIDEO_EMBED_MAX`` bytes is linked relatively
  (``href="video.mp4"``) and only its first and last frames are embedded; without a
  video, up to ``FRAMES_SHOWN`` evenly spaced PNG frames;
* plots over time (matplotlib's object API, headless, imported lazily, one inline SVG): kinetic,
  potential and total energy, max strain, max speed, substeps and solver iterations per
  frame, and the wall time per frame; a diverged run's last time is marked;
* the facts of the run (status, diagnosis, integrator, dt, versions, totals) and the
  scene file's text, HTML-escaped.

Everything is read through the locked run folder (``hairsim.rundir``) and the page is
written through it too.
"""

from __future__ import annotations

import base64
import html
import io
import json
import math
import os
import re
import stat

from .errors import SceneError
from .rundir import RunFolder

REPORT = "report.html"
#: A video larger than this [bytes] is linked, not embedded (its first and last frames are).
VIDEO_EMBED_MAX = 50 * 2**20
#: Without a video: at most this many PNG frames, and at most FRAMES_BYTES_MAX bytes of them.
FRAMES_SHOWN = 8
FRAMES_BYTES_MAX = 16 * 2**20
#: The scene text shown is cut after this many bytes.
SCENE_TEXT_MAX = 2**20

_FRAME_PNG = re.compile(r"frame_(\d+)\.png")

_CSS = """
body { font-family: system-ui, 'DejaVu Sans', sans-serif; margin: 24px auto; max-width: 1120px; color: #1d2330;
       background: #fafbfc; }
h1 { font-size: 22px; margin-bottom: 4px; } h2 { font-size: 17px; margin-top: 28px; border-bottom: 1px solid #d8dde6; }
.status { display: inline-block; padding: 2px 10px; border-radius: 10px; color: #fff; font-weight: 600; }
.completed { background: #2e8540; } .diverged { background: #c0392b; } .other { background: #7f8c8d; }
table { border-collapse: collapse; font-size: 14px; } td { padding: 3px 14px 3px 0; vertical-align: top; }
td:first-child { color: #5a6375; white-space: nowrap; }
pre { background: #f0f2f5; padding: 12px; overflow-x: auto; font-size: 13px; border-radius: 4px; }
.media video, .media > img { width: 800px; max-width: 100%; border: 1px solid #d8dde6; background: #000; }
.frames { display: flex; flex-wrap: wrap; gap: 8px; } .frames figure { margin: 0; width: 270px; }
.frames img { width: 100%; } figcaption { font-size: 12px; color: #5a6375; }
.plots svg { width: 100%; height: auto; background: #fff; border: 1px solid #d8dde6; }
.note { color: #5a6375; font-size: 14px; }
"""


def load_summary(folder: RunFolder) -> dict:
    """The run's ``summary.json``, checked to be a hairsim run's (SceneError if not)."""
    where = str(folder.path)
    try:
        summary = json.loads(folder.read("summary.json") or b"")
    except ValueError:
        summary = None
    ok = (isinstance(summary, dict) and isinstance(summary.get("scene"), str)
          and isinstance(summary.get("frames"), list) and summary["frames"]
          and all(isinstance(row, dict) for row in summary["frames"]))
    if not ok:
        raise SceneError(where, "not a hairsim run folder (no readable summary.json naming its scene and frames)")
    return summary


def write(folder: RunFolder, summary: dict | None = None) -> str:
    """Write ``DIR/report.html`` through the locked folder; returns its relative path.
    ``summary`` defaults to the folder's ``summary.json``."""
    summary = load_summary(folder) if summary is None else summary
    folder.write(REPORT, html_bytes(folder, summary))
    return REPORT


def html_bytes(folder: RunFolder, summary: dict) -> bytes:
    """The whole page, UTF-8."""
    status = str(summary.get("status", "unknown"))
    css_class = status if status in ("completed", "diverged") else "other"
    name = os.path.basename(str(summary.get("scene", "")))
    parts = ["<!DOCTYPE html>", '<html lang="en"><head><meta charset="utf-8">',
             f"<title>hairsim report: {_esc(name)}</title>", f"<style>{_CSS}</style></head><body>",
             f'<h1>hairsim run: {_esc(name)}</h1><p><span class="status {css_class}">{_esc(status)}</span></p>']
    if summary.get("diagnosis"):
        parts.append(f"<pre>{_esc(summary['diagnosis'])}</pre>")
    parts += ['<h2>Video</h2><div class="media">', _media(folder), "</div>",
              '<h2>Over time</h2><div class="plots">', plots_svg(summary), "</div>",
              "<h2>Run</h2>", _facts_table(summary),
              "<h2>Scene</h2>", _scene_section(summary), "</body></html>", ""]
    return "\n".join(parts).encode("utf-8")


# -- the plots --------------------------------------------------------------------------
def series(rows: list) -> dict:
    """Per-frame columns as float lists (a missing or non-numeric value is nan; frame 0's
    substeps, iterations and wall time too)."""
    keys = ("t", "kinetic", "potential", "max_strain", "max_speed", "substeps", "solver_iterations",
            "newton_iterations", "wall_s")
    cols = {k: [_num(row.get(k)) for row in rows] for k in keys}
    cols["total"] = [k + p for k, p in zip(cols["kinetic"], cols["potential"])]
    for key in ("substeps", "solver_iterations", "newton_iterations", "wall_s"):
        cols[key][:1] = [math.nan] * min(1, len(rows))  # frame 0 is the initial state: no step
    return cols


def plots_svg(summary: dict) -> str:
    """The panels over time as one inline ``<svg>`` element (no XML prolog, no namespace
    or metadata URLs: nothing on the page names a network address)."""
    import matplotlib  # lazily: about a second to import
    from matplotlib.figure import Figure  # no pyplot: no GUI backend is chosen or touched

    cols = series(summary["frames"])
    t = cols["t"]
    panels = [("Energy [J]", (("kinetic", "kinetic"), ("potential", "potential"), ("total", "total"))),
              ("Max strain", (("max_strain", "max strain"),)), ("Max speed [m/s]", (("max_speed", "max speed"),)),
              ("Substeps per frame", (("substeps", "substeps"),)),
              ("Solver iterations per frame", (("solver_iterations", "CG"), ("newton_iterations", "Newton"))),
              ("Wall time per frame [s]", (("wall_s", "simulation"),))]
    with matplotlib.rc_context({"svg.fonttype": "none", "svg.hashsalt": "hairsim", "font.size": 9}):
        fig = Figure(figsize=(11, 8.4), dpi=96)
        fig.subplots_adjust(left=0.07, right=0.985, bottom=0.06, top=0.96, hspace=0.42, wspace=0.18)
        for ax, (title, lines) in zip(fig.subplots(3, 2).flat, panels):
            _panel(ax, t, title, [(cols[key], label) for key, label in lines], summary.get("status") == "diverged")
        buf = io.StringIO()
        fig.savefig(buf, format="svg", metadata={"Date": None})
    return _bare_svg(buf.getvalue())


def _panel(ax, t, title, lines, diverged: bool) -> None:
    """One panel: its lines over t (markers when there are few frames)."""
    ax.set_title(title, loc="left", fontsize=10, y=1.0, pad=4)  # a fixed position: no layout pass
    ax.locator_params(nbins=5)
    ax.grid(alpha=0.3)
    ax.set_xlabel("t [s]")
    marker = "o" if len(t) < 12 else None
    drawn = 0
    for values, label in lines:
        if any(math.isfinite(v) for v in values):
            ax.plot(t, values, label=label, marker=marker, markersize=3, linewidth=1.6)
            drawn += 1
    if not drawn:
        why = "no implicit solver (explicit integrator)" if "Solver" in title else "no data"
        ax.text(0.5, 0.5, why, transform=ax.transAxes, ha="center", va="center", color="#777777")
        ax.set_xticks([])
        ax.set_yticks([])
        return
    if diverged and any(math.isfinite(v) for v in t):
        ax.axvline(max(v for v in t if math.isfinite(v)), color="#c0392b", linestyle="--", linewidth=1,
                   label="diverged")
    if drawn > 1 or diverged:
        ax.legend(loc="upper right", fontsize=8, frameon=False)


def _bare_svg(text: str) -> str:
    """matplotlib's SVG reduced to the ``<svg>`` element an HTML page inlines: without the
    XML prolog, the DOCTYPE, the RDF metadata and the namespace declarations (HTML's
    parser puts ``<svg>`` and ``xlink:href`` into their namespaces by itself)."""
    text = text[text.index("<svg"):]
    text = re.sub(r"<metadata>.*?</metadata>", "", text, flags=re.S)
    return re.sub(r'\s+xmlns(:\w+)?="[^"]*"', "", text)


# -- the video and frames ------------------------------------------------------------------
def _media(folder: RunFolder) -> str:
    """The video (embedded or linked) or, without one, a few frames."""
    frames = _frame_names(folder)
    for ext, mime in (("mp4", "video/mp4"), ("gif", "image/gif")):
        size = _regular_size(folder, f"video.{ext}")
        if size is None:
            continue
        if size > VIDEO_EMBED_MAX:
            ends = frames[:1] + frames[-1:] if len(frames) > 1 else frames
            return (f'<p class="note">video.{ext} is {size / 2**20:.0f} MB, too large to embed: '
                    f'<a href="video.{ext}">open video.{ext}</a> (next to this file). First and last frames:</p>'
                    + _frame_strip(folder, ends))
        uri = _data_uri(folder.read(f"video.{ext}"), mime)
        if ext == "gif":
            return f'<img alt="video.gif" src="{uri}">'
        poster = _poster(folder, frames)
        return f'<video controls loop muted playsinline preload="auto"{poster} src="{uri}"></video>'
    if frames:
        step = max(1, math.ceil(len(frames) / FRAMES_SHOWN))
        shown = frames[::step][:FRAMES_SHOWN - 1] + frames[-1:]
        shown = sorted(set(shown), key=frames.index)
        return (f'<p class="note">no video; {len(shown)} of {len(frames)} rendered frames:</p>'
                + _frame_strip(folder, shown))
    return '<p class="note">This run rendered no frames ([output] render = false or --no-render).</p>'


def _frame_names(folder: RunFolder) -> list[str]:
    """``frames/frame_NNNNN.png`` of the folder that are regular files, in frame order."""
    try:
        with os.scandir(folder.path / "frames") as entries:
            found = [(int(m.group(1)), e.name) for e in entries
                     if (m := _FRAME_PNG.fullmatch(e.name)) and e.is_file(follow_symlinks=False)]
    except (FileNotFoundError, NotADirectoryError):
        return []
    return [f"frames/{name}" for _, name in sorted(found)]


def _frame_strip(folder: RunFolder, rels: list[str]) -> str:
    figures, budget = [], FRAMES_BYTES_MAX
    for rel in rels:
        data = folder.read(rel)
        if data is None or len(data) > budget:
            continue
        budget -= len(data)
        figures.append(f'<figure><img alt="{_esc(rel)}" src="{_data_uri(data, "image/png")}">'
                       f"<figcaption>{_esc(rel)}</figcaption></figure>")
    return f'<div class="frames">{"".join(figures)}</div>'


def _poster(folder: RunFolder, frames: list[str]) -> str:
    """The first frame as the video's poster (what a browser shows before playing)."""
    if not frames or (_regular_size(folder, frames[0]) or FRAMES_BYTES_MAX + 1) > FRAMES_BYTES_MAX:
        return ""
    data = folder.read(frames[0])
    return f' poster="{_data_uri(data, "image/png")}"' if data else ""


def _regular_size(folder: RunFolder, rel: str) -> int | None:
    """The size of a regular file of the folder (None if missing or not a regular file)."""
    try:
        st = os.lstat(folder.path / rel)
    except OSError:
        return None
    return st.st_size if stat.S_ISREG(st.st_mode) else None


def _data_uri(data: bytes, mime: str) -> str:
    return f"data:{mime};base64,{base64.b64encode(data).decode('ascii')}"


# -- the facts and the scene -----------------------------------------------------------------
def _facts_table(summary: dict) -> str:
    """Status, time stepping, sizes, versions and totals, as a two-column table."""
    rows = summary["frames"]
    totals = summary.get("totals") if isinstance(summary.get("totals"), dict) else {}
    last_t = _num(rows[-1].get("t"))
    facts = [("status", summary.get("status")), ("scene", summary.get("scene")),
             ("scene sha256", summary.get("scene_sha256")), ("integrator", summary.get("integrator")),
             ("dt", _fmt(summary.get("dt"), " s")),
             ("stable dt estimate", _fmt(summary.get("stable_dt_estimate"), " s")),
             ("fps", _fmt(summary.get("fps"))),
             ("frames", f"{len(rows) - 1} of {_fmt(summary.get('frames_planned'))} planned, and frame 0"),
             ("simulated time", _fmt(last_t, " s")),
             ("particles", f"{_fmt(summary.get('particles'))} ({_fmt(summary.get('written_particles'))} written)"),
             ("substeps", _fmt(totals.get("substeps"))), ("simulation wall time", _fmt(totals.get("sim_wall_s"), " s")),
             ("render wall time", _fmt(summary.get("totals_render_wall_s"), " s")),
             ("hairsim", summary.get("hairsim")), ("numba", summary.get("numba")), ("numpy", summary.get("numpy")),
             ("python", summary.get("python", "not recorded"))]
    if summary.get("overrides"):
        facts.append(("--set", "; ".join(f"{p} = {v}" for p, v in _pairs(summary["overrides"]))))
    for text in summary.get("warnings") or []:
        facts.append(("warning", text))
    body = "".join(f"<tr><td>{_esc(k)}</td><td>{_esc('-' if v is None else v)}</td></tr>" for k, v in facts)
    return f"<table>{body}</table>"


def _scene_section(summary: dict) -> str:
    """The scene file's text (HTML-escaped), or why it cannot be shown."""
    path = summary["scene"]
    try:
        with open(path, "rb") as fh:
            raw = fh.read(SCENE_TEXT_MAX + 1)
    except OSError as exc:
        return f'<p class="note">{_esc(path)}: cannot read the scene file ({_esc(exc.strerror or exc)})</p>'
    cut = len(raw) > SCENE_TEXT_MAX
    text = raw[:SCENE_TEXT_MAX].decode("utf-8", errors="replace")
    note = f'<p class="note">{_esc(path)}' + (" (cut after 1 MiB)" if cut else "") + "</p>"
    if summary.get("overrides"):
        note += '<p class="note">The run set keys on top of this file: see --set above.</p>'
    return f"{note}<pre>{_esc(text)}</pre>"


# -- small helpers ----------------------------------------------------------------------------
def _num(value) -> float:
    """A finite-or-nan float of a JSON value (None, strings and bools are nan)."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return math.nan
    value = float(value)
    return value if math.isfinite(value) else math.nan


def _fmt(value, unit: str = "") -> str:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return "-" if value is None else str(value)
    text = f"{value:,}" if isinstance(value, int) else f"{value:.4g}"
    return text + unit


def _pairs(items) -> list:
    return [item for item in items if isinstance(item, (list, tuple)) and len(item) == 2]


def _esc(value) -> str:
    return html.escape(str(value), quote=True)
