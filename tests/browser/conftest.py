"""A real Chromium (Debian's package) driven by Playwright; never a downloaded browser."""

from __future__ import annotations

import time
from collections.abc import Callable, Iterator
from pathlib import Path

import pytest
from playwright.sync_api import Browser, sync_playwright

CHROMIUM = Path("/usr/bin/chromium")
CHROMIUM_FLAGS = [
    "--headless=new", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
    "--disable-background-networking", "--disable-component-update", "--disable-sync",
    "--enable-unsafe-swiftshader",
]


VIEWPORT = {"width": 1400, "height": 900}
"""The page size of the studio tests (the side panel and the 3-D view both fit)."""


@pytest.fixture(scope="module")
def browser() -> Iterator[Browser]:
    """One Chromium per test module.

    Playwright's sync API keeps an event loop running in the main thread while it is open; a
    session-wide browser would make every later ``asyncio.run`` in the suite fail.
    """
    assert CHROMIUM.exists(), "Debian's chromium is missing: `make test` installs it"
    with sync_playwright() as p:
        b = p.chromium.launch(executable_path=str(CHROMIUM), args=CHROMIUM_FLAGS)
        yield b
        b.close()


def wait_until(predicate: Callable[[], bool], timeout: float = 90.0, what: str = "") -> None:
    """Poll ``predicate`` until it holds or fail after ``timeout`` seconds."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if predicate():
            return
        time.sleep(0.1)
    raise AssertionError(f"timed out after {timeout} s waiting for {what}")


def open_studio(browser: Browser, studio, clients: int = 1, timeout_ms: int = 90_000,
                **options: object):
    """A new page on the studio, returned once the studio counts ``clients`` connections.

    ``timeout_ms`` is the page's default wait (a loaded 2-core machine draws slowly);
    ``options`` go to ``new_page`` (e.g. ``accept_downloads``).
    """
    page = browser.new_page(viewport=VIEWPORT, **options)
    page.set_default_timeout(timeout_ms)
    page.goto(studio.url)
    wait_until(lambda: len(studio.server.get_clients()) == clients, what="the connection")
    return page


def open_tab(page, name: str) -> None:
    """Open a studio tab by a mouse click at its centre.

    viser's dock tabs take pointer events; Playwright's ``click()`` on them can wait for ever
    for the element to settle while the 3-D canvas redraws, so the click goes by coordinates.
    A click while the panel is still laid out can land beside the tab it was aimed at (seen
    once in a full suite), so it is aimed again from the tab's current box,
    three times at most, before the wait fails.
    """
    tab = page.get_by_role("tab", name=name)
    tab.wait_for(timeout=60_000)  # a loaded machine draws the panel slowly
    for attempt in range(3):
        box = tab.bounding_box(timeout=60_000)
        assert box is not None, f"the {name} tab is not on the page"
        page.mouse.click(box["x"] + box["width"] / 2, box["y"] + box["height"] / 2)
        try:
            wait_until(lambda: tab.get_attribute("aria-selected") == "true", timeout=10,
                       what=f"the {name} tab to open")
            return
        except AssertionError:
            if attempt == 2:
                raise


def focus_scene(page, x: float = 400, y: float = 450) -> None:
    """Give the keyboard to the page, not to a control, once the studio's key script runs.

    The script of :mod:`server.studio.keyboard` (it keeps the arrow keys from the camera)
    arrives with the GUI; the click lands on the 3-D canvas, and whatever control kept the
    focus (a tab button takes arrow keys for itself, a slider moves with them) is blurred.
    """
    page.wait_for_function("window.__apprenticeArrowKeys === true", timeout=60_000)
    page.mouse.click(x, y)
    page.evaluate("() => { const el = document.activeElement;"
                  " if (el && el !== document.body && el.blur) el.blur(); }")


def press_until(page, key: str, done: Callable[[], bool], what: str, tries: int = 3,
                wait_s: float = 15.0, hold_ms: float = 0) -> None:
    """Press ``key`` and wait for ``done``; press again (refocused) if nothing moved.

    A press is pressed again only when ``done`` still fails ``wait_s`` seconds later (a key
    that reached the page before its hotkeys were listening); ``tries`` bounds it.
    """
    for attempt in range(tries):
        if attempt:
            focus_scene(page)
        if hold_ms:
            page.keyboard.down(key)
            page.wait_for_timeout(hold_ms)
            page.keyboard.up(key)
        else:
            page.keyboard.press(key)
        try:
            wait_until(done, timeout=wait_s, what=what)
            return
        except AssertionError:
            continue
    raise AssertionError(f"{what}: {tries} presses of {key} did nothing")
