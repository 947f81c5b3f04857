"""``index.html`` of an aggregate folder: every table, figure and episode video of a sweep on
one page that opens from the folder itself (``file://``), with no server and no network: the
style is inline, there is no script, and every link is a relative path to a file in the folder.
The videos of the sweep's jobs are linked into the folder's ``videos/`` (hard links where the
file system allows, copies otherwise), so the folder stays whole when it is moved.
"""

from __future__ import annotations

import html
import os
import shutil
from collections.abc import Sequence
from pathlib import Path
from typing import Any
from urllib.parse import quote

from attn_cli.io import atomic_write_text

VIDEO_DIR = "videos"
VIDEO_SUFFIXES = (".mp4", ".gif")
_STYLE = """
body { font-family: system-ui, sans-serif; margin: 1.5em auto; max-width: 1250px;
       padding: 0 1em; color: #222; }
h1 { font-size: 1.5em; } h2 { border-bottom: 1px solid #ccc; padding-bottom: .2em; }
nav a { margin-right: 1em; }
table { border-collapse: collapse; font-size: .85em; margin: .5em 0; }
th, td { border: 1px solid #ccc; padding: .25em .5em; text-align: right; white-space: nowrap; }
th { background: #f2f2f2; } td:first-child, th:first-child { text-align: left; }
.wide { overflow-x: auto; } .caption, figcaption { font-size: .85em; color: #555; }
figure { margin: 1em 0 2em 0; } figure img { max-width: 100%; border: 1px solid #ddd; }
.videos { display: flex; flex-wrap: wrap; gap: 1em; }
.videos figure { margin: 0; } video, .videos img { width: 400px; border: 1px solid #ddd; }
code { background: #f4f4f4; padding: 0 .2em; }
"""


def _href(rel: str | Path) -> str:
    """A relative URL of a path inside the folder (each segment percent-encoded)."""
    return "/".join(quote(part) for part in Path(rel).parts)


def _inline(text: str) -> str:
    """Escape ``text``, turning `code` spans into <code>."""
    parts = str(text).split("`")
    return "".join(
        f"<code>{html.escape(p)}</code>" if i % 2 else html.escape(p) for i, p in enumerate(parts)
    )


def markdown_table(md: str) -> str:
    """A GitHub Markdown table (as the aggregate writes them) and the text after it, in HTML."""
    rows, rest = [], []
    for line in md.splitlines():
        s = line.strip()
        if s.startswith("|") and not rest:
            cells = [c.strip() for c in s.strip("|").split("|")]
            if all(set(c) <= set("-: ") for c in cells):
                continue  # the separator row
            rows.append(cells)
        elif s:
            rest.append(s)
    out = ['<div class="wide"><table>']
    for i, cells in enumerate(rows):
        tag = "th" if i == 0 else "td"
        out.append("<tr>" + "".join(f"<{tag}>{html.escape(c)}</{tag}>" for c in cells) + "</tr>")
    out.append("</table></div>")
    if rest:
        out.append(f'<p class="caption">{_inline(" ".join(rest))}</p>')
    return "\n".join(out)


def link_videos(
    ok_jobs: Sequence[tuple[Path, dict[str, Any]]], sweep_dir: Path, out: Path
) -> list[tuple[str, list[str]]]:
    """Put the episode videos of the jobs into ``out/videos/<job folder>/`` and drop any left
    there by an earlier aggregation; returns [(job label, [paths relative to out])]."""
    sweep_dir, out = Path(sweep_dir), Path(out)
    found: list[tuple[str, list[str]]] = []
    wanted: set[Path] = set()
    for folder, s in ok_jobs:
        videos = sorted(p for p in folder.glob("episode_*") if p.suffix in VIDEO_SUFFIXES)
        if not videos:
            continue
        try:
            rel_job = folder.relative_to(sweep_dir)
        except ValueError:
            rel_job = Path(folder.name)
        rels = []
        for v in videos:
            rel = Path(VIDEO_DIR, rel_job, v.name)
            _place(v, out / rel)
            wanted.add(out / rel)
            rels.append(rel.as_posix())
        label = (
            f"{s.get('agent')} on {s.get('task')} (map {s.get('map')}, q={s.get('q')}, "
            f"ν_max={s.get('nu_max')}), seed {s.get('seed')}"
        )
        found.append((label, rels))
    root = out / VIDEO_DIR
    if root.is_dir():
        for p in sorted(root.rglob("*"), reverse=True):
            if p.is_file() and p not in wanted:
                p.unlink()
            elif p.is_dir() and not any(p.iterdir()):
                p.rmdir()
    return found


