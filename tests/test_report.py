"""The report of ``designer run``: one self-contained HTML file, the verdict first, every figure
captioned, opened in a real headless Chromium (issue 14, item 4).

Chromium is driven over its DevTools protocol: every request the page makes is recorded, and the
page itself says whether each image decoded (``naturalWidth``).
"""

import base64
import io
import json
import re
import shutil
import socket
import subprocess
import time
import urllib.request
from html.parser import HTMLParser
from pathlib import Path

import matplotlib.image
import numpy as np
import pytest
from conftest import EXAMPLES, IN_CI, make_spec, need_tool, one_worker, to_toml

from designer.app.report import CAPTIONS, verdict
from designer.checks import CheckResult
from designer.cli import main


class _Page(HTMLParser):
    """The report's structure: the order of the top-level blocks, images, captions, links."""

    def __init__(self):
        super().__init__()
        self.order, self.images, self.captions, self.links, self.scripts_src = [], [], [], [], []
        self._in_caption = False

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        if tag in ("h1", "h2") or (tag == "div" and a.get("class") == "verdict"):
            self.order.append(a.get("class") or tag)
        if tag == "img":
            self.images.append(a)
        if tag == "figcaption":
            self._in_caption = True
            self.captions.append("")
        if tag in ("a", "link") and "href" in a:
            self.links.append(a["href"])
        if tag == "script" and "src" in a:
            self.scripts_src.append(a["src"])

    def handle_endtag(self, tag):
        if tag == "figcaption":
            self._in_caption = False

    def handle_data(self, data):
        if self._in_caption:
            self.captions[-1] += data


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    need_tool("gcc")
    out = tmp_path_factory.mktemp("run")
    assert main(["run", str(EXAMPLES / "paper_sim.toml"), "--out", str(out)]) == 0
    return out / "paper_sim" / "report.html"


@one_worker("report")
@pytest.mark.slow
def test_report_is_one_file_verdict_first_every_figure_captioned(report):
    text = report.read_text(encoding="utf-8")
    page = _Page()
    page.feed(text)
    assert page.order[:2] == ["h1", "verdict"]  # the verdict before anything else
    assert page.order.index("verdict") < page.order.index("h2")
    # one file: every image inline, no link, stylesheet or script fetched from anywhere
    assert len(page.images) >= 12 + 7  # Figures 1-10, two per-law panels, the analysis figures
    assert all(img["src"].startswith("data:image/png;base64,") for img in page.images)
    # the only links are the contents' anchors, each to a heading of the page itself
    assert page.links and all(link.startswith("#") and f'id="{link[1:]}"' in text for link in page.links), page.links
    assert not page.scripts_src
    assert not re.search(r"""(src|href)\s*=\s*["'](?!data:|#)""", text)  # nothing fetched: data or an anchor
    # every figure has a caption that is more than its file name, and its alt text is that caption
    assert len(page.captions) == len(page.images)
    for img, cap in zip(page.images, page.captions):
        name, _, words = cap.partition(":")
        assert name.endswith(".png") and len(words.split()) >= 6, cap
        assert CAPTIONS[name.strip()] == words.strip() == img["alt"]
    # the verdict of this design: generated, verified, measured stable, no error
    top = text[text.index('class="verdict"') : text.index("</div>")]
    for what in ("generated", "verified", "stable (measured)", "checks"):
        assert f"<b>{what}</b>" in top
    assert top.count(">yes<") == 4


def test_verdict_grades_from_the_checks():
    """The verdict lines against results written here: an error says NO, a warning says look."""
    ok = CheckResult("l.sim", "t", "pass", "m", status="measured")
    warn = CheckResult("m", "t", "warning", "m", status="measured")
    err = CheckResult("req.max_limit_cycle_amplitude", "t", "error", "m", status="violated")
    v = {x["what"]: x["ok"] for x in verdict([ok, warn])}
    assert v == {"generated": True, "stable (measured)": None, "checks": None}
    v = {x["what"]: x["ok"] for x in verdict([ok, err])}
    assert v["generated"] is False and v["requirements"] is False and v["checks"] is False
    assert v["stable (measured)"] is True


