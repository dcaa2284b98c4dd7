"""The report of ``designer run``: one self-contained HTML file, the verdict first, every figure
captioned, opened in a real headless Chromium (issue 14, item 4).

Chromium is driven over its DevTools protocol: every request the page makes is recorded, and the
page itself says whether each image decoded (``naturalWidth``).
"""

import json
import re
import shutil
import socket
import subprocess
import time
import urllib.request
from html.parser import HTMLParser

import pytest

from conftest import EXAMPLES, IN_CI, make_spec, need_tool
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
    assert not page.links and not page.scripts_src
    assert not re.search(r"""(src|href)\s*=\s*["'](?!data:)""", text)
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


def test_a_warning_carries_a_hint(tmp_path):
    """A design that warns: the report's checks table has a "what to change" column for it."""
    from designer.app.report import write_report
    from designer.build import build
    from designer.spec import parse_spec
    from conftest import to_toml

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


@pytest.mark.slow
def test_report_in_headless_chromium(report, tmp_path):
    """Chromium loads the file: every image decodes and nothing but the file itself is requested."""
    websocket = pytest.importorskip("websocket", reason="websocket-client (a test dependency) is not installed") \
        if not IN_CI else __import__("websocket")  # fmt: skip
    exe = _chromium()
    port = _free_port()
    proc = subprocess.Popen([exe, "--headless=new", "--no-sandbox", "--disable-gpu", "--no-first-run",
                             f"--remote-debugging-port={port}", f"--user-data-dir={tmp_path / 'profile'}",
                             "about:blank"], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)  # fmt: skip
    try:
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
        ws = websocket.create_connection(targets[0]["webSocketDebuggerUrl"], timeout=60, suppress_origin=True)
        ids = iter(range(1, 10**6))
        events = []

        def call(method, **params):
            i = next(ids)
            ws.send(json.dumps({"id": i, "method": method, "params": params}))
            while True:
                msg = json.loads(ws.recv())
                if msg.get("id") == i:
                    assert "error" not in msg, msg
                    return msg.get("result", {})
                events.append(msg)

        call("Network.enable")
        call("Page.enable")
        url = report.as_uri()
        call("Page.navigate", url=url)
        deadline = time.time() + 60
        while not any(e.get("method") == "Page.loadEventFired" for e in events):
            assert time.time() < deadline, "the report did not finish loading"
            events.append(json.loads(ws.recv()))
        res = call("Runtime.evaluate", returnByValue=True, expression=(
            "JSON.stringify(Array.from(document.images).map(i => [i.complete, i.naturalWidth, i.naturalHeight]))"))
        images = json.loads(res["result"]["value"])
        ws.close()
    finally:
        proc.kill()
        proc.wait()
    assert len(images) >= 19
    broken = [i for i, (done, w, h) in enumerate(images) if not (done and w > 0 and h > 0)]
    assert not broken, f"images that did not decode: {broken}"
    requested = [e["params"]["request"]["url"] for e in events if e.get("method") == "Network.requestWillBeSent"]
    outside = [u for u in requested if u != url and not u.startswith("data:")]
    assert url in requested and not outside, outside
