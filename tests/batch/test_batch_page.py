"""The batch page: one self-contained HTML file (default suite), and the same page in a real
browser, Debian's chromium driven by playwright (``pytest -m browser``)."""

import base64
import html.parser
import io
import json
import os
import re
import sqlite3

import numpy as np
import pytest
from batch_library import CHROMIUM, make_library, open_page
from PIL import Image

import sampeff
from sampeff.batch._page import PAGE_COLUMNS
from sampeff.cli import EXIT_INPUT, main

#: a file name that would be markup if the page did not escape it
HOSTILE = "<script>alert(1)<!--&'x"


@pytest.fixture(scope="module")
def library_page(tmp_path_factory):
    """15 meshes (one without UVs, one with a name that is markup) scored by the command
    line into a database, and its --html page with the two worst files drawn."""
    tmp = tmp_path_factory.mktemp("page")
    lib = tmp / "lib"
    make_library(lib, n=14, seed=3)
    mesh = sampeff.io.load_mesh(lib / "asset00.obj")
    sampeff.io.save_mesh(mesh, lib / "props" / f"{HOSTILE}.glb")
    db, page = tmp / "r.sqlite", tmp / "page.html"
    code = main(["batch", str(lib), "--db", str(db), "--html", str(page), "--html-worst", "2",
                 "-q", "-j", "1"])  # fmt: skip
    assert code == EXIT_INPUT  # props/broken.obj has no UVs
    con = sqlite3.connect(db)
    rows = con.execute("SELECT relpath, status, efficiency_inf FROM results ORDER BY path")
    rows = rows.fetchall()
    con.close()
    assert len(rows) == 16
    return lib, db, page, rows


class _Elements(html.parser.HTMLParser):
    """Every start tag with its attributes, and the text of each script and style."""

    def __init__(self):
        super().__init__(convert_charrefs=True)
        self.tags, self.scripts, self.styles, self._in = [], [], [], None

    def handle_starttag(self, tag, attrs):
        self.tags.append((tag, dict(attrs)))
        if tag in ("script", "style"):
            self._in = (tag, dict(attrs), [])

    def handle_data(self, data):
        if self._in is not None:
            self._in[2].append(data)

    def handle_endtag(self, tag):
        if self._in is not None and tag == self._in[0]:
            kind, attrs, text = self._in
            (self.scripts if kind == "script" else self.styles).append((attrs, "".join(text)))
            self._in = None


def test_page_is_one_self_contained_file(library_page):
    """No network: no link, no external script, image or style; the scripts inline, the
    rows a JSON block that is the database's, the pictures PNG data URIs; names escaped."""
    _, _, page, rows = library_page
    text = page.read_text(encoding="utf-8")
    parsed = _Elements()
    parsed.feed(text)
    parsed.close()
    tags = [t for t, _ in parsed.tags]
    assert tags[:2] == ["html", "head"] and "link" not in tags and "iframe" not in tags
    for tag, attrs in parsed.tags:
        for name, value in attrs.items():
            remote = re.match(r"\s*(https?:|ftp:|//)", value or "", re.IGNORECASE)
            assert not remote, (tag, name, value)
            if name in ("src", "href"):
                assert value.startswith("data:image/png;base64,"), (tag, name)
    assert all("src" not in attrs for attrs, _ in parsed.scripts)
    (data_block,) = [body for attrs, body in parsed.scripts
                     if attrs.get("type") == "application/json"]  # fmt: skip
    (code,) = [body for attrs, body in parsed.scripts if "type" not in attrs]
    assert "fetch(" not in code and "XMLHttpRequest" not in code and "import(" not in code
    assert all("url(" not in body and "@import" not in body for _, body in parsed.styles)
    # the rows, as the database holds them
    doc = json.loads(data_block)
    assert doc["columns"] == list(PAGE_COLUMNS) and doc["by"] == "efficiency_inf"
    got = sorted((r["relpath"], r["status"], r["efficiency_inf"]) for r in doc["rows"])
    assert got == sorted(rows)
    # the filters and the sortable columns the script drives
    ids = {attrs.get("id") for _, attrs in parsed.tags}
    assert {"f-text", "f-status", "f-score", "f-min", "f-max", "files", "histogram"} <= ids
    keys = [attrs["data-key"] for tag, attrs in parsed.tags if tag == "th" and "data-key" in attrs]
    assert keys == ["relpath", "status", *PAGE_COLUMNS]
    statuses = [attrs["value"] for tag, attrs in parsed.tags if tag == "option"
                and attrs.get("value") in ("ok", "error")]  # fmt: skip
    assert sorted(statuses) == ["error", "ok"]
    # the two worst files, drawn: PNGs of 400 x 400 pixels
    images = [attrs["src"] for tag, attrs in parsed.tags if tag == "img"]
    assert len(images) == 2
    for src in images:
        picture = Image.open(io.BytesIO(base64.b64decode(src.split(",", 1)[1])))
        assert (picture.format, picture.size) == ("PNG", (400, 400))
    # a name that is markup stays text: in the JSON block, in the table, in captions
    assert HOSTILE not in text and text.count("<script") == 2
    assert any(r["relpath"] == f"props/{HOSTILE}.glb" for r in doc["rows"])


