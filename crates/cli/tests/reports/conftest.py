"""The shipped reports rendered in a real browser: Debian's Chromium, headless, driven by
Selenium with Debian's chromedriver."""

import os
import pathlib
import shutil

import pytest

REPO = pathlib.Path(__file__).resolve().parents[4]
CONFIGS = REPO / "configs"


def program() -> pathlib.Path:
    """The `omnitrack` program: $OMNITRACK_BIN, else the workspace's release or debug build."""
    env = os.environ.get("OMNITRACK_BIN")
    candidates = [pathlib.Path(env)] if env else [REPO / "target/release/omnitrack", REPO / "target/debug/omnitrack"]
    for c in candidates:
        if c.is_file():
            return c.resolve()
    found = shutil.which("omnitrack")
    if found:
        return pathlib.Path(found)
    raise RuntimeError("the omnitrack program is needed: cargo build -p omnitrack (or set OMNITRACK_BIN)")


@pytest.fixture(scope="session")
def browser():
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service

    opts = webdriver.ChromeOptions()
    opts.binary_location = shutil.which("chromium") or "/usr/bin/chromium"
    for a in [
        "--headless=new",
        "--no-sandbox",
        "--disable-gpu",
        "--disable-quic",
        "--no-first-run",
        "--disable-background-networking",
        "--disable-component-update",
        "--disable-sync",
        "--window-size=1280,900",
    ]:
        opts.add_argument(a)
    opts.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    d = webdriver.Chrome(service=Service(shutil.which("chromedriver") or "/usr/bin/chromedriver"), options=opts)
    yield d
    d.quit()
