"""A screenshot of a running `nudgebot view` in headless Chromium (the README's docs/viewer.png).

    nudgebot view --no-browser --port 8765 &          # the default: the cooking task, its person
    python tools/viewer_screenshot.py http://127.0.0.1:8765/ [--out docs/viewer.png]
        [--after correction_detected] [--wait 240]

It waits until the page has drawn the arm's model and an event of type ``--after`` has reached it
(so the scene shows a belief and a planned path), then waits ``--settle`` seconds and saves the PNG.
Chromium and chromedriver from Debian (/usr/bin); WebGL in software (--enable-unsafe-swiftshader).
"""

from __future__ import annotations

import argparse
import os
import shutil
import sys
import tempfile
import time

FLAGS = ("--headless=new", "--no-sandbox", "--disable-gpu", "--enable-unsafe-swiftshader", "--disable-dev-shm-usage",
         "--no-first-run", "--disable-background-networking", "--disable-component-update", "--disable-sync",
         "--hide-scrollbars", "--force-device-scale-factor=1")
READY = """
const n = window.nudgebot, kind = arguments[0];
if (!n || !n.model() || !n.state()) return null;
const seen = n.events().filter((e) => e.type === kind);
return seen.length ? {t: n.state().snapshot.t, action: n.state().snapshot.action, scene: n.scene()} : null;
"""


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("url")
    parser.add_argument("--out", default="docs/viewer.png")
    parser.add_argument("--after", default="action_started", help="an event type to wait for (default: action_started)")
    parser.add_argument("--settle", type=float, default=1.0, help="seconds between the event and the picture")
    parser.add_argument("--wait", type=float, default=240.0, help="seconds to wait for the event at most")
    parser.add_argument("--size", default="1400x900")
    args = parser.parse_args(argv)
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service

    os.environ.setdefault("SE_OFFLINE", "true")   # Selenium Manager must never download a browser or driver
    width, height = (int(v) for v in args.size.split("x"))
    profile = tempfile.mkdtemp(prefix="nudgebot-shot-")
    options = webdriver.ChromeOptions()
    options.binary_location = "/usr/bin/chromium"
    for flag in (*FLAGS, f"--user-data-dir={profile}", f"--window-size={width},{height}"):
        options.add_argument(flag)
    driver = webdriver.Chrome(options=options, service=Service("/usr/bin/chromedriver"))
    try:
        driver.execute_cdp_cmd("Emulation.setDeviceMetricsOverride",
                               {"width": width, "height": height, "deviceScaleFactor": 1, "mobile": False})
        driver.get(args.url)
        deadline, ready = time.monotonic() + args.wait, None
        while ready is None and time.monotonic() < deadline:
            ready = driver.execute_script(READY, args.after)
            time.sleep(0.5)
        if ready is None:
            print(f"viewer_screenshot: no {args.after} event within {args.wait:.0f} s", file=sys.stderr)
            return 1
        time.sleep(args.settle)
        driver.save_screenshot(args.out)
        print(f"{args.out}: t = {ready['t']:.1f} s, action {ready['action']!r}, {ready['scene']}")
    finally:
        driver.quit()
        shutil.rmtree(profile, ignore_errors=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
