"""The report page in a real browser (Debian's chromium, headless, driven over the DevTools
protocol with websocket-client): every image decodes, every internal link and anchor resolves,
no console errors; a screenshot goes into the test output folder."""
import base64
import json
import pathlib
import re
import subprocess
import sys
import time
import urllib.request

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]

CHECK = r"""(() => {
  const imgs = [...document.images].map(i => ({src: i.getAttribute('src'), ok: i.complete && i.naturalWidth > 0}));
  const ids = new Set([...document.querySelectorAll('[id]')].map(e => e.id));
  const links = [...document.querySelectorAll('a[href]')].map(a => a.getAttribute('href'));
  const badAnchors = links.filter(h => h.startsWith('#') && !ids.has(h.slice(1)));
  return JSON.stringify({imgs, badAnchors, links, viewport: !!document.querySelector('meta[name=viewport]')});
})()"""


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


@pytest.fixture(scope="module")
def page(tmp_path_factory):
    subprocess.run(["bash", str(ROOT / "scripts/ensure_chromium.sh")], check=True, timeout=900)
    out = tmp_path_factory.mktemp("browser") / "report"
    r = subprocess.run([sys.executable, "-m", "pkmsens", "reproduce", "--quick", "--no-progress", "--out", str(out),
                        "--format", "both"], capture_output=True, text=True, timeout=900)
    assert r.returncode == 0, r.stderr
    prof = tmp_path_factory.mktemp("chrome-profile")
    proc = subprocess.Popen(["chromium", "--headless=new", "--no-sandbox", "--disable-gpu", "--remote-debugging-port=0",
                             f"--user-data-dir={prof}", "--window-size=1280,1600", "about:blank"],
                            stderr=subprocess.PIPE, text=True)
    try:
        port = None
        t0 = time.time()
        while port is None and time.time() - t0 < 60:
            line = proc.stderr.readline()
            m = re.search(r"ws://127\.0\.0\.1:(\d+)/", line)
            if m:
                port = int(m.group(1))
        assert port, "chromium did not start its DevTools server"
        targets = json.loads(urllib.request.urlopen(f"http://127.0.0.1:{port}/json/list", timeout=30).read())
        ws = next(t["webSocketDebuggerUrl"] for t in targets if t["type"] == "page")
        cdp = Cdp(ws)
        cdp.call("Runtime.enable")
        cdp.call("Log.enable")
        cdp.call("Page.enable")
        cdp.call("Page.navigate", url=(out / "index.html").as_uri())
        t0 = time.time()
        while time.time() - t0 < 120:
            state = cdp.call("Runtime.evaluate", expression="document.readyState + ':' + "
                             "[...document.images].every(i => i.complete)", returnByValue=True)
            if state["result"]["value"] == "complete:true":
                break
            time.sleep(0.3)
        res = json.loads(cdp.call("Runtime.evaluate", expression=CHECK, returnByValue=True)["result"]["value"])
        shot = cdp.call("Page.captureScreenshot", format="png")
        (out.parent / "screenshot.png").write_bytes(base64.b64decode(shot["data"]))
        errors = [e for e in cdp.events if e.get("method") == "Runtime.exceptionThrown"
                  or (e.get("method") == "Log.entryAdded" and e["params"]["entry"]["level"] == "error")
                  or (e.get("method") == "Runtime.consoleAPICalled" and e["params"]["type"] == "error")]
        cdp.ws.close()
        yield {"out": out, "res": res, "errors": errors}
    finally:
        proc.kill()
        proc.wait()
        proc.stderr.close()


def test_every_image_decodes(page):
    imgs = page["res"]["imgs"]
    assert len(imgs) >= 30
    assert all(i["ok"] for i in imgs), [i["src"] for i in imgs if not i["ok"]]


def test_links_and_anchors_resolve_and_no_console_errors(page):
    assert page["res"]["badAnchors"] == []
    for href in page["res"]["links"]:
        if not href.startswith("#"):
            assert (page["out"] / href).exists(), href
    assert page["res"]["viewport"]
    assert page["errors"] == []
    shot = page["out"].parent / "screenshot.png"
    assert shot.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and shot.stat().st_size > 10_000