@pytest.mark.slow
def test_a_warning_carries_a_hint(tmp_path):
    """A design that warns: the report's checks table has a "what to change" column for it."""
    from conftest import to_toml

    from designer.app.report import write_report
    from designer.build import build
    from designer.spec import parse_spec

    spec = parse_spec(to_toml(make_spec(**{"plant.g": "exp(x/100) - x/100"})).encode())  # (g0) unproven
    b = build(spec)
    path = write_report(tmp_path, spec, "t", b.checks)
    html = path.read_text()
    assert "what to change" in html and "input_max" in html.split("what to change", 1)[1]


# --------------------------------------------------------------------------- a real browser
def _free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _chromium():
    for name in ("chromium", "chromium-browser", "google-chrome"):
        if shutil.which(name):
            return shutil.which(name)
    return need_tool("chromium")


class _Chromium:
    """A real headless Chromium driven over its DevTools protocol (every event kept)."""

    def __init__(self, tmp_path, width=1280, height=900):
        websocket = pytest.importorskip("websocket", reason="websocket-client (a test dependency) is not installed") \
            if not IN_CI else __import__("websocket")  # fmt: skip
        port = _free_port()
        self.proc = subprocess.Popen([_chromium(), "--headless=new", "--no-sandbox", "--disable-gpu", "--no-first-run",
                                      f"--remote-debugging-port={port}", f"--user-data-dir={tmp_path / 'profile'}",
                                      f"--window-size={width},{height}", "about:blank"], stdout=subprocess.DEVNULL,
                                     stderr=subprocess.DEVNULL)  # fmt: skip
        targets = None
        for _ in range(200):
            try:
                with urllib.request.urlopen(f"http://127.0.0.1:{port}/json/list", timeout=1) as r:
                    targets = [t for t in json.load(r) if t["type"] == "page"]
                if targets:
                    break
            except OSError:
                pass
            time.sleep(0.1)
        assert targets, "chromium did not open its DevTools endpoint"
        self.ws = websocket.create_connection(targets[0]["webSocketDebuggerUrl"], timeout=60, suppress_origin=True)
        self.ids = iter(range(1, 10**6))
        self.events = []
        self.call("Emulation.setDeviceMetricsOverride", width=width, height=height, deviceScaleFactor=1, mobile=False)

    def call(self, method, **params):
        i = next(self.ids)
        self.ws.send(json.dumps({"id": i, "method": method, "params": params}))
        while True:
            msg = json.loads(self.ws.recv())
            if msg.get("id") == i:
                assert "error" not in msg, msg
                return msg.get("result", {})
            self.events.append(msg)

    def open(self, path):
        self.events = []  # a load event of the page before is not this one's
        self.call("Network.enable")
        self.call("Page.enable")
        self.call("Page.navigate", url=path.as_uri())
        deadline = time.time() + 60
        while not any(e.get("method") == "Page.loadEventFired" for e in self.events):
            assert time.time() < deadline, "the report did not finish loading"
            self.events.append(json.loads(self.ws.recv()))

    def evaluate(self, expression):
        return json.loads(self.call("Runtime.evaluate", returnByValue=True,
                                    expression=f"JSON.stringify({expression})")["result"]["value"])

    def close(self):
        self.ws.close()
        self.proc.kill()
        self.proc.wait()


@one_worker("report")
@pytest.mark.slow
def test_report_in_headless_chromium(report, tmp_path):
    """Chromium loads the file: every image decodes and nothing but the file itself is requested."""
    browser = _Chromium(tmp_path)
    try:
        browser.open(report)
        images = browser.evaluate("Array.from(document.images).map(i => [i.complete, i.naturalWidth, i.naturalHeight])")
        events, url = browser.events, report.as_uri()
    finally:
        browser.close()
    assert len(images) >= 19
    broken = [i for i, (done, w, h) in enumerate(images) if not (done and w > 0 and h > 0)]
    assert not broken, f"images that did not decode: {broken}"
    requested = [e["params"]["request"]["url"] for e in events if e.get("method") == "Network.requestWillBeSent"]
    outside = [u for u in requested if u != url and not u.startswith("data:")]
    assert url in requested and not outside, outside


