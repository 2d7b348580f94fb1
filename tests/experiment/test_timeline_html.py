"""The timeline picture: structure checks, and a real headless-browser render check."""

from __future__ import annotations

import json
import re
import shutil
import subprocess
from html.parser import HTMLParser
from pathlib import Path

import pytest

from mentorguide.experiment.timeline_html import (
    SOURCE_COLOURS,
    render_timeline,
    timeline_svg,
    write_timeline,
)
from mentorguide.profile import Profile
from mentorguide.trace import TraceEvent

from .tracebuild import TraceBuilder

TEXT = "Hello, young engineers! Meet Pixel, our four-legged robot, and the only dog here."


def _trace() -> list[TraceEvent]:
    b = TraceBuilder()
    b.ev(0.0, "speech_start", text=TEXT)
    b.ev(0.0, "speech_mark", name="t0", offset=0)
    b.run(0.0, 2.0, "anim:right_arm;wave;1", aid="wave", priority=3)
    b.ev(1.5, "speech_mark", name="t1", offset=24)
    c = b.request(
        1.5,
        "exh:quadruped_robot",
        aid="exh",
        priority=4,
        resources=["carriage", "head", "left_arm"],
    )
    b.ev(1.5, "delegate", action_id=c, delegate="left_arm", reason="right_arm busy with wave")
    b.ev(1.5, "start", action_id=c)
    b.run(1.5, 2.3, "turn:26", aid="turn", parent=c, priority=4)
    b.run(
        1.6,
        4.1,
        "point:left_arm;quadruped_robot",
        aid="point",
        parent=c,
        priority=4,
        agent="left_arm",
    )
    b.ev(4.1, "complete", action_id=c)
    b.ev(2.4, "speech_mark", name="pause", pause=0.4)
    b.run(0.0, 0.4, "facial:joy", aid="joy")
    lost = b.request(3.0, "anim:left_arm;count_on_fingers;1", aid="lost", priority=3)
    b.ev(3.0, "ignore", action_id=lost, reason="point")
    b.run(2.2, 3.2, "anim:right_arm;show_space;1", aid="space", priority=3, end="cancel", by="exh2")
    late = b.request(4.5, "anim:right_arm;beckon;1", aid="late", priority=3)
    b.ev(4.5, "delay", action_id=late, waits_for="x")
    b.ev(5.0, "start", action_id=late)
    b.ev(7.0, "complete", action_id=late)
    b.run(6.0, 6.5, "look:2.3,0.9,1.6", aid="eye", source="default")
    b.run(4.5, 5.5, "pose:left_arm;attention", aid="bg", source="background")
    b.ev(7.0, "speech_end")
    b.run(7.0, 8.0, "pose:left_arm;neutral", aid="safe", source="stop")
    b.ev(8.0, "done")
    return b.sorted()


