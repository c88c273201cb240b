"""Formulas typeset offline: the docs' bundled KaTeX renders every formula of docs/math.md, and the
report's formulas are SVG images typeset at build time, both in headless Chromium with the network off
(no request leaves file://)."""

import json
import pathlib
import re
import shutil
import subprocess
import time
import urllib.request

import pytest

from pkmsens.report import page as P

ROOT = pathlib.Path(__file__).resolve().parents[2]
KATEX = ROOT / "docs" / "javascripts"


def test_report_formulas_are_svg_in_the_html_and_tex_in_the_markdown():
    sec = P.Section("s", "S").math(r"C = -\mathbf{A}^{-1}\mathbf{B}").math(r"\mu_k = \sqrt{x}").p("after")
    md = P.render_markdown("T", "sub", [sec])
    assert "$$ C = -\\mathbf{A}^{-1}\\mathbf{B} $$" in md
    html = P.render_html("T", md)
    svgs = re.findall(r'<svg class="formula" role="img" aria-label="([^"]*)".*?</svg>', html, flags=re.S)
    assert len(svgs) == 2 and "mathbf" in svgs[0]
    assert "$$" not in html and "<?xml" not in html and "<metadata>" not in html
    # self-contained: every reference inside the formulas is to an id of the page, unique on it
    ids = re.findall(r'id="([^"]+)"', html)
    assert len(ids) == len(set(ids))
    for target in re.findall(r'(?:href|src)="([^"]+)"', html):
        assert target.startswith("#") and target[1:] in ids, target
    assert "<path" in html


def test_bundle_is_small_complete_and_licensed():
    k = KATEX / "katex"
    assert (k / "LICENSE").read_text().startswith("The MIT License")
    css = (k / "katex.min.css").read_text()
    fonts = set(re.findall(r"url\(fonts/([^)]+)\)", css))
    assert fonts and all(f.endswith(".woff2") for f in fonts)
    assert fonts == {p.name for p in (k / "fonts").iterdir()}  # every referenced font vendored, nothing else
    size = sum(p.stat().st_size for p in k.rglob("*") if p.is_file())
    assert size < 700_000
    mk = (ROOT / "mkdocs.yml").read_text()
    assert "cdn." not in mk and "https://" not in mk.split("extra_javascript", 1)[1].split("exclude_docs", 1)[0]


class Cdp:
    def __init__(self, url):
        import websocket

        self.ws = websocket.create_connection(url, timeout=60)
        self.n = 0
        self.events = []

    def call(self, method, **params):
        self.n += 1
        self.ws.send(json.dumps({"id": self.n, "method": method, "params": params}))
        while True:
            msg = json.loads(self.ws.recv())
            if msg.get("id") == self.n:
                return msg.get("result", {})
            self.events.append(msg)

    def eval(self, expr, await_promise=False):
        r = self.call("Runtime.evaluate", expression=expr, returnByValue=True, awaitPromise=await_promise)
        return r["result"].get("value")


@pytest.fixture(scope="module")
def browser(tmp_path_factory):
    pytest.importorskip("websocket")
    subprocess.run(["bash", str(ROOT / "scripts/ensure_chromium.sh")], check=True, timeout=900)
    prof = tmp_path_factory.mktemp("chrome-profile-formulas")
    proc = subprocess.Popen(
        ["chromium", "--headless=new", "--no-sandbox", "--disable-gpu", "--remote-debugging-port=0",
         f"--user-data-dir={prof}", "--window-size=1200,1200", "about:blank"],
        stderr=subprocess.PIPE,
        text=True,
    )  # fmt: skip
    try:
        port, t0 = None, time.time()
        while port is None and time.time() - t0 < 60:
            m = re.search(r"ws://127\.0\.0\.1:(\d+)/", proc.stderr.readline())
            port = int(m.group(1)) if m else None
        assert port, "chromium did not start its DevTools server"
        targets = json.loads(urllib.request.urlopen(f"http://127.0.0.1:{port}/json/list", timeout=30).read())
        cdp = Cdp(next(t["webSocketDebuggerUrl"] for t in targets if t["type"] == "page"))
        for dom in ("Runtime", "Log", "Page", "Network"):
            cdp.call(f"{dom}.enable")
        cdp.call(
            "Network.emulateNetworkConditions", offline=True, latency=0, downloadThroughput=-1, uploadThroughput=-1
        )
        yield cdp
        cdp.ws.close()
    finally:
        proc.kill()
        proc.wait()
        proc.stderr.close()