LIMIT_CYCLE = make_spec(**{"controller.rho": 50.0, "controller.filter.k": 0.5})


@pytest.mark.slow
def test_a_refused_design_gets_a_report_whose_first_screen_shows_why(tmp_path, write_spec):
    """Issue 24 item 1: ``designer run`` on a limit-cycling design exits 1, generates nothing, and
    writes the report; its first screen (1280 x 900) says it was not generated and shows the cycle
    the check found -- a figure that decoded, drawn from the plant's state."""
    need_tool("gcc")
    spec = write_spec(LIMIT_CYCLE)
    out = tmp_path / "runs"
    assert main(["run", str(spec), "--out", str(out)]) == 1
    page = out / "t_ctl" / "report.html"
    assert sorted(p.name for p in page.parent.iterdir()) == ["evidence", "report.html"]  # no code
    browser = _Chromium(tmp_path, 1280, 900)
    try:
        browser.open(page)
        first = browser.evaluate("""(() => {
            const h = Array.from(document.querySelectorAll("h2")).find(e => e.textContent.startsWith("Not generated"));
            const img = Array.from(document.images).find(i => i.alt.includes("limit cycle"));
            const r = img.getBoundingClientRect();
            return {heading: h ? h.getBoundingClientRect().top : null, top: r.top, bottom: r.bottom,
                    decoded: img.complete && img.naturalWidth > 0,
                    verdict: document.getElementById("verdict").innerText};
        })()""")
        shot = base64.b64decode(browser.call("Page.captureScreenshot", format="png")["data"])
    finally:
        browser.close()
    assert "refused" in first["verdict"] and "NO" in first["verdict"]
    assert first["heading"] is not None and 0 <= first["heading"] < 900
    assert first["decoded"] and 0 <= first["top"] < 900, first
    # the screenshot's figure region is drawn, not blank: many distinct colours where the cycle is
    pixels = matplotlib.image.imread(io.BytesIO(shot))
    region = pixels[int(first["top"]):min(900, int(first["bottom"])), :, :3]
    assert region.size and len(np.unique(region.reshape(-1, 3), axis=0)) > 50


def test_the_report_has_contents_its_spec_and_who_made_it(tmp_path):
    """Issue 24 item 6: a table of contents whose every link lands on a heading of the page, the
    spec's text embedded (escaped), designer's version, the date and the host; the verdict box
    names the claims the measurements refute."""
    import html
    import platform

    from designer import __version__
    from designer.app.report import write_report
    from designer.spec import parse_spec

    text = to_toml(make_spec()) + '\n# a comment with <b>markup</b> & an ampersand\n'
    spec = parse_spec(text.encode("utf-8"))
    checks = [CheckResult("l.sim", "closed loop, measured", "pass", "m", status="measured")]
    claims = {"claims": [{"id": "l2_best", "text": "t", "verdict": "refuted", "evidence": "e"},
                         {"id": "reaching", "text": "t", "verdict": "conditional", "evidence": "e"}]}  # fmt: skip
    page = write_report(tmp_path, spec, "t", checks, claims=claims).read_text(encoding="utf-8")
    links = re.findall(r'<a href="#([^"]+)">', page[page.index('<nav class="toc"'):page.index("</nav>")])
    assert links == ["checks", "claims", "spec"], links
    for a in links:
        assert f'<h2 id="{a}">' in page, a
    spec_block = page[page.index('<pre class="spec">'):]
    assert text.strip() in html.unescape(spec_block)
    assert "<b>markup</b>" not in spec_block  # escaped, not rendered
    assert f"designer {__version__}" in page and (platform.node() or "unknown host") in page
    assert re.search(r"\d{4}-\d\d-\d\d \d\d:\d\d UTC", page)
    box = html.unescape(page[page.index('class="verdict"'):page.index("</div>")])
    assert "the paper's claims" in box and "refuted on this design: l2_best" in box