class _Collect(HTMLParser):
    def __init__(self) -> None:
        super().__init__()
        self.tags: list[tuple[str, dict[str, str]]] = []

    def handle_starttag(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
        self.tags.append((tag, {k: v or "" for k, v in attrs}))


def _elements(page: str) -> list[tuple[str, dict[str, str]]]:
    p = _Collect()
    p.feed(page)
    return p.tags


def test_page_is_self_contained(profile: Profile) -> None:
    page = render_timeline(_trace(), profile, title="demo")
    assert page.startswith("<!DOCTYPE html>")
    assert not re.search(r"""(src|href)\s*=\s*["']?https?:""", page)
    assert "<script" not in page
    assert "@import" not in page


def test_one_bar_per_action_and_resource_coloured_by_source(profile: Profile) -> None:
    tags = _elements(timeline_svg(_trace(), profile))
    bars = [a for t, a in tags if t == "rect" and "bar" in a.get("class", "").split()]
    got = {(a["data-action-id"], a["data-resource"]) for a in bars}
    assert got == {
        ("wave", "right_arm"),
        ("turn", "carriage"),
        ("point", "left_arm"),
        ("joy", "brows"),
        ("joy", "eyes"),
        ("space", "right_arm"),
        ("late", "right_arm"),
        ("eye", "head"),
        ("bg", "left_arm"),
        ("safe", "left_arm"),
    }
    for a in bars:
        assert a["fill"] == SOURCE_COLOURS[a["data-source"]]
    late = next(a for a in bars if a["data-action-id"] == "late")
    assert (float(late["data-start"]), float(late["data-end"])) == (5.0, 7.0)
    composite = [a for t, a in tags if a.get("class") == "composite"]
    assert {a["data-resource"] for a in composite} == {"carriage", "head", "left_arm"}


def test_cuts_ignored_and_delayed_tags_are_marked(profile: Profile) -> None:
    tags = _elements(timeline_svg(_trace(), profile))
    cuts = [a for t, a in tags if a.get("class") == "cut"]
    assert [(a["data-action-id"], a["data-t"], a["data-by"]) for a in cuts] == [
        ("space", "3.200", "exh2")
    ]
    ignored = [a for t, a in tags if a.get("class") == "ignored"]
    assert [(a["data-action-id"], a["data-resource"], a["data-t"]) for a in ignored] == [
        ("lost", "left_arm", "3.000")
    ]
    waits = [a for t, a in tags if a.get("class") == "wait"]
    assert [(a["data-action-id"], a["data-t"], a["data-start"]) for a in waits] == [
        ("late", "4.500", "5.000")
    ]


def test_speech_row_places_words_between_marks(profile: Profile) -> None:
    tags = _elements(timeline_svg(_trace(), profile))
    words = [a for t, a in tags if a.get("class") == "word"]
    assert len(words) == len(TEXT.split())
    times = [float(a["data-t"]) for a in words]
    assert times == sorted(times)
    assert times[0] == 0.0
    assert TEXT[24:28] == "Meet"
    assert times[3] == pytest.approx(1.5)  # the word at mark t1 (offset 24)
    speaking = [a for t, a in tags if a.get("class") == "speaking"]
    assert [(a["data-start"], a["data-end"]) for a in speaking] == [
        ("0.000", "2.400"),
        ("2.800", "7.000"),
    ]


def test_write_timeline_creates_parents(profile: Profile, tmp_path: Path) -> None:
    out = write_timeline(_trace(), tmp_path / "a" / "b.html", profile, title="x")
    assert out.read_text(encoding="utf-8").count("<svg") == 1


# --------------------------------------------------------------------------- browser

_CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")

_MEASURE = """
<script>
const svg = document.querySelector('svg.timeline');
const tick = (t) => document.querySelector(`line.tick[data-t="${t}"]`).getBoundingClientRect().left;
const rows = {};
for (const r of svg.querySelectorAll('rect[data-row]')) {
  const b = r.getBoundingClientRect(); rows[r.dataset.row] = [b.top, b.bottom];
}
const bars = [];
for (const el of svg.querySelectorAll('rect.bar')) {
  const b = el.getBoundingClientRect();
  bars.push({id: el.dataset.actionId, res: el.dataset.resource, start: +el.dataset.start,
             end: +el.dataset.end, left: b.left, right: b.right, mid: (b.top + b.bottom) / 2});
}
const out = document.createElement('pre');
out.id = 'measured';
out.textContent = JSON.stringify({t0: tick(0), t5: tick(5), rows, bars});
document.body.appendChild(out);
</script>
"""


def _chromium(tmp: Path, *args: str) -> subprocess.CompletedProcess[str]:
    assert _CHROMIUM is not None
    return subprocess.run(
        [
            _CHROMIUM,
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--disable-quic",
            "--no-first-run",
            "--disable-background-networking",
            "--disable-component-update",
            "--disable-sync",
            f"--user-data-dir={tmp / 'profile'}",
            *args,
        ],
        capture_output=True,
        text=True,
        timeout=90,
        check=False,
    )


@pytest.mark.browser
@pytest.mark.skipif(
    _CHROMIUM is None, reason="chromium is not installed (apt-get install chromium)"
)
def test_browser_renders_bars_where_the_trace_says(profile: Profile, tmp_path: Path) -> None:
    page = render_timeline(_trace(), profile, title="browser check")
    path = tmp_path / "timeline.html"
    path.write_text(page.replace("</body>", _MEASURE + "</body>"), encoding="utf-8")
    proc = _chromium(tmp_path, "--window-size=1400,600", "--dump-dom", path.as_uri())
    match = re.search(r'<pre id="measured">(.*?)</pre>', proc.stdout, re.S)
    assert match, f"no measurement in the rendered DOM:\n{proc.stderr[-2000:]}"
    data = json.loads(match.group(1).replace("&quot;", '"'))
    px_per_s = (data["t5"] - data["t0"]) / 5.0
    assert px_per_s > 10
    assert len(data["bars"]) == 10
    for bar in data["bars"]:
        assert bar["left"] == pytest.approx(data["t0"] + bar["start"] * px_per_s, abs=1.0), bar
        assert bar["right"] == pytest.approx(data["t0"] + bar["end"] * px_per_s, abs=1.0), bar
        top, bottom = data["rows"][bar["res"]]
        assert top < bar["mid"] < bottom, bar

    shot = tmp_path / "shot.png"
    proc = _chromium(tmp_path, "--window-size=1000,420", f"--screenshot={shot}", path.as_uri())
    assert shot.is_file() and shot.stat().st_size > 5000, proc.stderr[-2000:]


def test_mirror_delegation_is_marked_on_the_arm_that_took_over(profile: Profile) -> None:
    tags = _elements(timeline_svg(_trace(), profile))
    mirror = [a for t, a in tags if a.get("class") == "mirror"]
    assert [(a["data-action-id"], a["data-resource"]) for a in mirror] == [("exh", "left_arm")]
