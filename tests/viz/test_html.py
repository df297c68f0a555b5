import base64
import html.parser
import io

import numpy as np
import pytest
from PIL import Image
from render_meshes import obj_scene, two_texture_scene, write_scenes

import sampeff
from sampeff.viz import html as page_html
from sampeff.viz import render


class PageParser(html.parser.HTMLParser):
    """Collects what the tests look at; fails on tags closed out of order."""

    VOID = frozenset({"meta", "img", "br", "hr", "link", "input"})

    def __init__(self):
        super().__init__(convert_charrefs=True)
        self.stack, self.images, self.headers, self.tags = [], [], [], []
        self.tables, self._cell = [], None

    def handle_starttag(self, tag, attrs):
        self.tags.append(tag)
        if tag == "img":
            self.images.append(dict(attrs))
        if tag == "table":
            self.tables.append([])
        if tag == "tr" and self.tables:
            self.tables[-1].append([])
        if tag in ("th", "td"):
            self._cell = []
        if tag not in self.VOID:
            self.stack.append(tag)

    def handle_endtag(self, tag):
        assert self.stack and self.stack[-1] == tag, (tag, self.stack[-4:])
        self.stack.pop()
        if tag in ("th", "td"):
            text = "".join(self._cell)
            if tag == "th":
                self.headers.append(text)
            self.tables[-1][-1].append(text)
            self._cell = None

    def handle_data(self, data):
        if self._cell is not None:
            self._cell.append(data)


def parse(text):
    p = PageParser()
    p.feed(text)
    p.close()
    assert p.stack == [], p.stack
    return p


@pytest.fixture(scope="module")
def page():
    mesh, _ = obj_scene()
    rep = sampeff.score(mesh, per_face=True)
    glb = two_texture_scene()
    rep2 = sampeff.score(glb, per_face=True)
    entries = []
    for m, r in ((mesh, rep), (glb, rep2)):
        fig = render.show_figure(m, r, size=(480, 360))
        entries.append(page_html.PageEntry(r, [page_html.Picture(render.png_bytes(fig), "gamma")]))
    errors = [{"path": "broken<1>.obj", "message": "broken<1>.obj: no texture coordinates"}]
    text = page_html.report_page(entries, errors=errors, generator="sampeff test")
    return text, [rep, rep2]


def test_page_parses_and_embeds_its_pictures_as_png(page):
    text, _ = page
    p = parse(text)
    assert p.tags[0] == "html" and "script" not in p.tags
    assert len(p.images) == 2
    for img in p.images:
        prefix = "data:image/png;base64,"
        assert img["src"].startswith(prefix)
        png = base64.b64decode(img["src"][len(prefix) :], validate=True)
        with Image.open(io.BytesIO(png)) as im:
            assert im.format == "PNG" and im.size == (480, 360)
    assert "http:" not in text and "https:" not in text  # self-contained


def test_page_lists_every_score(page):
    text, reports = page
    p = parse(text)
    for name in sampeff.SCORE_NAMES:
        assert name in p.headers
    scores = p.tables[0]
    header = scores[0]
    rows = {(r[0], r[1]): r for r in scores[1:]}
    # one row per texture domain, plus a total for the two-texture mesh
    assert set(rows) == {("scene.obj", "checker"), ("truck.glb", "body"),
                         ("truck.glb", "wheels"), ("truck.glb", "total")}  # fmt: skip
    col = header.index("M_inf")
    assert rows[("scene.obj", "checker")][col] == sampeff.report.format_number(
        reports[0].scores.M_inf
    )


def test_chart_table_is_sorted_worst_first(page):
    text, reports = page
    p = parse(text)
    chart_tables = [t for t in p.tables if t[0][0] == "chart"]
    assert len(chart_tables) == len(reports)
    for table, rep in zip(chart_tables, reports):
        ids = [int(row[0]) for row in table[1:]]
        gmax = rep.charts["gamma_max"]
        assert sorted(ids) == list(range(len(gmax)))
        assert ids == sorted(ids, key=lambda i: (-gmax[i], i))  # Γ max down, then chart id


def test_chart_table_is_cut_after_max_rows():
    mesh = two_texture_scene()
    rep = sampeff.score(mesh)
    text = page_html.chart_table(rep, max_rows=1)
    rows = [t for t in parse(text).tables[0][1:]]
    g = rep.charts["gamma_max"]
    assert len(rows) == 1 and int(rows[0][0]) == np.flatnonzero(g == g.max())[0]  # ties: by id
    assert f"{rep.defects['n_charts'] - 1} more charts" in text


def test_text_is_escaped(page):
    text, _ = page
    assert "broken&lt;1&gt;.obj" in text and "broken<1>" not in text


