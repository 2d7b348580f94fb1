"""The console in a real headless Chromium (Debian's chromium + chromedriver, Selenium).

Nothing downloads a browser: the tests skip when /usr/bin/chromium or chromedriver is
missing. With ``MENTORGUIDE_SCREENSHOTS=1`` they also write the screenshots docs/console.md
shows (docs/img/console-*.png); a plain test run leaves the checkout as it was.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

from _support import free_port, spawn, wait_for_line
from mentorguide.trace import TraceEvent, read_trace

pytestmark = pytest.mark.browser
webdriver = pytest.importorskip("selenium.webdriver")
pytest.importorskip("starlette")

CHROMIUM = shutil.which("chromium") or "/usr/bin/chromium"
DRIVER = shutil.which("chromedriver") or "/usr/bin/chromedriver"
DOCS_IMG = Path(__file__).resolve().parents[2] / "docs" / "img"
TOKEN = "browser-token-91c2"

SCENARIO = (
    "Good afternoon, and welcome to our laboratory. "
    "<anim:right_arm;wave;1> I am the robot guide of this room, and I am glad to see you. "
    "<facial:joy> Today we will look at three exhibits together. "
    "<look:mentor1_robot> The first one is standing right beside me, so please come closer. "
    "<pose:left_arm;raised> It is a spare head and a spare arm of mine. "
    "We keep them in case something breaks during a long day of tours. "
    "<anim:both_arms;shrug;1> Robots get tired too, you know. "
    "Let us go on to the next exhibit now, it is only a few steps away."
)


def _driver(tmp_path: Path) -> Any:
    if not (os.path.exists(CHROMIUM) and os.path.exists(DRIVER)):
        pytest.skip("needs Debian's chromium and chromium-driver")
    from selenium.webdriver.chrome.service import Service

    options = webdriver.ChromeOptions()
    options.binary_location = CHROMIUM
    for flag in (
        "--headless=new",
        "--no-sandbox",
        "--disable-gpu",
        "--disable-background-networking",
        "--disable-component-update",
        "--disable-sync",
        "--no-first-run",
        f"--user-data-dir={tmp_path / 'chrome'}",
        "--window-size=1400,1200",
    ):
        options.add_argument(flag)
    options.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    return webdriver.Chrome(service=Service(DRIVER), options=options)


@pytest.fixture(scope="module")
def _shared_browser(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Any]:
    """One Chromium for this module's tests (starting one took 2-4 s a test)."""
    driver = _driver(tmp_path_factory.mktemp("browser"))
    try:
        yield driver
    finally:
        driver.quit()


@pytest.fixture()
def browser(_shared_browser: Any) -> Any:
    """The shared browser on a blank page, its console log emptied: nothing of the last
    test's page is left to see (each test's server has its own port, hence its own
    localStorage)."""
    _shared_browser.get("about:blank")
    _shared_browser.get_log("browser")
    return _shared_browser


def _errors(driver: Any) -> list[dict[str, Any]]:
    return [e for e in driver.get_log("browser") if e["level"] == "SEVERE"]


def _wait(predicate: Any, timeout: float = 20.0, what: str = "") -> Any:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        value = predicate()
        if value:
            return value
        time.sleep(0.05)
    raise AssertionError(f"timed out waiting for {what}")


def _start(args: list[str]) -> tuple[subprocess.Popen[str], str]:
    proc = spawn(*args, env={"MENTORGUIDE_TOKEN": TOKEN})
    line = wait_for_line(proc, "console: ")
    url = line.split()[1].split("?")[0]
    return proc, url


