"""report.html in a real browser: headless Chromium (Debian's `chromium`, installed by
scripts/test) loads the pages `trical identify --html` and `trical validate --html
--report` write from a quick simulated calibration, driven over the DevTools protocol.

Checked by the browser, not by the code that wrote the page: no console error, exception
or failed load; no request other than the file itself (self-contained); every figure
and its SVG laid out at a non-zero size, as many as the report's content calls for, with
text labels laid out; no horizontal overflow on a phone-sized viewport; a screenshot
that is not blank; and `--print-to-pdf`, whose page 1 `pdftoppm` turns into a non-blank
PNG. Without chromium the test skips, except on CI (env `CI` set), where it fails.

This file uses no fixture of conftest.py, so it also runs without the Python package:
`pytest --noconftest tests/python/test_report_html.py`.
"""

from __future__ import annotations

import base64
import io
import json
import os
import shutil
import subprocess
import tempfile
import time
import urllib.request
from pathlib import Path

import pytest

REPO_ROOT = Path(__file__).resolve().parents[2]
DATA = REPO_ROOT / "data"
TIMEOUT_S = 60


def need(tool: str) -> str:
    path = shutil.which(tool)
    if path is None:
        message = f"{tool} not found (Debian: apt-get install chromium poppler-utils; scripts/test does)"
        if os.environ.get("CI"):
            pytest.fail(message + " — required on CI")
        pytest.skip(message)
    return path


def trical_binary() -> str:
    for p in (REPO_ROOT / "target" / "debug" / "trical", REPO_ROOT / "target" / "release" / "trical"):
        if p.is_file():
            return str(p)
    found = shutil.which("trical")
    if found is None:
        if os.environ.get("CI"):
            pytest.fail("no trical binary built (cargo build -p trical-cli)")
        pytest.skip("no trical binary built (cargo build -p trical-cli)")
    return found


