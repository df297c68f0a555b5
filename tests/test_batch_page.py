"""The batch page in a real browser: Debian's chromium, driven by playwright (no download)."""

import os
import re
import sqlite3

import numpy as np
import pytest
from batch_library import CHROMIUM, make_library, open_page
from PIL import Image

from sampeff.cli import EXIT_INPUT, main


def test_page_opens_filters_and_sorts_without_console_errors(tmp_path, capsys):
    if not os.path.exists(CHROMIUM):  # never a silent skip: .ci/run installs it
        pytest.fail(f"{CHROMIUM} is missing: apt-get install chromium (.ci/run does it)")
    from playwright.sync_api import sync_playwright

    lib = tmp_path / "lib"
    make_library(lib, n=14, seed=3)
    db, html = tmp_path / "r.sqlite", tmp_path / "page.html"
    code = main(["batch", str(lib), "--db", str(db), "--html", str(html), "--html-worst", "2",
                 "-q", "-j", "2"])  # fmt: skip
    assert code == EXIT_INPUT  # props/broken.obj has no UVs
    capsys.readouterr()
    con = sqlite3.connect(db)
    rows = con.execute("SELECT relpath, status, efficiency_inf FROM results ORDER BY path")
    rows = rows.fetchall()
    con.close()
    assert len(rows) == 15
    text = html.read_text()
    assert not re.search(r"""(src|href)\s*=\s*["']?(https?:|//)""", text)  # nothing fetched

    with sync_playwright() as p:
        context, page, errors, requests = open_page(p, html, tmp_path / "profile")
        try:
            def shown():
                return int(page.inner_text("#shown"))

            def listed():
                return page.locator("#files tbody tr").count()

            def first():
                return page.inner_text("#files tbody tr:first-child td:first-child")

            assert (shown(), int(page.inner_text("#total")), listed()) == (15, 15, 15)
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
            assert 0 < want < 14 and shown() == listed() == want
            caption = page.inner_text("#hist-caption")
            assert caption.startswith(f"{want} files with a finite efficiency_inf")
            # sorted by efficiency_inf, worst first; a click on the header reverses it
            page.fill("#f-min", "")
            ok = sorted((r[2], r[0]) for r in rows if r[2] is not None)
            assert first() == ok[0][1]
            page.click('#files th[data-key="efficiency_inf"]')
            assert first() == min((-e, p) for e, p in ok)[1]  # ties: by path, either way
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
