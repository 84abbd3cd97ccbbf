"""The workbench in a real browser (issue 13): Playwright for Python driving Debian's chromium.

Starts `uavcoop serve --port 0` (the binary from $UAVCOOP_BIN), loads the page and checks what
a user sees: every route of the paper mission drawn, the timeline playing, a click on a UAV's
route adding a pop-up that changes that UAV's route, a broken scenario dropped on the page
answered with the loader's field and line. Any console error or page error fails the test.
Screenshots go to $UAVCOOP_SHOTS (default target/browser-shots/). The large-scenario test prints
load and pop-up timings (10 000 threats, 50 UAVs, 10 targets, 120 km x 90 km).
"""

import json
import math
import os
import pathlib
import subprocess
import time
import urllib.request

import pytest
from playwright.sync_api import sync_playwright

ROOT = pathlib.Path(__file__).resolve().parents[2]
BIN = os.environ.get("UAVCOOP_BIN", str(ROOT / "target" / "release" / "uavcoop"))
CHROMIUM = os.environ.get("UAVCOOP_CHROMIUM", "/usr/bin/chromium")
SHOTS = pathlib.Path(os.environ.get("UAVCOOP_SHOTS", str(ROOT / "target" / "browser-shots")))
# Chromium logs every non-2xx fetch as a console error; the one refusal a test provokes on
# purpose (the broken scenario's 400) is the only one allowed, and only where it is provoked.
EXPECTED_400 = "Failed to load resource: the server responded with a status of 400"


class Server:
    def __init__(self, *args, startup_s=120):
        self.proc = subprocess.Popen(
            [BIN, "serve", "--port", "0", *args], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
        )
        deadline = time.time() + startup_s
        line = ""
        while time.time() < deadline:
            line = self.proc.stdout.readline()
            if line.startswith("http://") or self.proc.poll() is not None:
                break
        if not line.startswith("http://"):
            self.proc.kill()
            raise RuntimeError(f"uavcoop serve printed no URL: {line!r} {self.proc.stderr.read()}")
        self.url = line.strip()
        assert self.url.startswith("http://127.0.0.1:"), self.url

    def get(self, path):
        with urllib.request.urlopen(self.url + path.lstrip("/"), timeout=120) as r:
            return json.load(r)

    def stop(self):
        self.proc.terminate()
        try:
            self.proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            self.proc.kill()


@pytest.fixture(scope="module")
def browser():
    with sync_playwright() as p:
        b = p.chromium.launch(executable_path=CHROMIUM, args=["--no-sandbox"])
        yield b
        b.close()


class Page:
    """A page with its console and page errors collected."""

    def __init__(self, browser, url):
        self.page = browser.new_page(viewport={"width": 1400, "height": 860})
        self.errors = []
        self.allowed = []
        self.page.on("console", lambda m: self._console(m))
        self.page.on("pageerror", lambda e: self.errors.append(f"page error: {e}"))
        t0 = time.perf_counter()
        self.page.goto(url)
        self.page.wait_for_function("window.uavcoop && window.uavcoop.ready", timeout=120_000)
        self.ready_s = time.perf_counter() - t0

    def _console(self, m):
        if m.type != "error":
            return
        if any(m.text.startswith(a) for a in self.allowed):
            return
        self.errors.append(f"console error: {m.text}")

    def shot(self, name):
        SHOTS.mkdir(parents=True, exist_ok=True)
        self.page.screenshot(path=str(SHOTS / name))

    def check_clean(self):
        assert not self.errors, "\n".join(self.errors)


def pose_along(route, s):
    """Position at arc length s (m) along a plan.json route's trajectory."""
    for p in route["trajectory"]:
        if s <= p["length"]:
            (x, y), h, k = p["start"], p["heading"], p["curvature"]
            if abs(k) < 1e-12:
                return [x + s * math.cos(h), y + s * math.sin(h)]
            return [x + (math.sin(h + k * s) - math.sin(h)) / k, y - (math.cos(h + k * s) - math.cos(h)) / k]
        s -= p["length"]
    raise ValueError("beyond the route")


def click_popup_ahead(page, server, uav, t):
    """Seek to t, click on `uav`'s t = 0 route well ahead of it, wait for the redraw; returns the
    clicked world point and the page's timings."""
    plan = server.get("/api/plan")
    route = next(r for r in plan["routes"] if r["uav"] == uav)
    speed = next(u["speed"] for u in plan["scenario"]["uav"] if u["id"] == uav)
    total = sum(p["length"] for p in route["trajectory"])
    s = min(speed * t + 0.4 * (total - speed * t), total - 1.0)
    point = pose_along(route, s)
    page.page.evaluate(f"window.uavcoop.seek({t})")
    px, py = page.page.evaluate(f"window.uavcoop.worldToScreen({json.dumps(point)})")
    page.page.evaluate("window.uavcoop.timings.popup = null")
    page.page.mouse.click(px, py)
    page.page.wait_for_function("window.uavcoop.timings.popup", timeout=300_000)
    return point, page.page.evaluate("window.uavcoop.timings.popup")


