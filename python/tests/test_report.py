"""`report.html` of a study: valid HTML, self-contained (no URL of any kind), every chart of the
run embedded, the metrics table complete, `granpack report` rewrites the same page, and Debian's
Chromium renders it (a headless screenshot of the expected size that is not blank) and runs
its sort script (the DOM it leaves, sorted by a `#sort=` link)."""
import csv
import html.parser
import shutil
import subprocess

import numpy as np
import pytest
from PIL import Image

from conftest import run_cli

SCENE = ["particles.count=150", "growth.grow_steps=4000", "growth.grow_every=20",
         "growth.alpha_target=0.6", "output.milestones=[0.3, 0.45, 0.6]"]

# Elements without an end tag in HTML.
VOID = {"meta", "br", "hr", "img", "input", "link", "area", "base", "col", "embed", "source",
        "track", "wbr"}
# SVG elements that plotters writes self-closed (`<rect …/>`).
SVG_LEAVES = {"rect", "circle", "line", "polyline", "path", "polygon", "ellipse"}


class Checker(html.parser.HTMLParser):
    """Records the element tree's problems, every attribute that could name a resource, the
    ids, the figures and the metrics table's rows."""

    def __init__(self):
        super().__init__(convert_charrefs=True)
        self.stack, self.problems, self.urls, self.ids = [], [], [], []
        self.doctype, self.figures, self.svg_roots, self.rows = None, [], 0, {}
        self.table, self.section = None, None

    def handle_decl(self, decl):
        self.doctype = decl

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        for k, v in attrs:
            if k in ("src", "href", "xlink:href", "action", "srcset", "poster", "data") and v is not None:
                if not v.startswith("#"):
                    self.urls.append((tag, k, v))
            if k == "style" and v and "url(" in v:
                self.urls.append((tag, k, v))
        if tag in ("link", "img", "iframe", "object", "embed"):
            self.urls.append((tag, "element", str(a)))
        if tag == "script" and "src" in a:
            self.urls.append((tag, "src", a["src"]))
        if "id" in a:
            self.ids.append(a["id"])
        if tag == "section":
            self.section = a.get("id")
        if tag == "figure":
            self.figures.append(a.get("id"))
        if tag == "svg" and "svg" not in self.stack:
            self.svg_roots += 1
        if tag == "tbody":
            self.table = self.section
            self.rows.setdefault(self.table, 0)
        if tag == "tr" and self.table is not None:
            self.rows[self.table] += 1
        if tag not in VOID:
            self.stack.append(tag)

    def handle_startendtag(self, tag, attrs):
        if tag not in SVG_LEAVES and tag not in VOID:
            self.problems.append(f"self-closed <{tag}/>")

    def handle_endtag(self, tag):
        if tag in VOID:
            return
        if not self.stack or self.stack[-1] != tag:
            self.problems.append(f"</{tag}> closes <{self.stack[-1] if self.stack else None}>")
            if tag in self.stack:
                while self.stack.pop() != tag:
                    pass
            return
        self.stack.pop()
        if tag == "tbody":
            self.table = None


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    out = tmp_path_factory.mktemp("report") / "study"
    run_cli("run", "-q", "--model", "hertz", "--restitution", "0.3,0.9", "--seeds", "2",
            "--voronoi", "--rattlers", "--out", out, *sum((["--set", s] for s in SCENE), []))
    return out


def test_the_report_is_valid_self_contained_html_with_every_chart(study):
    page = (study / "report.html").read_text(encoding="utf-8")
    c = Checker()
    c.feed(page)
    c.close()
    assert c.doctype.lower() == "doctype html"
    assert not c.problems, c.problems[:10]
    assert c.stack == [], f"unclosed: {c.stack}"
    assert len(c.ids) == len(set(c.ids)), "duplicate ids"
    # No resource of any kind: no external script, style sheet, font, image or link.
    assert c.urls == [], c.urls
    for needle in ("http://", "https://", "//fonts", "@import", "url("):
        assert needle not in page, needle
    # Every chart the run wrote is inline, with its title.
    svgs = sorted(p.stem for p in (study / "charts").glob("*.svg"))
    assert {"phi_voronoi_hertz", "z_non_rattler_hertz", "rdf_curves", "local_phi_distribution"} <= set(svgs)
    assert sorted(f.removeprefix("chart-") for f in c.figures) == svgs
    assert c.svg_roots == len(svgs)
    for stem in svgs:
        svg = (study / "charts" / f"{stem}.svg").read_text(encoding="utf-8")
        title = svg.split("<text", 1)[1].split(">", 1)[1].split("<", 1)[0].strip()
        assert title and title.replace("&", "&amp;") in page, (stem, title)
    # The metrics table has one row per row of metrics.csv; the run's sections are all there.
    with open(study / "metrics.csv", newline="") as f:
        n_rows = sum(1 for _ in csv.DictReader(f))
    assert n_rows == 2 * 2 * 3 and c.rows["metrics"] == n_rows
    for section in ("charts", "metrics", "scene", "analysis", "provenance", "time"):
        assert section in c.ids, section
    assert "granpack 0.1.0" in page and "tangential" in page  # provenance, the scene as run
    assert c.rows["time"] == 4, "one timing row per run"
    # Every column of metrics.csv is defined on the page.
    header = (study / "metrics.csv").read_text().splitlines()[0].split(",")
    for col in header:
        assert f"<td><code>{col}</code></td>" in page, col
    assert "(not a granpack column)" not in page


