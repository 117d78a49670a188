"""The documentation's links: every relative link and #anchor in README.md and
docs/**/*.md names a file of the repository and, for a Markdown file, one of
its headings (GitHub's anchor rule), so that a moved or renamed section
breaks a test rather than a reader's link. Needs no meshmark."""
import os
import re
import sys
import unicodedata

ROOT = os.path.abspath(os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", ".."))
FENCE = re.compile(r"^(```|~~~)")
LINK = re.compile(r"!?\[(?:[^\]\[]|\[[^\]]*\])*\]\(([^)\s]+)(?:\s+\"[^\"]*\")?\)")
HEADING = re.compile(r"^#{1,6}\s+(.*?)\s*#*\s*$")
SCHEME = re.compile(r"^[a-z][a-z0-9+.-]*:")  # http:, mailto:, data: are not checked


def slug(heading):
    """GitHub's anchor of a heading: markup dropped, lower case, punctuation
    removed, spaces as hyphens."""
    text = re.sub(r"`([^`]*)`", r"\1", heading)
    text = re.sub(r"\[([^\]]*)\]\([^)]*\)", r"\1", text)
    text = re.sub(r"<[^>]+>", "", text).strip().lower()
    keep = (c for c in text if c in " -_" or unicodedata.category(c)[0] in "LN" or unicodedata.category(c) == "Mn")
    return "".join("-" if c == " " else c for c in keep)


def prose_lines(path):
    """(line number, line) outside fenced code blocks, inline code removed."""
    fenced = False
    with open(path, encoding="utf-8") as f:
        for n, line in enumerate(f, 1):
            if FENCE.match(line.strip()):
                fenced = not fenced
            elif not fenced:
                yield n, re.sub(r"`[^`]*`", "", line)


def anchors(path):
    """Every anchor of a Markdown file; a repeated heading gets -1, -2, ..."""
    seen, out = {}, set()
    for _, line in prose_lines(path):
        m = HEADING.match(line)
        if m:
            s = slug(m.group(1))
            out.add(f"{s}-{seen[s]}" if s in seen else s)
            seen[s] = seen.get(s, 0) + 1
    return out


def documents():
    yield os.path.join(ROOT, "README.md")
    for folder, _, names in os.walk(os.path.join(ROOT, "docs")):
        yield from (os.path.join(folder, n) for n in sorted(names) if n.endswith(".md"))


def links():
    """(where, target, resolved path, anchor) of every relative link."""
    for doc in documents():
        for n, line in prose_lines(doc):
            for m in LINK.finditer(line):
                target = m.group(1)
                if SCHEME.match(target):
                    continue
                path, _, anchor = target.partition("#")
                dest = os.path.normpath(os.path.join(os.path.dirname(doc), path)) if path else doc
                yield f"{os.path.relpath(doc, ROOT)}:{n}", target, dest, anchor


def broken():
    bad = []
    for where, target, dest, anchor in links():
        if not os.path.exists(dest):
            bad.append(f"{where}: {target}: no such file")
            continue
        if os.path.isdir(dest):
            dest = os.path.join(dest, "README.md")
        if anchor and (not dest.endswith(".md") or not os.path.exists(dest) or anchor not in anchors(dest)):
            bad.append(f"{where}: {target}: no such heading")
    return bad


def test_the_docs_have_links_to_check():
    # a parser that found nothing would pass the test below vacuously
    found = list(links())
    assert len(found) > 50 and any(anchor for *_, anchor in found)


def test_every_relative_link_and_anchor_resolves():
    assert broken() == []


def test_a_wrong_anchor_or_file_is_reported(tmp_path, monkeypatch):
    doc = tmp_path / "docs" / "a.md"
    doc.parent.mkdir()
    (tmp_path / "README.md").write_text("# Top\n\n## Two words\n")
    doc.write_text("[ok](../README.md#two-words) [ok](#b) `[code](x.md)`\n\n"
                   "```\n[fenced](y.md)\n```\n\n# B\n[bad](../README.md#three) [gone](z.md)\n")
    monkeypatch.setattr(sys.modules[__name__], "ROOT", str(tmp_path))
    assert broken() == ["docs/a.md:8: ../README.md#three: no such heading", "docs/a.md:8: z.md: no such file"]


def test_the_readme_fits_two_screens_before_the_command_line():
    # issue 22: what meshmark is, the two commands and what the mark survives, in 48 lines at most
    with open(os.path.join(ROOT, "README.md"), encoding="utf-8") as f:
        lines = f.read().split("\n")
    assert "## Command line" in lines and lines.index("## Command line") <= 48
