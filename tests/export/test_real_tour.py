"""A trace of a real ``mentorguide tour --fast`` (with a failed move and a skip) exports with
its exhibits, navigation and every executed action."""

from __future__ import annotations

import csv
from pathlib import Path
from typing import Any

import pytest

from mentorguide.cli import main
from mentorguide.export import export_trace
from mentorguide.export.model import build_recording, room_from_tour
from mentorguide.tour import Tour
from mentorguide.trace import read_trace


@pytest.fixture(scope="module")
def real_tour(tmp_path_factory: pytest.TempPathFactory) -> list[dict[str, Any]]:
    path = tmp_path_factory.mktemp("tour") / "tour.jsonl"
    code = main(
        [
            "tour",
            "--fast",
            "--quiet",
            "--exhibits",
            "soft_gripper,exoskeleton,3d_printer_lab",
            "--fault",
            "nav:exoskeleton",
            "--trace",
            str(path),
        ]
    )
    assert code == 0
    return read_trace(path)


def test_exhibits_navigation_and_actions(
    real_tour: list[dict[str, Any]], tour: Tour, tmp_path: Path
) -> None:
    import pympi

    done = [e for e in real_tour if e["event"] == "exhibit_done"]
    assert [e["outcome"] for e in done] == ["presented", "skipped", "presented"]
    eaf = pympi.Elan.Eaf(str(export_trace(real_tour, tmp_path / "tour.eaf", tour=tour)))
    exhibits = sorted(eaf.get_annotation_data_for_tier("exhibits"))
    assert [v.split(": ", 1)[1].split(" (")[0] for _, _, v in exhibits] == [
        "presented",
        "skipped",
        "presented",
    ]
    navs = [e for e in real_tour if e["event"] in ("nav_done", "nav_fail")]
    navigation = sorted(eaf.get_annotation_data_for_tier("navigation"))
    assert len(navigation) == len(navs)
    assert sum("fail" in v for _, _, v in navigation) == sum(e["event"] == "nav_fail" for e in navs)
    for (a, b, _), (start, end) in zip(
        navigation,
        [
            (s["t"], e["t"])
            for s, e in zip([e for e in real_tour if e["event"] == "nav_start"], navs, strict=True)
        ],
        strict=True,
    ):
        assert (a, b) == (round(start * 1000), max(round(end * 1000), round(start * 1000) + 1))
    rec = build_recording(real_tour, room_from_tour(tour))
    starts = [e for e in real_tour if e["event"] == "start"]
    assert len(rec.intervals) == len(starts)
    with export_trace(real_tour, tmp_path / "tour.csv").open(encoding="utf-8") as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == len(starts)
    assert {"soft_gripper", "3d_printer_lab"} <= {r["exhibit"] for r in rows}
    # the base reached each stand it drove to
    for e in real_tour:
        if e["event"] == "nav_done":
            at = [p for p in rec.poses if p.t <= e["t"]][-1]
            assert [at.x, at.y, at.heading] == pytest.approx(e["pose"])


def test_mcap_of_a_real_tour(real_tour: list[dict[str, Any]], tour: Tour, tmp_path: Path) -> None:
    pytest.importorskip("mcap", reason="needs the export extra")
    import json

    from mcap.reader import make_reader

    out = export_trace(real_tour, tmp_path / "tour.mcap", tour=tour)
    with out.open("rb") as fh:
        messages = [(c.topic, json.loads(m.data)) for _, c, m in make_reader(fh).iter_messages()]
    tour_events = [p["event"] for t, p in messages if t == "/mentorguide/tour"]
    assert tour_events[0] == "tour_start" and tour_events[-1] == "tour_done"
    assert tour_events.count("exhibit_start") == 3
    assert sum(t == "/mentorguide/events" for t, _ in messages) == len(real_tour)
