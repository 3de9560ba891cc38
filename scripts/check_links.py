"""Every relative link of the README and the manual (docs/) leads somewhere.

A link to a file must name a file that exists; a link with #anchor must name a heading of its
target, as mdBook turns headings into ids (lower case; letters, digits, '-' and '_' kept;
spaces become '-'). The manual's pages must link only inside docs/ (the built book holds
nothing else), and every page of docs/ must be in SUMMARY.md (or no reader finds it).
Usage: python scripts/check_links.py   (from anywhere; exit 1 on the first report)
"""
import pathlib
import re
import sys

ROOT = pathlib.Path(__file__).resolve().parent.parent
DOCS = ROOT / "docs"
LINK = re.compile(r"\[[^\]]*\]\(([^)\s]+)\)")


def without_code(text):
    """The text outside fenced blocks and inline code, where links are links."""
    text = re.sub(r"```.*?```", "", text, flags=re.S)
    return re.sub(r"`[^`\n]*`", "", text)


def heading_ids(path):
    ids = set()
    text = re.sub(r"```.*?```", "", path.read_text(), flags=re.S)
    for line in text.splitlines():
        m = re.match(r"#{1,6} (.*)", line)
        if m:
            title = m.group(1).strip().lower()
            ids.add("".join(c for c in title.replace(" ", "-") if c.isalnum() or c in "-_"))
    return ids


def problems():
    pages = [ROOT / "README.md"] + sorted(DOCS.rglob("*.md"))
    for page in pages:
        in_book = DOCS in page.parents
        for target in LINK.findall(without_code(page.read_text())):
            if re.match(r"[a-z]+:", target):
                continue
            file, _, anchor = target.partition("#")
            dest = (page.parent / file).resolve() if file else page
            name = f"{page.relative_to(ROOT)}: ({target})"
            if not dest.exists():
                yield f"{name}: no such file"
            elif in_book and DOCS not in dest.parents:
                yield f"{name}: outside docs/, which the built book does not hold"
            elif anchor and dest.suffix == ".md" and anchor not in heading_ids(dest):
                yield f"{name}: no heading with that id in {dest.relative_to(ROOT)}"
    listed = {(DOCS / t).resolve() for t in LINK.findall((DOCS / "SUMMARY.md").read_text())}
    for page in sorted(DOCS.rglob("*.md")):
        if page.name != "SUMMARY.md" and page.resolve() not in listed:
            yield f"{page.relative_to(ROOT)}: not in docs/SUMMARY.md"


found = list(problems())
for p in found:
    print(p)
print(f"{len(found)} broken link(s)" if found else "every link of README.md and docs/ resolves")
sys.exit(1 if found else 0)
