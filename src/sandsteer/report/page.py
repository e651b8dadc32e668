"""The report folder: index.html (figures embedded as PNG data, so the page alone is complete
and loads nothing from anywhere), the tables as CSV and Markdown, the figures as PNG and SVG,
and report.json (what was read and written; it marks the folder as a report).

The folder is built under a temporary name beside --out and renamed into place only when
complete, so a failure leaves the previous report whole. An --out that holds anything but a
report (or nothing) is refused.
"""

import base64
import html
import json
import os
import shutil
import tempfile
import time
from pathlib import Path
from string import Template

from .. import __version__
from ..errors import InputError
from ..jsonout import dumps
from .sources import check_folders, read_sources
from .tables import build_tables

MARKER = "report.json"
# no creator link (matplotlib's home page), date or Dublin Core type URI in the SVG files: only
# the namespace declarations and the SVG DTD name a URL, and nothing is loaded from one
SVG_METADATA = {"Creator": None, "Date": None, "Format": None, "Type": None}
KIND = "sandsteer report"

PAGE = Template("""<!DOCTYPE html>
<html lang="en">
<head>
<meta charset="utf-8">
<title>$title</title>
<style>
body { font-family: sans-serif; margin: 1.5em auto; max-width: 1250px; color: #222; }
table { border-collapse: collapse; margin: 0.5em 0 1.5em; font-size: 0.85em; max-width: 100%; }
th, td { border: 1px solid #bbb; padding: 3px 7px; overflow-wrap: anywhere; }
th { background: #eee; }
td.num { text-align: right; font-variant-numeric: tabular-nums; }
caption { caption-side: bottom; text-align: left; font-size: 0.9em; color: #555; padding-top: 3px; }
.note { background: #fff4d6; border-left: 4px solid #e0a000; padding: 4px 8px; margin: 4px 0; }
figure { margin: 1em 0 2em; }
figure img { max-width: 100%; border: 1px solid #ddd; }
figcaption { font-size: 0.9em; color: #444; }
@media print {
  body { margin: 0; max-width: none; font-size: 10pt; }
  table { font-size: 7pt; }
  th, td { padding: 1px 3px; }
  tr, figure, .note { break-inside: avoid; }
  h2 { break-after: avoid; }
  a { color: inherit; text-decoration: none; }
}
</style>
</head>
<body>
<h1>$title</h1>
<p>Built $created by sandsteer $version from $inputs. Every number is read from the files these
folders hold; nothing was simulated for this page. Files beside this page: $files.</p>
$notes
$body
</body>
</html>
""")


def build_report(paths, out_dir):
    """Read the folders ``paths`` and write the report into ``out_dir``; returns report.json's
    record. Raises InputError, before anything is written, for a path that is not a folder, an
    --out that is, holds or lies inside an input, and an --out that holds anything but a report
    (a report with other files added to it included: replacing it would lose them)."""
    out = Path(out_dir)
    check_folders(paths)
    _check_out(out, paths)
    from .figures import build_figures  # Matplotlib and pandas: once the inputs are known good

    sources = read_sources(paths)
    tables = build_tables(sources)
    figures = build_figures(sources)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}.", suffix=".tmp", dir=out.parent))
    try:
        os.chmod(tmp, 0o755)  # mkdtemp makes it private; a report is for reading
        record = _write(tmp, sources, tables, figures)
        _swap_in(tmp, out)
    except BaseException as exc:
        shutil.rmtree(tmp, ignore_errors=True)
        if isinstance(exc, OSError) and (exc.filename is None or str(tmp) in str(exc.filename)):
            exc.filename = str(out)  # a full disk: the one-line message names the report, not its draft
        raise
    return record


def _check_out(out, paths):
    if out.exists() and not out.is_dir():
        raise InputError(f"report --out {out}: exists and is not a folder")
    where = out.resolve()
    for p in paths:
        source = Path(p).resolve()
        if where == source or source in where.parents:
            raise InputError(f"report --out {out}: is {'' if where == source else 'inside '}the input folder {p}; "
                             "a report goes beside what it reads, not into it")
        if where in source.parents:
            raise InputError(f"report --out {out}: holds the input folder {p}, which replacing it would lose")
    if out.is_dir() and any(out.iterdir()):
        marker = out / MARKER
        try:
            record = json.loads(marker.read_text(encoding="utf-8"))
            ok = record.get("kind") == KIND
            ours = {MARKER, *record.get("files", [])}
        except (OSError, ValueError, AttributeError, TypeError):
            ok = False
        if not ok:
            raise InputError(f"report --out {out}: holds files that are not a sandsteer report; use another folder")
        added = sorted(str(f.relative_to(out)) for f in out.rglob("*")
                       if not f.is_dir() and f.relative_to(out).as_posix() not in ours)
        if added:
            shown = ", ".join(added[:3]) + (f" and {len(added) - 3} more" if len(added) > 3 else "")
            raise InputError(f"report --out {out}: holds a report and files it did not write ({shown}), which "
                             "replacing it would lose; move them or use another folder")