def test_live_page_pause_stops_at_the_sentence_end_and_the_right_arm_moves(
    tmp_path: Path, browser: Any
) -> None:
    scenario = tmp_path / "s.txt"
    scenario.write_text(SCENARIO, encoding="utf-8")
    trace = tmp_path / "live.jsonl"
    port = free_port()
    proc, url = _start(
        [
            "play",
            str(scenario),
            "--quiet",
            "--time-scale",
            "2",
            "--console",
            str(port),
            "--trace",
            str(trace),
        ]
    )
    try:
        browser.get(f"{url}?token={TOKEN}")
        _wait(lambda: browser.execute_script("return document.body.dataset.robot"), what="page")
        assert "token" not in browser.current_url  # taken from the URL, kept by the page
        assert browser.execute_script("return localStorage.getItem('mentorguide-token')") == TOKEN
        samples: list[tuple[str, float]] = []

        def arm() -> tuple[str, float]:
            return browser.execute_script(
                "const g = document.getElementById('right-arm');"
                "return [g.dataset.anim, parseFloat(g.dataset.shoulder)];"
            )

        def waving() -> bool:
            samples.append(arm())
            return samples[-1][0] == "wave" and samples[-1][1] > 90  # well into the wave

        _wait(waving, 30, "the right arm to wave")
        if os.environ.get("MENTORGUIDE_SCREENSHOTS") == "1":
            DOCS_IMG.mkdir(parents=True, exist_ok=True)
            browser.save_screenshot(str(DOCS_IMG / "console-live.png"))
        _wait(lambda: samples.append(arm()) or samples[-1][0] == "", 30, "the wave to end")
        still = [s for a, s in samples if a == ""]
        moving = [s for a, s in samples if a == "wave"]
        assert still and moving and max(moving) > max(still) + 20  # the drawing changed
        browser.find_element("css selector", "button[data-command=pause]").click()
        _wait(
            lambda: (
                browser.find_element("id", "command-result").get_attribute("data-status") == "200"
            ),
            20,
            "pause accepted",
        )
        _wait(lambda: browser.find_element("id", "paused").is_displayed(), 30, "paused shown")
        time.sleep(1.0)
        assert _errors(browser) == []  # (once play ends, its server is gone: not checked)
        browser.find_element("css selector", "button[data-command=preempt]").click()
        proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.terminate()
            proc.communicate(timeout=30)
    events = read_trace(trace)
    ops = [e for e in events if e["event"] == "operator"]
    assert ops[0]["command"] == "pause" and ops[0]["source"] == "console"
    text = next(e["text"] for e in events if e["event"] == "speech_start")
    pause_t = ops[0]["t"]
    stop = next(e for e in events if e["event"] in ("pause", "speech_end") and e["t"] >= pause_t)
    words = [
        e
        for e in events
        if e["event"] == "speech_mark" and e.get("mark") == "word" and e["t"] <= stop["t"]
    ]
    last = words[-1]
    rest = text[last["offset"] + last["length"] :].lstrip(" \"'»”)")
    assert rest[:1] in (".", "!", "?", "…", "\n")  # speech stopped at the end of its sentence


def _running_at(events: list[TraceEvent], t: float) -> dict[str, str]:
    live: dict[str, tuple[str, str]] = {}
    for e in events:
        if e.get("t", 0.0) > t:
            break
        if e["event"] == "start":
            live[e["action_id"]] = (e["agent"], e["action"])
        elif e["event"] in ("complete", "cancel", "fail"):
            live.pop(e.get("action_id"), None)
    return {agent: action for agent, action in live.values()}


def test_replay_scrubbed_to_t_shows_the_actions_running_at_t(
    trace_file: Path, tmp_path: Path, browser: Any
) -> None:
    events = read_trace(trace_file)
    port = free_port()
    proc, url = _start(["replay", str(trace_file), "--console", str(port)])
    try:
        browser.get(f"{url}?token={TOKEN}")
        _wait(lambda: browser.execute_script("return document.body.dataset.robot"), what="page")
        for t in (2.0, 15.6, 33.3, 61.2):
            browser.execute_script(
                "const s = document.getElementById('scrubber');"
                "s.value = arguments[0]; s.dispatchEvent(new Event('input'));",
                t,
            )
            _wait(
                lambda t=t: (
                    abs(float(browser.execute_script("return document.body.dataset.t")) - t) < 1e-3
                ),
                10,
                f"the page at {t}",
            )
            rows = browser.execute_script(
                "return [...document.querySelectorAll('#agents tbody tr')]"
                ".map(r => [r.dataset.agent, r.dataset.action]);"
            )
            assert dict(rows) == _running_at(events, t), t
            if t == 15.6 and os.environ.get("MENTORGUIDE_SCREENSHOTS") == "1":
                DOCS_IMG.mkdir(parents=True, exist_ok=True)
                browser.save_screenshot(str(DOCS_IMG / "console-replay.png"))
        browser.find_element("css selector", "button[data-speed='4']").click()
        browser.find_element("id", "play").click()
        t0 = float(browser.execute_script("return document.body.dataset.t"))
        time.sleep(1.5)
        t1 = float(browser.execute_script("return document.body.dataset.t"))
        assert 3.0 < t1 - t0 < 9.0  # about 4× the wall time
        assert _errors(browser) == []
    finally:
        proc.terminate()
        proc.communicate(timeout=30)


def test_the_page_without_a_token_asks_for_one(
    tmp_path: Path, trace_file: Path, browser: Any
) -> None:
    port = free_port()
    proc, url = _start(["replay", str(trace_file), "--console", str(port)])
    try:
        browser.get(url)
        _wait(lambda: browser.find_element("id", "login").is_displayed(), 30, "the token form")
        assert not browser.find_element("id", "main").is_displayed()
        browser.find_element("id", "token-input").send_keys(TOKEN)
        browser.find_element("css selector", "#login button").click()
        _wait(lambda: browser.find_element("id", "main").is_displayed(), 30, "the page")
        _wait(
            lambda: browser.execute_script("return window.mentorguideConsole.state() !== null"),
            30,
            "the state",
        )
        assert browser.execute_script("return localStorage.getItem('mentorguide-token')") == TOKEN
    finally:
        proc.terminate()
        proc.communicate(timeout=30)