def test_paper_mission(browser):
    server = Server()
    try:
        page = Page(browser, server.url)
        plan = server.get("/api/plan")
        assert page.page.evaluate("window.uavcoop.routes") == len(plan["routes"]) == 6
        # The favicon is the page's own (a missing one is a console error).
        assert page.page.evaluate("fetch('/favicon.ico').then(r => r.status)") == 200
        page.shot("paper-t0.png")

        # The optional heat map of J: the map's pixels beside a threat change when it is on.
        th = plan["scenario"]["threat"][0]["position"]
        px, py = page.page.evaluate(f"window.uavcoop.worldToScreen({json.dumps([th[0] + 250.0, th[1]])})")
        pixel = (f"(() => {{ const c = document.getElementById('map'); const d = window.devicePixelRatio || 1; "
                 f"return Array.from(c.getContext('2d').getImageData(Math.round({px} * d), Math.round({py} * d), 1, 1).data); }})()")
        before = page.page.evaluate(pixel)
        page.page.click("#show-heat")
        page.page.wait_for_function(
            f"() => {{ const p = {pixel}; const b = {json.dumps(before)}; return p.some((v, k) => Math.abs(v - b[k]) > 10); }}",
            timeout=10_000,
        )
        page.shot("paper-heatmap.png")
        page.page.click("#show-heat")
        page.page.wait_for_function(f"() => {{ const p = {pixel}; const b = {json.dumps(before)}; return p.every((v, k) => v === b[k]); }}", timeout=10_000)

        # Play the timeline: time advances, and UAVs move.
        start = page.page.evaluate("window.uavcoop.worldToScreen([0, 0])")
        page.page.evaluate("window.uavcoop.play(100)")
        page.page.wait_for_function("window.uavcoop.time() > 60", timeout=30_000)
        page.page.evaluate("window.uavcoop.pause()")
        assert page.page.evaluate("window.uavcoop.time()") > 60
        assert page.page.evaluate("window.uavcoop.worldToScreen([0, 0])") == start
        page.shot("paper-playing.png")

        # A pop-up on U1's route ahead of it at t = 40 s: U1's route changes.
        t = 40.0
        point, timings = click_popup_ahead(page, server, "U1", t)
        sim = server.get("/api/sim")
        n_file = len(plan["scenario"]["popup"])
        det = [e for e in sim["events"] if e["kind"] == "popup_detected" and e["popup"] == n_file]
        assert len(det) == 1 and abs(det[0]["t"] - t) < 1e-9, det
        replan = next(e for e in sim["events"] if e["kind"] in ("replan", "reassign") and e["t"] == det[0]["t"])
        new_u1 = next(r for r in replan["routes"] if r["uav"] == "U1")
        old_u1 = next(r for r in plan["routes"] if r["uav"] == "U1")
        assert new_u1["trajectory"] != old_u1["trajectory"]
        # The threat is where the click was, to the pixel.
        at = page.page.evaluate(f"window.uavcoop.worldToScreen({json.dumps(det[0]['threat']['position'])})")
        assert math.dist(at, page.page.evaluate(f"window.uavcoop.worldToScreen({json.dumps(point)})")) < 1.5
        assert "compute_s" in page.page.inner_text("#message")
        print(f"\npaper mission: ready {page.ready_s * 1e3:.0f} ms after navigation; pop-up answered "
              f"{timings['answer_ms']:.0f} ms, redrawn {timings['redraw_ms']:.0f} ms after the click "
              f"(compute_s {timings['compute_s'] * 1e3:.1f} ms), whole mission {timings['mission_ms']:.0f} ms")
        page.shot("paper-popup.png")

        # A broken scenario dropped on the page: the loader's message, with field and line.
        broken = (ROOT / "scenarios" / "paper.toml").read_text().replace("speed = ", "speed = -", 1)
        line = next(i for i, l in enumerate(broken.splitlines(), 1) if "speed = -" in l)
        page.allowed.append(EXPECTED_400)
        page.page.evaluate(
            """text => {
                const dt = new DataTransfer();
                dt.items.add(new File([text], 'broken.toml', {type: 'application/toml'}));
                document.getElementById('map').dispatchEvent(new DragEvent('drop', {dataTransfer: dt, bubbles: true, cancelable: true}));
            }""",
            broken,
        )
        page.page.wait_for_function("document.getElementById('message').classList.contains('error')", timeout=30_000)
        msg = page.page.inner_text("#message")
        assert f"line {line}" in msg and "uav[0].speed" in msg, msg
        page.allowed.remove(EXPECTED_400)
        page.shot("paper-broken-drop.png")
        # The refusal changed nothing.
        assert server.get("/api/sim")["events"] == sim["events"]
        page.check_clean()
    finally:
        server.stop()


def test_large_scenario_timings(browser, tmp_path):
    scenario = tmp_path / "big.toml"
    subprocess.run(
        [BIN, "generate", "--uavs", "50", "--targets", "10", "--threats", "10000", "--size", "120000", "90000",
         "--seed", "1", "--out", str(scenario)],
        check=True,
    )
    t0 = time.perf_counter()
    server = Server(str(scenario), startup_s=600)
    startup = time.perf_counter() - t0
    try:
        page = Page(browser, server.url)
        ready_ms = page.page.evaluate("window.uavcoop.timings.ready_ms")
        split = page.page.evaluate("JSON.stringify(window.uavcoop.timings.load)")
        assert page.page.evaluate("window.uavcoop.routes") == len(server.get("/api/view")["routes"])
        page.shot("large-t0.png")
        uav = server.get("/api/view")["routes"][0]["uav"]
        _, timings = click_popup_ahead(page, server, uav, 100.0)
        page.shot("large-popup.png")
        print(f"\n10 000 threats, 50 UAVs, 10 targets: server start (plan + simulation) {startup:.1f} s; "
              f"page interactive {page.ready_s * 1e3:.0f} ms after navigation (script: {ready_ms:.0f} ms); "
              f"pop-up answered {timings['answer_ms']:.0f} ms, redrawn {timings['redraw_ms']:.0f} ms after the click "
              f"(replan compute_s {timings['compute_s'] * 1e3:.1f} ms), whole mission redrawn {timings['mission_ms']:.0f} ms "
              f"after it; page load split {split}")
        page.check_clean()
        # Printed, not asserted tightly (a shared 2-core machine); a broken page would take minutes.
        assert page.ready_s < 30
    finally:
        server.stop()
