"""Debian's Chromium, headless, driven over the DevTools protocol (CDP) with the ``websockets`` client:
open a page, collect its console errors, measure its images and take a full-page screenshot.

``make browser`` installs Chromium (apt); without it the tests that need it are skipped, naming the
target. Only ``file://`` pages are opened and the debugging port listens on 127.0.0.1.
"""

from __future__ import annotations

import base64
import contextlib
import io
import itertools
import json
import os
import shutil
import subprocess
import tempfile
import time
import urllib.request
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray
from PIL import Image
from websockets.sync.client import connect

CHROMIUM_NAMES = ("chromium", "chromium-browser", "google-chrome")
_START_TIMEOUT_S = 30.0
_CALL_TIMEOUT_S = 30.0
_IMAGES_JS = """JSON.stringify(Array.from(document.images).map(img => {
  const r = img.getBoundingClientRect();
  return {alt: img.alt, complete: img.complete, naturalWidth: img.naturalWidth,
          naturalHeight: img.naturalHeight, x: r.left + window.scrollX, y: r.top + window.scrollY,
          width: r.width, height: r.height, src: img.src.slice(0, 30)};
}))"""
_RESOURCES_JS = """JSON.stringify({
  resources: performance.getEntriesByType('resource').map(e => e.name.slice(0, 60)),
  external: Array.from(document.querySelectorAll('[src],[href]'))
      .map(e => e.getAttribute('src') || e.getAttribute('href'))
      .filter(u => /^[a-z]+:\\/\\//i.test(u)),
  width: document.documentElement.scrollWidth, height: document.documentElement.scrollHeight})"""


def chromium() -> str | None:
    """The Chromium binary on PATH, or None."""
    return next((path for name in CHROMIUM_NAMES if (path := shutil.which(name))), None)


@dataclass
class PageCheck:
    """What a page showed: its images (position in page pixels, natural size), console errors,
    resources fetched, external references and the full-page screenshot (H, W, 3) uint8."""

    images: list[dict[str, Any]]
    console_errors: list[str]
    resources: list[str]
    external: list[str]
    screenshot: NDArray[np.uint8]

    def region(self, image: dict[str, Any]) -> NDArray[np.uint8]:
        """The screenshot's pixels where ``image`` is drawn (inside its 1 px border)."""
        x0, y0 = round(image["x"]) + 1, round(image["y"]) + 1
        x1, y1 = round(image["x"] + image["width"]) - 1, round(image["y"] + image["height"]) - 1
        return self.screenshot[y0:y1, x0:x1]


