"""Screenshots of the course site (`make book-shots`): one full-page PNG per page, taken by
headless Chromium, and a check of what each page shows.

    python book/shots.py build/book/html build/book-shots
    python book/shots.py build/book-teacher/html build/book-teacher-shots

Chromium is driven over its DevTools pipe (``--remote-debugging-pipe``: JSON messages on
file descriptors 3 and 4, no port opened), so each page is shot at its own full height
once MathJax has typeset it. For every page it prints the height, the typeset formulas,
the images (and how many failed to load), the requests that left the machine and the
script errors, the display formulas wider than their box (clipped or scrolling, named by
their section) and the tables wider than the text column (named by their first cell); it
exits with 1 if a page loaded anything from the network, showed a broken image, left a
formula untypeset, threw a script error, clipped a formula or hid a table's columns.
"""

from __future__ import annotations

import base64
import fcntl
import json
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

PAGES = [
    "book/index.html",
    "notebooks/01_vehicle_dynamics.html",
    "notebooks/02_vod.html",
    "notebooks/03_ddpg.html",
    "notebooks/04_prior_knowledge.html",
    "notebooks/exercises/exercises.html",
    "docs/results.html",
    # the teacher's site only (`make book-teacher`); skipped in the student site
    "notebooks/TEACHERS.html",
    "notebooks/teachers/answers.html",
    "notebooks/teachers/exam.html",
    "notebooks/teachers/capstone.html",
    "notebooks/exercises/README.html",
]
WIDTH_PX = 1280

# what the page shows, read once MathJax has finished
SURVEY = """(async () => {
  if (window.MathJax && MathJax.startup && MathJax.startup.promise) {
    await MathJax.startup.promise;
  }
  await new Promise(r => setTimeout(r, 1500));  // Font Awesome's icons, late images
  const imgs = [...document.images].filter(i => i.src);
  return JSON.stringify({
    height: Math.ceil(document.documentElement.scrollHeight),
    formulas: document.querySelectorAll("mjx-container").length,
    untypeset: [...document.querySelectorAll("span.math, div.math")]
      .filter(m => !m.querySelector("mjx-container")).length,
    images: imgs.length,
    broken: imgs.filter(i => !(i.complete && i.naturalWidth > 0)).map(i => i.src),
    icons: document.querySelectorAll("svg.svg-inline--fa").length,
    // a display formula wider than its box is clipped (or scrolls): its box's text
    clipped: [...document.querySelectorAll("mjx-container[display='true']")]
      .filter(m => m.scrollWidth > m.clientWidth + 1
        || m.parentElement.scrollWidth > m.parentElement.clientWidth + 1)
      .map(m => (m.closest("section")?.querySelector("h1,h2,h3")?.textContent ?? "")
        .replace("#", "").trim()),
    // a table wider than the page's text column hides its last columns
    wide_tables: [...document.querySelectorAll("article table")]
      .filter(t => t.getBoundingClientRect().right
        > document.querySelector("article").getBoundingClientRect().right + 1
        || t.parentElement.scrollWidth > t.parentElement.clientWidth + 1)
      .map(t => t.querySelector("th,td")?.textContent.trim() ?? ""),
  });
})()"""


