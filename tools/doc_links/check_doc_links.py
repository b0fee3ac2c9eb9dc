#!/usr/bin/python3
"""Checks the relative links of a project's Markdown documents.

Usage: check_doc_links.py ROOT

Reads ROOT/README.md, ROOT/CHANGELOG.md and ROOT/docs/*.md (those that exist)
and checks every inline link, image and reference definition outside code:
a relative target must name an existing file or folder (relative to the
document's folder), and a `#fragment` (alone, or after a .md target) must be
the anchor of a heading of that document under GitHub's rule: the heading's
text as rendered, lowercased, every character but letters, digits, spaces,
'-' and '_' dropped, spaces turned into '-', and '-1', '-2', ... appended to
repeats. http, https and mailto targets are not checked.

Prints one line per broken link (FILE:LINE: ...) and a summary; exits 0 when
every link resolves, 1 when one does not, 2 on a bad command line.
"""

import os
import re
import sys
import unicodedata

EXTERNAL = re.compile(r"^(https?:|mailto:|ftp:)", re.IGNORECASE)
FENCE = re.compile(r"^ {0,3}(`{3,}|~{3,})")
ATX_HEADING = re.compile(r"^ {0,3}(#{1,6})(?:[ \t]+(.*?))?(?:[ \t]+#+)?[ \t]*$")
SETEXT_UNDERLINE = re.compile(r"^ {0,3}(=+|-+)[ \t]*$")
# [text](target) or ![alt](target), target optionally in <...>, optional title.
INLINE_LINK = re.compile(r"!?\[((?:[^\[\]\\]|\\.|\[[^\[\]]*\])*)\]\(\s*(<[^>]*>|[^\s()]*(?:\([^\s()]*\)[^\s()]*)*)(?:\s+(?:\"[^\"]*\"|'[^']*'|\([^)]*\)))?\s*\)")
REFERENCE_DEFINITION = re.compile(r"^ {0,3}\[([^\]]+)\]:\s*(<[^>]*>|\S+)")
HTML_ANCHOR = re.compile(r"<a\s+[^>]*(?:name|id)\s*=\s*\"([^\"]+)\"", re.IGNORECASE)


def strip_code_spans(line):
    """Replaces each inline code span by spaces of its length (keeps columns)."""
    out = []
    i = 0
    while i < len(line):
        if line[i] == "`":
            run = len(line[i:]) - len(line[i:].lstrip("`"))
            close = line.find("`" * run, i + run)
            while close != -1 and close + run < len(line) and line[close + run] == "`":
                close = line.find("`" * run, close + run + 1)
            if close == -1:
                out.append(line[i:i + run])
                i += run
                continue
            out.append(" " * (close + run - i))
            i = close + run
        else:
            out.append(line[i])
            i += 1
    return "".join(out)


def rendered_heading_text(text):
    """The text GitHub renders for a heading's Markdown (roughly: no markup)."""
    text = re.sub(r"`+([^`]*)`+", r"\1", text)           # code spans keep their text
    text = re.sub(r"!?\[([^\]]*)\]\([^)]*\)", r"\1", text)  # links keep their text
    text = re.sub(r"<[^>]+>", "", text)                  # inline HTML
    text = re.sub(r"(\*\*|__|\*|_)(?=\S)(.+?)(?<=\S)\1", r"\2", text)  # emphasis
    return text.strip()


def slug(text):
    """GitHub's anchor for a heading's rendered text."""
    kept = []
    for ch in rendered_heading_text(text).lower():
        category = unicodedata.category(ch)
        if ch in "-_ " or category[0] in "LN" or category == "Mn":
            kept.append(ch)
    return "".join(kept).replace(" ", "-")


def code_free_lines(lines):
    """Yields (line number, line) of the lines outside fenced code blocks."""
    fence = None
    for number, line in enumerate(lines, start=1):
        match = FENCE.match(line)
        if fence is None:
            if match:
                fence = match.group(1)
                continue
            if line.startswith("    ") or line.startswith("\t"):
                # An indented code block: only when the previous line is blank
                # does Markdown make it code; list continuations are indented too.
                yield number, line, True
                continue
            yield number, line, False
        elif match and match.group(1)[0] == fence[0] and len(match.group(1)) >= len(fence) \
                and line.strip() == match.group(1):
            fence = None


def read_lines(path):
    with open(path, encoding="utf-8") as file:
        return file.read().split("\n")


def anchors_of(path, cache):
    """Every anchor a Markdown file defines (headings and HTML name/id)."""
    if path in cache:
        return cache[path]
    anchors = set()
    counts = {}
    previous = None
    for number, line, indented in code_free_lines(read_lines(path)):
        for name in HTML_ANCHOR.findall(line):
            anchors.add(name)
        heading = None
        match = ATX_HEADING.match(line)
        if match and not indented:
            heading = match.group(2) or ""
        elif previous is not None and SETEXT_UNDERLINE.match(line) and previous.strip() \
                and not ATX_HEADING.match(previous):
            heading = previous.strip()
        previous = None if indented else line
        if heading is None:
            continue
        base = slug(heading)
        repeat = counts.get(base, 0)
        counts[base] = repeat + 1
        anchors.add(base if repeat == 0 else f"{base}-{repeat}")
    cache[path] = anchors
    return anchors


def links_of(path):
    """(line number, target) of every link outside code in a Markdown file."""
    lines = read_lines(path)
    blank_before = True
    for number, line, indented in code_free_lines(lines):
        if indented and blank_before:
            continue  # indented code block
        blank_before = not line.strip()
        text = strip_code_spans(line)
        match = REFERENCE_DEFINITION.match(text)
        if match:
            yield number, match.group(2)
            continue
        for link in INLINE_LINK.finditer(text):
            yield number, link.group(2)


def check_file(path, root, cache):
    problems = []
    shown = os.path.relpath(path, root)
    for number, target in links_of(path):
        if target.startswith("<") and target.endswith(">"):
            target = target[1:-1]
        if not target or EXTERNAL.match(target):
            continue
        file_part, _, fragment = target.partition("#")
        if file_part:
            linked = os.path.normpath(os.path.join(os.path.dirname(path), file_part))
            if not os.path.exists(linked):
                problems.append(f"{shown}:{number}: broken link '{target}': no file "
                                f"{os.path.relpath(linked, root)}")
                continue
        else:
            linked = path
        if fragment and linked.endswith(".md") and os.path.isfile(linked):
            if fragment not in anchors_of(linked, cache):
                problems.append(f"{shown}:{number}: broken anchor '#{fragment}': no such "
                                f"heading in {os.path.relpath(linked, root)}")
    return problems


def documents(root):
    found = [os.path.join(root, name) for name in ("README.md", "CHANGELOG.md")]
    docs = os.path.join(root, "docs")
    if os.path.isdir(docs):
        found += sorted(os.path.join(docs, name) for name in os.listdir(docs)
                        if name.endswith(".md"))
    return [path for path in found if os.path.isfile(path)]


def main(argv):
    if len(argv) != 2 or argv[1].startswith("-"):
        print("usage: check_doc_links.py ROOT", file=sys.stderr)
        return 2
    root = os.path.abspath(argv[1])
    files = documents(root)
    if not files:
        print(f"check_doc_links: {root}: no README.md, CHANGELOG.md or docs/*.md",
              file=sys.stderr)
        return 2
    cache = {}
    problems = []
    for path in files:
        problems += check_file(path, root, cache)
    for problem in problems:
        print(problem)
    print(f"check_doc_links: {len(files)} files, {len(problems)} broken links")
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