def test_granpack_report_rewrites_the_same_page(study, tmp_path):
    again = tmp_path / "again.html"
    run_cli("report", study, "--out", again)
    assert again.read_bytes() == (study / "report.html").read_bytes()
    missing = run_cli("report", tmp_path, check=False)
    assert missing.returncode == 1 and "no metrics.csv" in missing.stderr


def chromium(tmp_path, *args):
    exe = shutil.which("chromium") or shutil.which("chromium-browser")
    assert exe, "Debian's chromium is needed (scripts/test.sh installs it with apt-get)"
    return subprocess.run(
        [exe, "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic",
         "--no-first-run", "--disable-background-networking", "--disable-component-update",
         "--disable-sync", f"--user-data-dir={tmp_path / 'profile'}", *map(str, args)],
        check=True, capture_output=True, text=True, timeout=120)


class Table(html.parser.HTMLParser):
    """The header and the cells (data-v, else text) of the metrics section's table."""

    def __init__(self):
        super().__init__()
        self.inside, self.head, self.rows, self.cell = False, [], [], None

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        if tag == "section":
            self.inside = a.get("id") == "metrics"
        if self.inside and tag == "tr":
            self.rows.append([])
        if self.inside and tag in ("th", "td"):
            self.cell = [tag, a.get("data-v"), ""]

    def handle_data(self, data):
        if self.cell is not None:
            self.cell[2] += data

    def handle_endtag(self, tag):
        if self.cell is not None and tag == self.cell[0]:
            kind, v, text = self.cell
            (self.head if kind == "th" else self.rows[-1]).append(text if v is None else v)
            self.cell = None


def metrics_table(dom):
    t = Table()
    t.feed(dom)
    return t.head, [r for r in t.rows if r]


def test_the_sort_script_runs_in_chromium(study, tmp_path):
    """The page as Chromium leaves it after its script ran (--dump-dom): unsorted it is the
    file's order; `#sort=peak_g:desc` and `#sort=run` sort the metrics table by value and by
    text."""
    page = study / "report.html"
    with open(study / "metrics.csv", newline="") as f:
        csv_rows = list(csv.DictReader(f))
    head, rows = metrics_table(chromium(tmp_path, "--dump-dom", page.as_uri()).stdout)
    assert [r[head.index("run")] for r in rows] == [r["run"] for r in csv_rows]
    head, rows = metrics_table(chromium(tmp_path, "--dump-dom", page.as_uri() + "#sort=peak_g:desc").stdout)
    peaks = [float(r[head.index("peak_g")]) for r in rows]
    assert peaks == sorted(peaks, reverse=True) and peaks != [float(r["peak_g"]) for r in csv_rows]
    assert sorted(peaks) == sorted(float(r["peak_g"]) for r in csv_rows)
    head, rows = metrics_table(chromium(tmp_path, "--dump-dom", page.as_uri() + "#sort=run").stdout)
    runs = [r[head.index("run")] for r in rows]
    assert runs == sorted(runs)


def test_chromium_renders_the_report(study, tmp_path):
    shot = tmp_path / "report.png"
    width, height = 1400, 2400
    chromium(tmp_path, "--hide-scrollbars", f"--window-size={width},{height}",
             f"--screenshot={shot}", (study / "report.html").as_uri())
    img = Image.open(shot)
    assert img.size == (width, height)
    px = np.asarray(img.convert("L"), dtype=float)
    # Not blank: the charts' lines and the text make the page far from uniform.
    assert px.std() > 20, px.std()
    assert (px < 200).mean() > 0.02, "too few dark pixels"
    # The charts are drawn (not blank boxes): the coloured series of the first chart row.
    rgb = np.asarray(img.convert("RGB"), dtype=int)[:1200]
    blue = (abs(rgb[..., 0] - 0) < 40) & (abs(rgb[..., 1] - 114) < 40) & (abs(rgb[..., 2] - 178) < 40)
    assert blue.sum() > 500, blue.sum()