def _swap_in(tmp, out):
    """Rename the finished folder ``tmp`` to ``out``; an old report there goes only afterwards."""
    old = None
    if out.exists():
        old = Path(tempfile.mkdtemp(prefix=f".{out.name}.old.", suffix=".tmp", dir=out.parent))
        os.rmdir(old)
        os.replace(out, old)
    try:
        os.replace(tmp, out)
    except BaseException:
        if old is not None:
            os.replace(old, out)
        raise
    if old is not None:
        shutil.rmtree(old, ignore_errors=True)


def _write(folder, sources, tables, figures):
    (folder / "tables").mkdir()
    (folder / "figures").mkdir()
    written = []
    for t in tables:
        t.frame().to_csv(folder / "tables" / f"{t.key}.csv", index=False)
        (folder / "tables" / f"{t.key}.md").write_text(t.markdown(), encoding="utf-8")
        written += [f"tables/{t.key}.csv", f"tables/{t.key}.md"]
    images = {}
    for group in figures.values():
        for f in group:
            if f.fig is None:
                continue
            f.fig.savefig(folder / "figures" / f"{f.key}.png", format="png", dpi=110)
            f.fig.savefig(folder / "figures" / f"{f.key}.svg", format="svg", metadata=SVG_METADATA)
            images[f.key] = (folder / "figures" / f"{f.key}.png").read_bytes()
            written += [f"figures/{f.key}.png", f"figures/{f.key}.svg"]
    record = {"kind": KIND, "sandsteer_version": __version__, "created": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
              "sources": [{"path": str(s.path), "label": s.label, "kind": s.kind, "notes": list(s.notes)}
                          for s in sources],
              "tables": [t.key for t in tables],
              "figures": [f.key for g in figures.values() for f in g if f.fig is not None],
              "notes": _notes(sources, figures), "files": ["index.html", *written]}
    (folder / "index.html").write_text(page_html(sources, tables, figures, images, record), encoding="utf-8")
    (folder / MARKER).write_text(dumps(record, indent=2) + "\n", encoding="utf-8")
    return record


def _notes(sources, figures):
    notes = []
    for s in sources:
        notes += [f"{s.label}: {n}" for n in s.notes]
        notes += [f"{w.label}: {n}" for w in getattr(s, "sweeps", ()) for n in w.notes]
    notes += [f"{f.title}: {f.note}" for g in figures.values() for f in g if f.note]
    return notes


SECTIONS = (
    ("forces", "Force histories", "Per-wheel sand forces and the CoM path, for every simulation and sweep optimum."),
    ("results", "Paths and tracking error", ""),
    ("sweeps", "Sweeps", "Tracking error against energy per metre of every stored run."),
    ("wheels", "Wheels", "The wheel mesh each sweep, simulation or calibration used, built from its recorded rover."),
)


def page_html(sources, tables, figures, images, record):
    """The page: the tables, then the figures, each note where it applies."""
    esc = html.escape
    body = []
    for t in tables:
        body.append(f'<h2 id="{esc(t.key)}">{esc(t.title)}</h2>')
        if not t.rows:
            body.append(_note("nothing to show: no input folder holds these numbers"))
        body.append(t.html())
        body.append(f'<p>Files: <a href="tables/{esc(t.key)}.csv">{esc(t.key)}.csv</a>, '
                    f'<a href="tables/{esc(t.key)}.md">{esc(t.key)}.md</a></p>')
    for key, title, intro in SECTIONS:
        body.append(f'<h2 id="figures-{key}">{esc(title)}</h2>')
        if intro:
            body.append(f"<p>{esc(intro)}</p>")
        group = figures.get(key, [])
        if key == "sweeps":
            for s in sources:  # a sweep's own notes (no feasible run, ...) stand beside its scatter
                for w in ([s] if s.kind == "sweep" else getattr(s, "sweeps", ())):
                    body += [_note(f"{w.label}: {n}") for n in w.notes]
        if not group:
            body.append(_note("nothing to show: no input folder holds what this figure needs"))
        for f in group:
            body.append(_figure(f, images.get(f.key)))
    unknown = [s for s in sources if s.kind in ("unknown", "compare") and s.notes]
    notes = "".join(_note(f"{s.label}: {n}") for s in unknown for n in s.notes)
    files = f"tables/ (CSV, Markdown), figures/ (PNG, SVG), {MARKER}"
    inputs = ", ".join(esc(s.label) for s in sources) or "no folder"
    return PAGE.substitute(title="sandsteer report", created=esc(record["created"]), version=esc(__version__),
                           inputs=inputs, files=esc(files), notes=notes, body="\n".join(body))


def _note(text):
    return f'<p class="note">{html.escape(text)}</p>'


def _figure(f, png):
    esc = html.escape
    parts = [f'<figure id="figure-{esc(f.key)}" data-figure="{esc(f.key)}">']
    if f.note:
        parts.append(_note(f.note))
    if png is not None:
        data = base64.b64encode(png).decode("ascii")
        parts.append(f'<img src="data:image/png;base64,{data}" alt="{esc(f.title)}">')
    caption = f"{f.title}. {f.caption}".strip()
    links = (f' Files: <a href="figures/{esc(f.key)}.png">PNG</a>, <a href="figures/{esc(f.key)}.svg">SVG</a>.'
             if png is not None else "")
    parts.append(f"<figcaption>{esc(caption)}{links}</figcaption></figure>")
    return "".join(parts)
