"""Browser tests of the page: a real server (``spinweb serve``, one local worker) on a free
loopback port with its data in a temp dir, driven by Playwright in Debian's headless chromium.

The browser is ``/usr/bin/chromium`` (``scripts/system-deps-browser.sh``, run by ``make
test``), launched by executable path: Playwright's own browser download is never used.
"""

from __future__ import annotations

import os
import socket
import subprocess
import sys
import time
import urllib.request
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
ARTIFACTS = ROOT / "tests" / "artifacts"
CHROMIUM = os.environ.get("SPINWEB_CHROMIUM", "/usr/bin/chromium")
CHROMIUM_ARGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
]
WIDE = {"width": 1280, "height": 800}
NARROW = {"width": 400, "height": 800}

from playwright import sync_api  # noqa: E402  (the test extras install it)


def _free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _spinweb() -> list[str]:
    script = Path(sys.executable).with_name("spinweb")
    return [str(script)] if script.exists() else [sys.executable, "-m", "spinweb.cli"]


@pytest.fixture(scope="package")
def server(tmp_path_factory: pytest.TempPathFactory) -> Iterator[str]:
    """Base URL of a fresh ``spinweb serve`` (API, page and one worker)."""
    data = tmp_path_factory.mktemp("spinweb-data")
    port = _free_port()
    env = dict(os.environ)
    for k in [k for k in env if k.startswith("SPINWEB_")]:
        del env[k]
    # NUMBA_CACHE_DIR passes through if set; else the server uses spinweb's default cache,
    # the one the CLI and make use
    env.update(
        SPINWEB_DATA_DIR=str(data),
        SPINWEB_HEARTBEAT_INTERVAL="0.25",  # progress written 4 times a second
        PYTHONUNBUFFERED="1",
    )
    log = open(data / "server.log", "w")
    proc = subprocess.Popen(
        [
            *_spinweb(),
            "serve",
            "--host",
            "127.0.0.1",
            "--port",
            str(port),
            "--workers",
            "1",
            "--log-level",
            "warning",
        ],
        cwd=data,
        env=env,
        stdout=log,
        stderr=subprocess.STDOUT,
    )
    base = f"http://127.0.0.1:{port}"
    deadline = time.monotonic() + 90
    while True:
        try:
            with urllib.request.urlopen(f"{base}/api/v1/health", timeout=2) as r:
                if r.status == 200:
                    break
        except OSError:
            pass
        if proc.poll() is not None or time.monotonic() > deadline:
            proc.kill()
            log.close()
            tail = (data / "server.log").read_text()[-3000:]
            pytest.fail(f"spinweb serve did not start:\n{tail}")
        time.sleep(0.25)
    yield base
    proc.terminate()
    try:
        proc.wait(timeout=15)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait(timeout=5)
    log.close()


@pytest.fixture(scope="package")
def browser() -> Iterator[object]:
    # package scope, not session: Playwright's sync API keeps an asyncio loop running in this
    # thread while it is open, and later tests that call asyncio.run() would fail
    if not os.access(CHROMIUM, os.X_OK):
        pytest.fail(f"{CHROMIUM} is missing: run scripts/system-deps-browser.sh (make test does)")
    with sync_api.sync_playwright() as pw:
        b = pw.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS)
        yield b
        b.close()


@dataclass
class Console:
    """What the page said: console errors and uncaught exceptions."""

    errors: list[str] = field(default_factory=list)

    def check(self, allow: tuple[str, ...] = ()) -> None:
        bad = [e for e in self.errors if not any(a in e for a in allow)]
        assert not bad, "console errors:\n" + "\n".join(bad)


@pytest.fixture
def page(browser, server):  # type: ignore[no-untyped-def]
    """A fresh 1280 x 800 page; ``page.console`` collects its errors."""
    context = browser.new_context(viewport=WIDE, accept_downloads=True)
    pg = context.new_page()
    pg.set_default_timeout(30_000)
    console = Console()

    def on_console(msg) -> None:  # type: ignore[no-untyped-def]
        if msg.type == "error":
            console.errors.append(f"{msg.type}: {msg.text}")

    pg.on("console", on_console)
    pg.on("pageerror", lambda e: console.errors.append(f"pageerror: {e}"))
    pg.console = console  # type: ignore[attr-defined]
    pg.base = server  # type: ignore[attr-defined]
    yield pg
    context.close()


def shoot(pg, name: str) -> None:  # type: ignore[no-untyped-def]
    """Full-page screenshots at 1280 x 800 and 400 wide: tests/artifacts/frontend_<name>_*.png."""
    ARTIFACTS.mkdir(parents=True, exist_ok=True)
    pg.evaluate("document.activeElement && document.activeElement.blur(); window.scrollTo(0, 0)")
    pg.set_viewport_size(WIDE)
    pg.wait_for_timeout(250)
    width = pg.evaluate("document.documentElement.scrollWidth")
    assert width <= WIDE["width"], f"{name}: the page is {width} px wide on a 1280 px screen"
    pg.screenshot(path=str(ARTIFACTS / f"frontend_{name}_1280.png"))
    pg.screenshot(path=str(ARTIFACTS / f"frontend_{name}_1280_full.png"), full_page=True)
    pg.set_viewport_size(NARROW)
    pg.wait_for_timeout(600)  # Plotly's responsive resize
    pg.evaluate("window.scrollTo(0, 0)")
    width = pg.evaluate("document.documentElement.scrollWidth")
    assert width <= NARROW["width"], f"{name}: the page is {width} px wide on a 400 px screen"
    pg.screenshot(path=str(ARTIFACTS / f"frontend_{name}_400.png"), full_page=True)
    pg.set_viewport_size(WIDE)
    pg.wait_for_timeout(300)