@pytest.mark.browser
def test_page_opens_filters_and_sorts_without_console_errors(library_page, tmp_path):
    if not os.path.exists(CHROMIUM):  # selected with -m browser: then it must run
        pytest.fail(f"{CHROMIUM} is missing: apt-get install chromium (.ci/run does it)")
    from playwright.sync_api import sync_playwright

    _, _, html, rows = library_page
    n = len(rows)
    with sync_playwright() as p:
        context, page, errors, requests = open_page(p, html, tmp_path / "profile")
        try:
            def shown():
                return int(page.inner_text("#shown"))

            def listed():
                return page.locator("#files tbody tr").count()

            def first():
                return page.inner_text("#files tbody tr:first-child td:first-child")

            assert (shown(), int(page.inner_text("#total")), listed()) == (n, n, n)
            assert page.locator("#histogram rect.bar").count() == 8  # bins: 8 to 40, √n
            # the worst files' pictures decode, at their size
            widths = page.eval_on_selector_all(".worst img", "els => els.map(e => e.naturalWidth)")
            assert widths == [400] * 2
            # the path filter
            page.fill("#f-text", "props/small")
            assert shown() == listed() == sum("props/small" in r[0] for r in rows) == 4
            # the status filter, with the path filter cleared
            page.fill("#f-text", "")
            page.select_option("#f-status", "error")
            assert shown() == 1 and "broken.obj" in page.inner_text("#files tbody")
            # a score range
            page.select_option("#f-status", "")
            page.fill("#f-min", "0.5")
            want = sum(1 for r in rows if r[2] is not None and r[2] >= 0.5)
            assert 0 < want < n - 1 and shown() == listed() == want
            caption = page.inner_text("#hist-caption")
            assert caption.startswith(f"{want} files with a finite efficiency_inf")
            # sorted by efficiency_inf, worst first; a click on the header reverses it
            page.fill("#f-min", "")
            ok = sorted((r[2], r[0]) for r in rows if r[2] is not None)
            assert first() == ok[0][1]
            page.click('#files th[data-key="efficiency_inf"]')
            assert first() == min((-e, p) for e, p in ok)[1]  # ties: by path, either way
            # the markup name is shown as text
            page.fill("#f-text", "alert")
            assert shown() == 1
            assert page.inner_text("#files tbody td.name") == f"props/{HOSTILE}.glb"
            page.fill("#f-text", "props/")
            shot = tmp_path / "page.png"
            page.screenshot(path=str(shot))
        finally:
            context.close()
    assert errors == []
    assert all(url.startswith(("file://", "data:")) for url in requests), requests
    image = Image.open(shot)
    assert image.size == (1280, 900)
    assert len(np.unique(np.asarray(image.convert("L")))) > 20  # a page, not a blank
