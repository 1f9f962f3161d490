"""Headless Chromium for the viewer tests: Debian's /usr/bin/chromium and chromedriver, driven by Selenium.

Nothing is downloaded: the driver path is given explicitly, so Selenium Manager
is never asked to fetch a driver or a browser.
"""

from __future__ import annotations

import os
import shutil
import tempfile
from contextlib import contextmanager
from pathlib import Path
from typing import Iterator

import pytest

CHROMIUM = os.environ.get("NUDGEBOT_CHROMIUM", "/usr/bin/chromium")
CHROMEDRIVER = os.environ.get("NUDGEBOT_CHROMEDRIVER", "/usr/bin/chromedriver")
WINDOW = (1400, 900)
# --enable-unsafe-swiftshader: WebGL in software (there is no GPU), which Chromium now gives only when asked;
# the pages these tests open are the viewer's and the tests' own
FLAGS = ("--headless=new", "--no-sandbox", "--disable-gpu", "--enable-unsafe-swiftshader",
         "--disable-dev-shm-usage", "--no-first-run",
         "--disable-background-networking", "--disable-component-update", "--disable-sync",
         "--hide-scrollbars", "--force-device-scale-factor=1")


def skip_reason() -> str | None:
    """Why the browser tests cannot run here, or None."""
    for path in (CHROMIUM, CHROMEDRIVER):
        if not Path(path).is_file():
            return f"{path} not found (apt-get install chromium chromium-driver)"
    try:
        import selenium  # noqa: F401
    except ImportError:
        return "selenium is not installed (pip install selenium)"
    return None


@contextmanager
def chromium(*flags: str) -> Iterator["object"]:
    """A headless Chromium WebDriver with a throwaway profile and ``flags`` added; skips the test if there is none."""
    reason = skip_reason()
    if reason is not None:
        pytest.skip(reason)
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service

    os.environ.setdefault("SE_OFFLINE", "true")  # Selenium Manager, if it ever runs, must not download
    profile = tempfile.mkdtemp(prefix="nudgebot-chromium-")
    options = webdriver.ChromeOptions()
    options.binary_location = CHROMIUM
    for flag in (*FLAGS, *flags):
        options.add_argument(flag)
    options.add_argument(f"--user-data-dir={profile}")
    options.add_argument(f"--window-size={WINDOW[0]},{WINDOW[1]}")
    driver = webdriver.Chrome(options=options, service=Service(CHROMEDRIVER))
    try:
        # the viewport itself WINDOW (the window size would include the browser's own bars)
        driver.execute_cdp_cmd("Emulation.setDeviceMetricsOverride",
                               {"width": WINDOW[0], "height": WINDOW[1], "deviceScaleFactor": 1, "mobile": False})
        yield driver
    finally:
        driver.quit()
        shutil.rmtree(profile, ignore_errors=True)