def _place(src: Path, dst: Path) -> None:
    """``dst`` becomes ``src``'s content: a hard link (or a copy), put in place by a rename."""
    if dst.exists() and os.path.samefile(src, dst):
        return
    dst.parent.mkdir(parents=True, exist_ok=True)
    tmp = dst.with_name(f".{dst.name}.tmp")
    tmp.unlink(missing_ok=True)
    try:
        os.link(src, tmp)
    except OSError:
        shutil.copy2(src, tmp)
    os.replace(tmp, dst)


def write_index(
    out: Path,
    title: str,
    intro: Sequence[str],
    listing: Sequence[tuple[str, str]],
    tables: dict[str, str],
    videos: Sequence[tuple[str, list[str]]],
    notes: Sequence[str] = (),
    failed: Sequence[str] = (),
) -> Path:
    """Write ``out/index.html``: ``tables`` {file stem: Markdown}, the PNGs of ``listing``
    [(file name, description)] as figures, ``videos`` [(label, [paths])], then every file."""
    desc = dict(listing)
    figures = [n for n, _ in listing if n.endswith(".png")]
    sections = [
        ("tables", "Tables", bool(tables)),
        ("figures", "Figures", bool(figures)),
        ("videos", "Episode videos", bool(videos)),
        ("files", "All files", True),
        ("notes", "Notes", bool(notes or failed)),
    ]
    body = [f"<h1>{html.escape(title)}</h1>"]
    body += [f"<p>{_inline(line)}</p>" for line in intro]
    body.append(
        "<nav>" + "".join(f'<a href="#{a}">{t}</a>' for a, t, shown in sections if shown) + "</nav>"
    )
    if tables:
        body.append('<h2 id="tables">Tables</h2>')
        for stem, md in tables.items():
            links = " · ".join(
                f'<a href="{_href(f"{stem}.{ext}")}">{stem}.{ext}</a>'
                for ext in ("csv", "md")
                if f"{stem}.{ext}" in desc
            )
            what = desc.get(f"{stem}.md", stem).removesuffix("; Markdown")
            body.append(f"<h3>{_inline(what)}</h3><p>{links}</p>")
            body.append(markdown_table(md))
    if figures:
        body.append('<h2 id="figures">Figures</h2>')
        for name in figures:
            body.append(
                f'<figure id="{html.escape(Path(name).stem)}"><img src="{_href(name)}" '
                f'alt="{html.escape(name)}"><figcaption><a href="{_href(name)}">'
                f"{html.escape(name)}</a>: {_inline(desc[name])}</figcaption></figure>"
            )
    if videos:
        body.append('<h2 id="videos">Episode videos</h2>')
        for label, rels in videos:
            body.append(f'<h3>{html.escape(label)}</h3><div class="videos">')
            for rel in rels:
                name = html.escape(Path(rel).name)
                if rel.endswith(".gif"):
                    media = f'<img src="{_href(rel)}" alt="{name}">'
                else:
                    media = f'<video controls preload="metadata" src="{_href(rel)}"></video>'
                body.append(
                    f'<figure>{media}<figcaption><a href="{_href(rel)}">{name}</a>'
                    "</figcaption></figure>"
                )
            body.append("</div>")
    body.append('<h2 id="files">All files</h2><ul>')
    body += [
        f'<li><a href="{_href(n)}">{html.escape(n)}</a>: {_inline(d)}</li>' for n, d in listing
    ]
    body.append("</ul>")
    if notes or failed:
        body.append('<h2 id="notes">Notes</h2><ul>')
        body += [f"<li>{_inline(n)}</li>" for n in notes]
        body += [f"<li>failed job: {_inline(f)}</li>" for f in failed]
        body.append("</ul>")
    page = (
        '<!DOCTYPE html>\n<html lang="en">\n<head>\n<meta charset="utf-8">\n'
        f"<title>{html.escape(title)}</title>\n<style>{_STYLE}</style>\n</head>\n<body>\n"
        + "\n".join(body)
        + "\n</body>\n</html>\n"
    )
    return atomic_write_text(Path(out) / "index.html", page)