#: the report's page width (templates/report/report.html.jinja: body max-width), px
PAGE_WIDTH = 1100
#: the smallest em height of a figure's text on the page, px (7 pt at the figures' 110 dpi)
MIN_TEXT_PX = 10.0


@pytest.mark.slow
def test_every_figure_is_readable_at_page_width(tmp_path, monkeypatch):
    """Issue 24 item 6: each figure as the report shows it -- scaled to the page's width when
    wider -- has no text smaller than MIN_TEXT_PX: measured on every Text artist of every figure
    the simulation (all laws) and the analysis draw, at the dpi they are rendered at."""
    import json as _json

    from matplotlib.backends.backend_agg import FigureCanvasAgg

    import designer
    import designer.util.figures as figures

    record = tmp_path / "text.jsonl"  # the figures are drawn in forked workers: they append here
    original = figures.png

    def measured(fig, dpi=figures.DPI):
        FigureCanvasAgg(fig)
        width = fig.get_figwidth() * dpi
        scale = min(1.0, PAGE_WIDTH / width)
        texts = [t for t in fig.findobj(lambda a: hasattr(a, "get_fontsize") and hasattr(a, "get_text"))
                 if t.get_visible() and t.get_text().strip()]  # fmt: skip
        small = min(((t.get_fontsize() * dpi / 72 * scale, t.get_text()[:40]) for t in texts), default=(99.0, ""))
        title = next((a.get_title() for a in fig.axes if a.get_title()), "")
        with open(record, "a", encoding="utf-8") as f:
            f.write(_json.dumps({"figure": title, "width_px": width, "smallest": small}) + "\n")
        return original(fig, dpi)

    monkeypatch.setattr(figures, "png", measured)
    doc = make_spec(**{"check.duration": 1.0})
    doc["simulation"] = {"duration": 2.0, "x0": 0.2, "reference": "sin(t)", "disturbance": "0.2*sin(3*t)"}
    design = designer.load(to_toml(doc))
    design.simulate(compare="all", out=tmp_path / "sim")
    design.analyze(measure=False, out=tmp_path / "an")
    rows = [_json.loads(line) for line in record.read_text(encoding="utf-8").splitlines()]
    assert len(rows) >= 15, rows
    small = [r for r in rows if r["smallest"][0] < MIN_TEXT_PX]
    assert not small, small


#: the cap height of text at MIN_TEXT_PX, in screen pixels, less a pixel of rasterisation (DejaVu Sans: 0.73 em)
MIN_CAP_PX = 0.73 * MIN_TEXT_PX - 1.0


def _word_heights(shot: bytes) -> list[int]:
    """The heights in pixels of the words of a screenshot: dark, neutral, glyph-sized connected
    components (a curve is coloured or long; a dashed line's dashes are flat), joined into a word
    when they share a baseline and stand a glyph's width apart; a word is two glyphs or more."""
    from scipy import ndimage

    rgb = matplotlib.image.imread(io.BytesIO(shot))[..., :3].astype(float)
    hi, lo = rgb.max(axis=2), rgb.min(axis=2)
    labels, _ = ndimage.label((hi < 0.5) & (hi - lo < 0.15), structure=np.ones((3, 3)))
    glyphs = sorted((s[0].stop, s[1].start, s[1].stop, s[0].start) for s in ndimage.find_objects(labels)
                    if 3 <= s[0].stop - s[0].start <= 40 and s[1].stop - s[1].start <= 2 * (s[0].stop - s[0].start) + 1)  # fmt: skip
    heights, used = [], [False] * len(glyphs)
    for i, (bottom, _, right, top) in enumerate(glyphs):
        if used[i]:
            continue
        used[i], count, grew = True, 1, True
        while grew:
            grew = False
            for j, (b, left, r, t) in enumerate(glyphs):
                if not used[j] and abs(b - bottom) <= 1 and -1 <= left - right <= 0.6 * max(bottom - top, b - t) + 1:
                    used[j], count, grew, right, top = True, count + 1, True, max(right, r), min(top, t)
        if count >= 2:
            heights.append(bottom - top)
    return heights