def load(cdp, path):
    cdp.events.clear()
    cdp.call("Page.navigate", url=path.as_uri())
    t0 = time.time()
    while time.time() - t0 < 60:
        if cdp.eval("document.readyState") == "complete":
            break
        time.sleep(0.2)
    cdp.eval("document.fonts.ready.then(() => true)", await_promise=True)
    requests = [e["params"]["request"]["url"] for e in cdp.events if e.get("method") == "Network.requestWillBeSent"]
    errors = [
        e
        for e in cdp.events
        if e.get("method") == "Runtime.exceptionThrown"
        or (e.get("method") == "Log.entryAdded" and e["params"]["entry"]["level"] == "error")
        or (e.get("method") == "Runtime.consoleAPICalled" and e["params"]["type"] == "error")
    ]
    return requests, errors


def test_every_formula_of_the_math_page_renders_offline(browser, tmp_path):
    markdown = pytest.importorskip("markdown")
    pytest.importorskip("pymdownx")
    body = markdown.markdown(
        (ROOT / "docs" / "math.md").read_text(encoding="utf-8"),
        extensions=["pymdownx.arithmatex", "tables", "attr_list"],
        extension_configs={"pymdownx.arithmatex": {"generic": True}},
    )
    body = re.sub(r"<img [^>]*>", "", body)  # the page's figures are drawn by the docs build, not here
    shutil.copytree(KATEX, tmp_path / "javascripts")
    (tmp_path / "math.html").write_text(
        '<!DOCTYPE html><html><head><meta charset="utf-8">'
        '<link rel="stylesheet" href="javascripts/katex/katex.min.css">'
        '<script src="javascripts/katex/katex.min.js"></script>'
        '<script src="javascripts/katex/auto-render.min.js"></script>'
        '<script src="javascripts/katex.js"></script></head><body>' + body + "</body></html>",
        encoding="utf-8",
    )
    requests, errors = load(browser, tmp_path / "math.html")
    n = browser.eval("document.querySelectorAll('.arithmatex').length")
    rendered = browser.eval("document.querySelectorAll('.arithmatex .katex').length")
    bad = browser.eval("[...document.querySelectorAll('.katex-error')].map(e => e.textContent)")
    fonts = browser.eval("[...document.fonts].filter(f => f.status === 'loaded').map(f => f.family)")
    assert n > 50 and rendered == n and bad == [], bad
    assert any("KaTeX" in f for f in fonts), fonts
    assert requests and all(u.startswith("file://") for u in requests), [u for u in requests if "file://" not in u]
    assert errors == []


def test_report_formulas_render_offline(browser, tmp_path):
    secs = [
        P.Section("a", "A")
        .math(r"C = -\mathbf{A}^{-1}\mathbf{B}")
        .math(r"\nu_r = \arccos\frac{\mathrm{tr}\,Q_r - 1}{2}")
    ]
    (tmp_path / "index.html").write_text(P.render_html("T", P.render_markdown("T", "s", secs)), encoding="utf-8")
    requests, errors = load(browser, tmp_path / "index.html")
    widths = browser.eval("[...document.querySelectorAll('svg.formula')].map(s => s.getBoundingClientRect().width)")
    drawn = browser.eval("[...document.querySelectorAll('svg.formula')].map(s => s.querySelectorAll('use').length)")
    assert len(widths) == 2 and all(w > 20 for w in widths) and all(n > 3 for n in drawn)
    assert all(u.startswith(("file://", "data:")) for u in requests), requests
    assert errors == []