def run(args: list[str]) -> subprocess.CompletedProcess[str]:
    r = subprocess.run(args, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, f"{args}: {r.stderr}"
    return r


@pytest.fixture(scope="module")
def pages(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path | dict]:
    """identify --html and validate --html --report on simulated balls and tracker points."""
    exe = trical_binary()
    d = tmp_path_factory.mktemp("report")
    truth = DATA / "robots" / "kr6-r700-sixx-thesis.toml"
    nominal = DATA / "robots" / "kr6-r700-sixx.toml"
    artifact = DATA / "artifacts" / "thesis-4ball.toml"
    run([exe, "simulate", "balls", "--truth", str(truth), "--artifact", str(artifact),
         "--per-ball", "20", "--seed", "11", "--out", str(d / "m.csv"), "-q"])
    run([exe, "simulate", "points", "--truth", str(truth), "--n", "150", "--seed", "5",
         "--out", str(d / "v.csv"), "-q"])
    run([exe, "identify", "--robot", str(nominal), "--artifact", str(artifact),
         "--measurements", str(d / "m.csv"), "--out", str(d / "cal.toml"),
         "--report", str(d / "report.json"), "--html", str(d / "identify.html"), "-q"])
    run([exe, "validate", "--nominal", str(nominal), "--calibrated", str(d / "cal.toml"),
         "--points", str(d / "v.csv"), "--report", str(d / "report.json"),
         "--html", str(d / "validate.html"), "-q"])
    report = json.loads((d / "report.json").read_text())
    return {"identify": d / "identify.html", "validate": d / "validate.html", "report": report}


def expected_figures(report: dict, with_validation: bool) -> int:
    """From the report's content: one parameter figure per unit, residuals, correlations,
    the prediction; with validation points two histograms and two workspace views."""
    units = {p["unit"] for p in report["parameters"]}
    n = len(units) + 1 + 1 + (1 if "prediction" in report else 0)
    return n + (4 if with_validation else 0)


class DevTools:
    """One page target of a headless Chromium, over its DevTools WebSocket."""

    def __init__(self, ws_url: str) -> None:
        import websocket  # websocket-client (tests/python/requirements.txt)

        self.ws = websocket.create_connection(ws_url, timeout=TIMEOUT_S, suppress_origin=True)
        self.next_id = 0
        self.events: list[dict] = []

    def call(self, method: str, **params: object) -> dict:
        self.next_id += 1
        me = self.next_id
        self.ws.send(json.dumps({"id": me, "method": method, "params": params}))
        deadline = time.monotonic() + TIMEOUT_S
        while time.monotonic() < deadline:
            msg = json.loads(self.ws.recv())
            if msg.get("id") == me:
                assert "error" not in msg, f"{method}: {msg['error']}"
                return msg.get("result", {})
            if "method" in msg:
                self.events.append(msg)
        raise TimeoutError(method)

    def wait_for(self, event: str) -> dict:
        deadline = time.monotonic() + TIMEOUT_S
        for e in self.events:
            if e["method"] == event:
                return e
        while time.monotonic() < deadline:
            msg = json.loads(self.ws.recv())
            if "method" in msg:
                self.events.append(msg)
                if msg["method"] == event:
                    return msg
        raise TimeoutError(event)

    def evaluate(self, js: str) -> object:
        r = self.call("Runtime.evaluate", expression=js, returnByValue=True, awaitPromise=True)
        assert "exceptionDetails" not in r, r["exceptionDetails"]
        return r["result"]["value"]

    def close(self) -> None:
        self.ws.close()


@pytest.fixture(scope="module")
def chromium() -> str:
    return need("chromium")


@pytest.fixture
def browser(chromium: str):
    """A headless Chromium with a DevTools port (its own profile folder); killed after."""
    profile = tempfile.mkdtemp(prefix="trical-chromium-")
    proc = subprocess.Popen(
        [chromium, "--headless", "--no-sandbox", "--disable-gpu", "--no-first-run",
         "--no-default-browser-check", "--remote-debugging-port=0",
         "--remote-allow-origins=*", f"--user-data-dir={profile}", "--window-size=1200,900",
         "about:blank"],
        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
    )
    try:
        port_file = Path(profile) / "DevToolsActivePort"
        deadline = time.monotonic() + TIMEOUT_S
        while not (port_file.is_file() and port_file.read_text().strip()):
            assert proc.poll() is None, "chromium exited at start"
            assert time.monotonic() < deadline, "chromium did not open its DevTools port"
            time.sleep(0.1)
        port = int(port_file.read_text().split()[0])
        with urllib.request.urlopen(f"http://127.0.0.1:{port}/json/list", timeout=TIMEOUT_S) as r:
            targets = json.load(r)
        page = next(t for t in targets if t["type"] == "page")
        dt = DevTools(page["webSocketDebuggerUrl"])
        try:
            yield dt
        finally:
            dt.close()
    finally:
        proc.kill()
        proc.wait(timeout=TIMEOUT_S)
        shutil.rmtree(profile, ignore_errors=True)


FIGURES_JS = """JSON.stringify([...document.querySelectorAll('figure')].map(f => {
  const r = f.getBoundingClientRect();
  const s = f.querySelector('svg');
  const q = s ? s.getBoundingClientRect() : {width: 0, height: 0};
  const texts = s ? [...s.querySelectorAll('text')].filter(t => t.textContent.trim()) : [];
  const laid = texts.filter(t => t.getBBox().width > 0 && t.getBBox().height > 0).length;
  return {w: r.width, h: r.height, sw: q.width, sh: q.height, texts: texts.length, laid};
}))"""


def not_blank(png: bytes) -> tuple[int, float]:
    """(distinct colours, fraction of pixels that are not white) of a PNG."""
    from PIL import Image

    im = Image.open(io.BytesIO(png)).convert("RGB")
    colours = im.getcolors(maxcolors=1 << 20) or []
    px = im.width * im.height
    white = sum(n for n, c in colours if min(c) >= 250)
    return len(colours), 1.0 - white / px


def load(dt: DevTools, page: Path) -> None:
    for domain in ("Runtime", "Log", "Page", "Network"):
        dt.call(f"{domain}.enable")
    dt.call("Page.navigate", url=page.as_uri())
    dt.wait_for("Page.loadEventFired")


def problems(dt: DevTools, page: Path) -> list[str]:
    """Console errors, exceptions, log errors and requests other than the page itself."""
    out = []
    for e in dt.events:
        m, p = e["method"], e.get("params", {})
        if m == "Runtime.consoleAPICalled" and p.get("type") in ("error", "assert", "warning"):
            out.append(f"console {p['type']}: {p.get('args')}")
        elif m == "Runtime.exceptionThrown":
            out.append(f"exception: {p.get('exceptionDetails')}")
        elif m == "Log.entryAdded" and p.get("entry", {}).get("level") in ("error", "warning"):
            out.append(f"log: {p['entry'].get('text')} {p['entry'].get('url', '')}")
        elif m == "Network.requestWillBeSent" and p["request"]["url"] != page.as_uri():
            out.append(f"request: {p['request']['url']}")
        elif m == "Network.loadingFailed":
            out.append(f"load failed: {p}")
    return out


@pytest.mark.parametrize("which,with_validation", [("validate", True), ("identify", False)])
def test_the_report_renders_in_chromium(
    browser: DevTools, pages: dict, which: str, with_validation: bool, tmp_path: Path
) -> None:
    page = pages[which]
    load(browser, page)
    figures = json.loads(browser.evaluate(FIGURES_JS))
    assert len(figures) == expected_figures(pages["report"], with_validation), figures
    for k, f in enumerate(figures):
        assert f["w"] > 0 and f["h"] > 0 and f["sw"] > 0 and f["sh"] > 0, (k, f)
        # Axis labels and titles are laid out by the browser (plotters has no fonts).
        assert f["texts"] > 3 and f["laid"] == f["texts"], (k, f)
    shot = browser.call("Page.captureScreenshot", format="png")
    png = base64.b64decode(shot["data"])
    (tmp_path / f"{which}.png").write_bytes(png)
    colours, ink = not_blank(png)
    assert colours > 50 and ink > 0.02, (colours, ink)
    # A phone: the page fits the width (tables scroll inside their own box).
    browser.call("Emulation.setDeviceMetricsOverride", width=390, height=844,
                 deviceScaleFactor=2, mobile=True)
    browser.call("Page.reload")
    time.sleep(0.5)
    width = browser.evaluate("document.documentElement.scrollWidth")
    assert width <= 391, width
    svg_widths = json.loads(browser.evaluate(
        "JSON.stringify([...document.querySelectorAll('figure svg')].map(s => s.getBoundingClientRect().width))"))
    assert svg_widths and max(svg_widths) <= 390, svg_widths
    assert problems(browser, page) == []


def test_the_report_prints_to_pdf(chromium: str, pages: dict, tmp_path: Path) -> None:
    pdftoppm = need("pdftoppm")
    pdf = tmp_path / "report.pdf"
    profile = tmp_path / "profile"
    r = subprocess.run(
        [chromium, "--headless", "--no-sandbox", "--disable-gpu", "--no-pdf-header-footer",
         f"--user-data-dir={profile}", f"--print-to-pdf={pdf}", pages["validate"].as_uri()],
        capture_output=True, text=True, timeout=120,
    )
    assert r.returncode == 0 and pdf.is_file(), r.stderr
    assert pdf.read_bytes()[:5] == b"%PDF-"
    out = tmp_path / "page1"
    r = subprocess.run([pdftoppm, "-png", "-f", "1", "-l", "1", "-r", "50", "-singlefile",
                        str(pdf), str(out)], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    colours, ink = not_blank((tmp_path / "page1.png").read_bytes())
    assert colours > 20 and ink > 0.02, (colours, ink)