def test_data_uri_refuses_what_is_not_png():
    with pytest.raises(ValueError, match="data_uri: expected PNG bytes"):
        page_html.data_uri(b"GIF89a")


# ---------------------------------------------------------------- sampeff report


def test_report_command_writes_one_page_and_keeps_going_past_a_bad_file(tmp_path, capsys):
    from sampeff.cli import EXIT_INPUT, main

    files = write_scenes(tmp_path)
    no_uv = tmp_path / "nouv.obj"
    no_uv.write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
    out = tmp_path / "report.html"
    before = set(tmp_path.iterdir())
    code = main(["report", files["obj"], str(no_uv), files["udim"], "-o", str(out),
                 "--metric", "fold", "--dpi", "40"])  # fmt: skip
    assert code == EXIT_INPUT
    assert capsys.readouterr().out.strip() == str(out)
    assert set(tmp_path.iterdir()) - before == {out}  # nothing else written or left behind
    text = out.read_text(encoding="utf-8")
    p = parse(text)
    assert len(p.images) == 2  # one picture per readable mesh
    assert "nouv.obj" in text and "<h2>Errors</h2>" in text
    assert [t[0][0] for t in p.tables].count("chart") == 2


def test_compare_section_ranks_layouts_and_shows_their_uvs_side_by_side():
    # a ranking as Ranking.to_dict() / `sampeff compare --json` gives it
    mesh, _ = obj_scene()
    layouts = {"xatlas": mesh, "lscm": mesh.replace(uv=mesh.uv * [1.0, 0.5])}
    entries, pictures = [], {}
    for label, m in layouts.items():
        rep = sampeff.score(m, per_face=True)
        fig = render.show_figure(m, rep, view="uv", histogram=False, size=(300, 300))
        pictures[label] = page_html.Picture(render.png_bytes(fig), "gamma")
        entries.append({"label": label, "status": "ok", "reason": None, "time": 0.5,
                        "seam_length": 3.0, "scores": rep.scores.as_dict(),
                        "defects": dict(rep.defects)})  # fmt: skip
    entries.sort(key=lambda e: -e["scores"]["efficiency_inf"])
    for k, e in enumerate(entries, start=1):
        e["rank"] = k
    entries.append({"label": "slim", "rank": None, "status": "failed",
                    "reason": "worker killed by SIGSEGV"})  # fmt: skip
    ranking = {"source": "/x/scene.obj", "n_faces": mesh.n_faces, "rank_by": "efficiency_inf",
               "higher_is_better": True, "entries": entries}  # fmt: skip
    section = page_html.compare_section(ranking, pictures)
    text = page_html.report_page([], comparisons=[section])
    p = parse(text)
    (table,) = p.tables
    header, rows = table[0], table[1:]
    assert header[:3] == ["rank", "layout", "efficiency_inf"]
    assert [r[1] for r in rows] == [e["label"] for e in entries]  # ranked order kept
    assert rows[-1][-2:] == ["failed", "worker killed by SIGSEGV"]
    assert rows[0][2] == sampeff.report.format_number(entries[0]["scores"]["efficiency_inf"])
    assert len(p.images) == 2 and "Ranked by efficiency_inf (higher is better)" in text
    assert text.count('<div class="side"><figure>') == 1  # the pictures sit in one row
    captions = [img["alt"] for img in p.images]
    assert captions == [f"#{e['rank']} {e['label']}: gamma" for e in entries[:2]]


def test_rank_html_page_has_the_ranking_and_each_layouts_uv_picture(tmp_path, capsys):
    from sampeff.cli import EXIT_OK, main
    from sampeff.io import save_mesh

    mesh, _ = obj_scene()
    a = save_mesh(mesh, tmp_path / "artist.obj")
    b = save_mesh(mesh.replace(uv=mesh.uv * [1.0, 0.5]), tmp_path / "squashed.obj")
    out = tmp_path / "rank.html"
    code = main(["rank", a, b, "--html", str(out), "--json"])
    assert code == EXIT_OK
    doc = __import__("json").loads(capsys.readouterr().out)
    ranked = [e["label"] for e in doc["results"][0]["entries"]]
    text = out.read_text(encoding="utf-8")
    p = parse(text)
    (table,) = p.tables
    assert [r[1] for r in table[1:]] == ranked
    assert len(p.images) == 2
    for img in p.images:
        png = base64.b64decode(img["src"].split(",", 1)[1])
        assert Image.open(io.BytesIO(png)).format == "PNG"
    assert main(["rank", a, b, "--html", str(tmp_path / "x.txt")]) == 2
