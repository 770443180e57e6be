#!/usr/bin/env python3
"""CI: every relative link of the repository's markdown resolves, anchors included.

Checks the markdown files tracked by git (or, outside git, every ``*.md`` under the root): each ``[text](target)``,
``![alt](target)`` and HTML ``src=`` / ``href=`` outside code must name a file or folder that exists, and a
``#fragment`` must name a heading of its target file (GitHub's anchors: lower case, punctuation dropped, spaces as
hyphens). Links with a scheme (``https:``, ``mailto:``) are not followed.

Usage: python3 scripts/check_links.py [ROOT]     (exit 1 with one line per broken link)
"""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

LINK = re.compile(r"!?\[[^\]]*\]\(\s*<?([^)\s>]+)>?(?:\s+\"[^\"]*\")?\s*\)|(?:src|href)=\"([^\"]+)\"")
"""A markdown link or image (its target: group 1) or an HTML attribute's (group 2)."""
FENCE = re.compile(r"^(```|~~~)")
"""The start or end of a fenced code block."""
INLINE_CODE = re.compile(r"`[^`]*`")
"""Inline code, whose text is not a link."""
HEADING = re.compile(r"^#{1,6}\s+(.*?)\s*#*\s*$")
"""A markdown heading and its text."""


def anchor(heading: str) -> str:
    """GitHub's anchor of a heading's text: lower case, markup and punctuation but `-` and `_` dropped, spaces as
    hyphens."""
    text = re.sub(r"\[([^\]]*)\]\([^)]*\)", r"\1", heading).replace("`", "")
    return re.sub(r"[^\w\- ]", "", text.lower()).replace(" ", "-")


def _prose(text: str):
    """(line number, line) of the lines outside fenced code."""
    fenced = False
    for number, line in enumerate(text.splitlines(), 1):
        if FENCE.match(line.strip()):
            fenced = not fenced
            continue
        if not fenced:
            yield number, line


def anchors(path: Path) -> set[str]:
    """The anchors of a markdown file's headings (a repeated heading's as GitHub numbers them: -1, -2, ...)."""
    found, counts = set(), {}
    for _, line in _prose(path.read_text()):
        if m := HEADING.match(line):
            base = anchor(m.group(1))
            n = counts[base] = counts.get(base, -1) + 1
            found.add(base if n == 0 else f"{base}-{n}")
    return found


def markdown_files(root: Path) -> list[Path]:
    """The markdown files to check: those git tracks under `root` or would (not ignored; every ``*.md`` outside git)."""
    try:
        out = subprocess.run(["git", "ls-files", "-z", "--cached", "--others", "--exclude-standard", "--", "*.md"],
                             cwd=root, capture_output=True, check=True)
        return sorted(root / name for name in out.stdout.decode().split("\0") if name)
    except (OSError, subprocess.CalledProcessError):
        return sorted(p for p in root.rglob("*.md") if ".git" not in p.parts)


def broken_links(root: Path, files: list[Path] | None = None) -> list[str]:
    """`file:line: target (why)` for every relative link of `files` (default: `markdown_files`) that does not
    resolve."""
    problems = []
    for path in files if files is not None else markdown_files(root):
        for number, line in _prose(path.read_text()):
            for m in LINK.finditer(INLINE_CODE.sub("", line)):
                target = m.group(1) or m.group(2)
                if re.match(r"^[a-z][a-z0-9+.-]*:", target, re.I):  # https:, mailto:, ...
                    continue
                file_part, _, fragment = target.partition("#")
                dest = (path.parent / file_part).resolve() if file_part else path
                where = f"{path.relative_to(root)}:{number}: {target}"
                if not dest.exists():
                    problems.append(f"{where} (no such file)")
                elif fragment and dest.is_file() and dest.suffix == ".md" and fragment not in anchors(dest):
                    problems.append(f"{where} (no heading #{fragment} in {dest.relative_to(root)})")
    return problems


def main(argv: list[str]) -> int:
    root = Path(argv[1] if len(argv) > 1 else Path(__file__).resolve().parents[1]).resolve()
    files = markdown_files(root)
    problems = broken_links(root, files)
    for line in problems:
        print(f"check_links: {line}", file=sys.stderr)
    if problems:
        print(f"check_links: {len(problems)} broken link(s)", file=sys.stderr)
        return 1
    print(f"check_links: every relative link of {len(files)} markdown files resolves")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