class Chromium:
    """Headless Chromium with its DevTools protocol on a pair of pipes."""

    def __init__(self, binary: str):
        to_chrome_r, self.to_chrome = os.pipe()
        self.from_chrome, from_chrome_w = os.pipe()
        # Chromium reads fd 3 and writes fd 4; move both out of the way of 3 and 4 first
        read_fd = fcntl.fcntl(to_chrome_r, fcntl.F_DUPFD, 10)
        write_fd = fcntl.fcntl(from_chrome_w, fcntl.F_DUPFD, 10)

        def pipes_on_3_and_4():
            os.dup2(read_fd, 3)
            os.dup2(write_fd, 4)

        command = [binary, "--headless", "--no-sandbox", "--disable-gpu", "--hide-scrollbars"]
        command += ["--remote-debugging-pipe", "--no-first-run", f"--window-size={WIDTH_PX},900"]
        self.process = subprocess.Popen(
            command,
            pass_fds=(3, 4, read_fd, write_fd),
            preexec_fn=pipes_on_3_and_4,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )
        for fd in (to_chrome_r, from_chrome_w, read_fd, write_fd):
            os.close(fd)
        self.buffer = b""
        self.next_id = 0
        self.events: list[dict] = []

    def receive(self) -> dict:
        while b"\0" not in self.buffer:
            chunk = os.read(self.from_chrome, 1 << 20)
            if not chunk:
                raise RuntimeError("Chromium closed its DevTools pipe")
            self.buffer += chunk
        message, self.buffer = self.buffer.split(b"\0", 1)
        return json.loads(message)

    def send(self, method: str, session: str | None = None, **params) -> dict:
        self.next_id += 1
        message = {"id": self.next_id, "method": method, "params": params}
        if session:
            message["sessionId"] = session
        os.write(self.to_chrome, json.dumps(message).encode() + b"\0")
        while True:
            reply = self.receive()
            if reply.get("id") == self.next_id:
                if "error" in reply:
                    raise RuntimeError(f"{method}: {reply['error']}")
                return reply.get("result", {})
            self.events.append(reply)

    def wait_for(self, event: str, timeout_s: float = 60.0) -> None:
        deadline = time.monotonic() + timeout_s
        while not any(e.get("method") == event for e in self.events):
            if time.monotonic() > deadline:
                raise TimeoutError(event)
            self.events.append(self.receive())

    def close(self) -> None:
        try:
            self.send("Browser.close")
        except (RuntimeError, OSError):
            pass
        self.process.wait(timeout=30)


def shoot(chrome: Chromium, page: Path, png: Path) -> dict:
    target = chrome.send("Target.createTarget", url="about:blank")["targetId"]
    session = chrome.send("Target.attachToTarget", targetId=target, flatten=True)["sessionId"]
    for domain in ("Page", "Network", "Runtime"):
        chrome.send(f"{domain}.enable", session)
    chrome.events.clear()
    chrome.send("Page.navigate", session, url=page.resolve().as_uri())
    chrome.wait_for("Page.loadEventFired")
    survey = chrome.send(
        "Runtime.evaluate", session, expression=SURVEY, awaitPromise=True, returnByValue=True
    )
    facts = json.loads(survey["result"]["value"])
    chrome.send(
        "Emulation.setDeviceMetricsOverride",
        session,
        width=WIDTH_PX,
        height=facts["height"],
        deviceScaleFactor=1,
        mobile=False,
    )
    time.sleep(0.5)
    shot = chrome.send("Page.captureScreenshot", session, format="png")
    png.write_bytes(base64.b64decode(shot["data"]))
    seen = [e for e in chrome.events if e.get("sessionId") == session]
    sent = [e for e in seen if e["method"] == "Network.requestWillBeSent"]
    requested = [e["params"]["request"]["url"] for e in sent]
    facts["external"] = [u for u in requested if not u.startswith(("file:", "data:", "blob:"))]
    facts["errors"] = [
        e["params"]["exceptionDetails"].get("exception", {}).get("description", "")[:200]
        for e in seen
        if e["method"] == "Runtime.exceptionThrown"
    ]
    chrome.send("Target.closeTarget", targetId=target)
    return facts


def main(html: Path, out: Path) -> int:
    binary = shutil.which("chromium") or shutil.which("chromium-browser")
    if binary is None:
        print("book/shots.py: no chromium on PATH (Debian: apt-get install chromium)")
        return 2
    out.mkdir(parents=True, exist_ok=True)
    chrome = Chromium(binary)
    failed = False
    try:
        for name in PAGES:
            page = html / name
            if not page.exists():
                print(f"{name}: not in the site, skipped")
                continue
            png = out / (name.replace("/", "__").removesuffix(".html") + ".png")
            f = shoot(chrome, page, png)
            bad = f["external"] or f["broken"] or f["untypeset"] or f["errors"]
            bad = bad or f["clipped"] or f["wide_tables"]
            failed |= bool(bad)
            print(
                f"{'FAIL' if bad else 'ok  '} {name}: {f['height']} px, {f['formulas']} formulas"
                f" ({f['untypeset']} untypeset), {f['images']} images ({len(f['broken'])} broken),"
                f" {f['icons']} icons, {len(f['external'])} network requests,"
                f" {len(f['errors'])} script errors, {len(f['clipped'])} clipped formulas,"
                f" {len(f['wide_tables'])} tables wider than the page -> {png}"
            )
            for key in ("external", "broken", "errors", "clipped", "wide_tables"):
                for item in f[key]:
                    print(f"     {key}: {item}")
    finally:
        chrome.close()
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main(Path(sys.argv[1]), Path(sys.argv[2])))
