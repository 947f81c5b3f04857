"""The documentation's own rules: a short README status with its table, RESULTS.md with a date,
a commit and a command for every section, commands that exist, no ordinal tags of the work and
no path outside the checkout in any tracked text file."""

import re
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
ORDINALS = (
    "first second third fourth fifth sixth seventh eighth ninth tenth eleventh twelfth "
    "thirteenth fourteenth fifteenth sixteenth seventeenth eighteenth nineteenth twentieth"
).split()
# an ordinal, maybe a second one after "to" or "and", then the word for a sitting of the work
TAG = re.compile(
    r"\b("
    + "|".join(ORDINALS)
    + r")('s)?(\s+(to|and)\s+\w+)?\s+("
    + "sess"
    + r"ions?|sittings?)\b",
    re.I,
)
OUTSIDE = re.compile(r"(?<![\w.~-])(/(work|tmp|root|home|mnt|srv)/|~[/]|\.\./shared\b)")


def _tracked() -> list[Path]:
    try:
        out = subprocess.run(
            ["git", "ls-files"], cwd=ROOT, capture_output=True, text=True, check=True
        ).stdout.split("\n")
    except (OSError, subprocess.CalledProcessError):
        pytest.skip("not a git checkout")
    files = []
    for name in filter(None, out):
        p = ROOT / name
        if not p.is_file():  # removed in the work tree
            continue
        data = p.read_bytes()
        if b"\0" in data:  # binary: models, episodes, figures
            continue
        files.append(p)
    return files


def _paragraphs(text: str) -> list[list[str]]:
    """Prose paragraphs: runs of non-blank lines outside code fences, tables and headings."""
    paras, cur, fenced = [], [], False
    for line in [*text.splitlines(), ""]:
        if line.startswith("```"):
            fenced = not fenced
        prose = line.strip() and not fenced and not line.startswith(("|", "#", "```"))
        if prose:
            cur.append(line)
        elif cur:
            paras.append(cur)
            cur = []
    return paras


def test_no_tracked_file_tags_the_work_with_an_ordinal_or_names_a_path_outside():
    tagged, outside = [], []
    for p in _tracked():
        text = p.read_text(errors="replace")
        rel = p.relative_to(ROOT)
        tagged += [f"{rel}: {m.group(0)!r}" for m in TAG.finditer(text)]
        outside += [f"{rel}: {m.group(0)!r}" for m in OUTSIDE.finditer(text)]
    assert not tagged, tagged
    assert not outside, outside


def test_the_readme_status_is_short_with_its_table_and_no_paragraph_is_long():
    text = (ROOT / "README.md").read_text()
    paras = _paragraphs(text)
    (status,) = [p for p in paras if p[0].startswith("**Status.**")]
    assert len(status) <= 15
    after = text.split("\n".join(status), 1)[1].lstrip("\n")
    assert after.startswith("| agent")  # the table of current figures follows
    for row in (
        "`attn`",
        "`search`",
        "`arvi`",
        "`greedy`",
        "`random`",
        "paper's ATTN",
        "paper's ARVI",
    ):
        assert row in after.split("\n\n", 1)[0], row
    long = [p[0] for p in paras if len(p) > 12]
    assert not long, long


def test_results_sections_give_a_date_a_commit_and_a_command():
    text = (ROOT / "RESULTS.md").read_text()
    assert len(text.splitlines()) <= 600
    sections = re.split(r"^## ", text, flags=re.M)[1:]
    assert len(sections) >= 5
    for s in sections:
        title = s.splitlines()[0]
        assert re.search(r"\*\*Measured\*\* \d{4}-\d\d-\d\d", s), title
        assert re.search(r"\b[0-9a-f]{7}\b", s), title
        assert re.search(r"\*\*Commands?\.\*\*[\s\S]*?(make results|attn )", s), title


def test_every_make_target_the_docs_name_exists():
    targets = set(re.findall(r"^([\w-]+):", (ROOT / "Makefile").read_text(), flags=re.M))
    docs = [ROOT / "README.md", ROOT / "RESULTS.md", *sorted((ROOT / "docs").glob("*.md"))]
    named = set()
    for p in docs:
        for cmd in re.findall(r"`make ([\w-]*\w)\b(?!-)", p.read_text()):
            named.add(cmd)
        for line in re.findall(r"^make ([\w-]*\w)", p.read_text(), flags=re.M):
            named.add(line)
    assert named and named <= targets, sorted(named - targets)