def _smallest_text(heights: list[int]) -> float:
    """A figure's smallest text: the tenth percentile of its word heights (a stray pair of marks
    that happens to look like a word does not decide it)."""
    return float(np.percentile(heights, 10))


def _screenshots(browser, path) -> list[tuple[str, bytes]]:
    """Every image of the page as the browser shows it: (alt, PNG of its box at 1 px per CSS px)."""
    browser.open(path)
    boxes = browser.evaluate("Array.from(document.images).map(i => { const r = i.getBoundingClientRect(); "
                             "return [i.alt, r.left + scrollX, r.top + scrollY, r.width, r.height]; })")  # fmt: skip
    out = []
    for alt, x, y, w, h in boxes:
        clip = {"x": x, "y": y, "width": w, "height": h, "scale": 1}
        shot = browser.call("Page.captureScreenshot", format="png", captureBeyondViewport=True, clip=clip)
        out.append((alt, base64.b64decode(shot["data"])))
    return out


def _control_page(tmp_path, em_px: float) -> Path:
    """A page of the report's layout with one figure whose every text is em_px pixels high on the page."""
    import matplotlib.pyplot as plt

    dpi, width_in = 110, 10.0  # the report's dpi; the figure fills the 1100 px page
    fig, ax = plt.subplots(figsize=(width_in, 4.0), dpi=dpi)
    t = np.linspace(0.0, 10.0, 400)
    ax.plot(t, np.sin(t), label="x")
    ax.plot(t, np.cos(t), "k--", label="x_d")
    pt = em_px * 72.0 / dpi
    ax.tick_params(labelsize=pt)
    ax.set_xlabel("time t [s]", fontsize=pt)
    ax.set_ylabel("position error e1 [m]", fontsize=pt)
    ax.set_title("the control figure", fontsize=pt)
    ax.legend(fontsize=pt)
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi)
    plt.close(fig)
    data = base64.b64encode(buf.getvalue()).decode("ascii")
    page = tmp_path / f"control_{em_px:g}.html"
    page.write_text("<html><body style='max-width:1100px;margin:2em auto'><figure style='margin:0'>"
                    f"<img alt='control' style='width:100%' src='data:image/png;base64,{data}'></figure></body></html>")  # fmt: skip
    return page


@one_worker("report")
@pytest.mark.slow
def test_every_figure_is_readable_in_the_browser(report, tmp_path):
    """Issue 24 item 6, as a reader sees it: Chromium lays the report out at 1280 px, each figure
    is cut from its screenshot, and the height of its text is measured in the pixels on the
    screen -- no figure's smaller text under the cap height of MIN_TEXT_PX.  The same measurement
    on a figure drawn at a known text size says that size (the control: it fails at 6 px and
    passes at MIN_TEXT_PX), so the test can see small text."""
    browser = _Chromium(tmp_path, 1280, 900)
    try:
        shots = _screenshots(browser, report)
        controls = {em: _screenshots(browser, _control_page(tmp_path, em))[0][1] for em in (6.0, MIN_TEXT_PX)}
    finally:
        browser.close()
    small, large = (_smallest_text(_word_heights(controls[em])) for em in (6.0, MIN_TEXT_PX))
    assert small < MIN_CAP_PX <= large, (small, large, MIN_CAP_PX)
    assert len(shots) >= 15
    unreadable = []
    for alt, shot in shots:
        heights = _word_heights(shot)
        if heights and _smallest_text(heights) < MIN_CAP_PX:
            unreadable.append((alt[:60], _smallest_text(heights), len(heights)))
    assert not unreadable, f"figures whose text is under {MIN_CAP_PX:.1f} px on the page: {unreadable}"
    assert sum(bool(_word_heights(s)) for _, s in shots) >= 0.8 * len(shots), "the text of most figures was not found"