class Browser:
    """One headless Chromium process and a CDP session on its first page; a context manager."""

    def __init__(self, width_px: int = 1280, height_px: int = 1000) -> None:
        binary = chromium()
        if binary is None:
            raise RuntimeError("no Chromium on PATH: run 'make browser' (apt-get install chromium)")
        self._width_px = width_px
        self._stack = contextlib.ExitStack()
        self._profile = tempfile.TemporaryDirectory(prefix="parapose-chromium-")
        flags = [
            "--headless",
            "--disable-gpu",
            "--hide-scrollbars",
            "--no-first-run",
            "--no-default-browser-check",
            "--disable-extensions",
            "--disable-background-networking",
            "--remote-debugging-address=127.0.0.1",
            "--remote-debugging-port=0",
            f"--user-data-dir={self._profile.name}",
            f"--window-size={width_px},{height_px}",
        ]
        if os.geteuid() == 0:
            flags.append("--no-sandbox")  # Chromium refuses to start its sandbox as root
        self._process = subprocess.Popen(
            [binary, *flags, "about:blank"], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL
        )
        port = self._port(Path(self._profile.name) / "DevToolsActivePort")
        with urllib.request.urlopen(f"http://127.0.0.1:{port}/json/list", timeout=_CALL_TIMEOUT_S) as reply:
            targets = json.load(reply)
        page = next(target for target in targets if target["type"] == "page")
        self._socket = self._stack.enter_context(
            connect(page["webSocketDebuggerUrl"], max_size=None, open_timeout=_CALL_TIMEOUT_S)
        )
        self._ids = itertools.count(1)
        self.events: list[dict[str, Any]] = []
        for domain in ("Page", "Runtime", "Log"):
            self.call(f"{domain}.enable")
        self.call(
            "Emulation.setDeviceMetricsOverride",
            width=width_px,
            height=height_px,
            deviceScaleFactor=1,
            mobile=False,
        )

    def _port(self, path: Path) -> int:
        deadline = time.monotonic() + _START_TIMEOUT_S
        while time.monotonic() < deadline:
            if path.is_file() and (lines := path.read_text().splitlines()):
                return int(lines[0])
            if self._process.poll() is not None:
                raise RuntimeError(f"Chromium exited with {self._process.returncode} at start")
            time.sleep(0.05)
        raise RuntimeError(f"Chromium did not open its DevTools port within {_START_TIMEOUT_S:g} s")

    def call(self, method: str, **params: Any) -> dict[str, Any]:
        """Send one CDP command and return its result; events that arrive meanwhile are kept."""
        number = next(self._ids)
        self._socket.send(json.dumps({"id": number, "method": method, "params": params}))
        while True:
            message = json.loads(self._socket.recv(timeout=_CALL_TIMEOUT_S))
            if message.get("id") == number:
                if "error" in message:
                    raise RuntimeError(f"{method}: {message['error']}")
                return dict(message["result"])
            self.events.append(message)

    def _wait_for(self, event: str) -> None:
        deadline = time.monotonic() + _CALL_TIMEOUT_S
        while not any(e.get("method") == event for e in self.events):
            if time.monotonic() > deadline:
                raise RuntimeError(f"no {event} within {_CALL_TIMEOUT_S:g} s")
            self.events.append(json.loads(self._socket.recv(timeout=_CALL_TIMEOUT_S)))

    def _evaluate(self, expression: str) -> Any:
        result = self.call("Runtime.evaluate", expression=expression, returnByValue=True)
        if "exceptionDetails" in result:
            raise RuntimeError(f"evaluate: {result['exceptionDetails']}")
        return json.loads(result["result"]["value"])

    def check(self, page: Path) -> PageCheck:
        """Open ``page`` (a file), wait for its load event, and report what it showed."""
        self.events.clear()
        self.call("Page.navigate", url=page.resolve().as_uri())
        self._wait_for("Page.loadEventFired")
        document = self._evaluate(_RESOURCES_JS)
        # The viewport as tall as the page, so that the layout measured is the one photographed.
        self.call(
            "Emulation.setDeviceMetricsOverride",
            width=self._width_px,
            height=document["height"],
            deviceScaleFactor=1,
            mobile=False,
        )
        images = self._evaluate(_IMAGES_JS)
        document = self._evaluate(_RESOURCES_JS)
        shot = self.call(
            "Page.captureScreenshot",
            format="png",
            clip={"x": 0, "y": 0, "width": document["width"], "height": document["height"], "scale": 1},
        )
        pixels = np.asarray(Image.open(io.BytesIO(base64.b64decode(shot["data"]))).convert("RGB"))
        errors = [_error_text(e) for e in self.events if _is_error(e)]
        return PageCheck(images, errors, document["resources"], document["external"], pixels)

    def close(self) -> None:
        """Close the session and end the Chromium process (this one, by its handle)."""
        try:
            self._stack.close()
        finally:
            self._process.terminate()
            try:
                self._process.wait(timeout=10)
            except subprocess.TimeoutExpired:
                self._process.kill()
                self._process.wait()
            self._profile.cleanup()

    def __enter__(self) -> Browser:
        return self

    def __exit__(self, *_exc: object) -> None:
        self.close()


def _is_error(event: dict[str, Any]) -> bool:
    method, params = event.get("method"), event.get("params", {})
    if method == "Runtime.exceptionThrown":
        return True
    if method == "Runtime.consoleAPICalled":
        return params.get("type") in ("error", "assert")
    if method == "Log.entryAdded":
        return params.get("entry", {}).get("level") == "error"
    return False


def _error_text(event: dict[str, Any]) -> str:
    params = event.get("params", {})
    if "entry" in params:
        return (
            f"{params['entry'].get('source')}: {params['entry'].get('text')} ({params['entry'].get('url')})"
        )
    return json.dumps(params)[:300]
