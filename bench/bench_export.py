"""Benchmark: exporting a trace to MCAP, rosbag2, ELAN and CSV (not a test; prints a table).

Measures, on this machine and in this process, for the trace of the longest bundled
scenario (``mentor1_robot``, ~90 s of speech, ~640 events) played in virtual time:

* the pure step alone (``build_recording``: intervals, words, pose, gaze, pointing);
* each writer end to end (``export_trace``), best of a few runs after one warm-up run
  (the warm-up pays the one-time imports: rosbags' type store alone takes ~0.5 s);
* the live stream's per-event cost (``FoxgloveLive.on_event`` with no client);
* reference: reading and writing the same trace as JSONL (``read_trace`` + ``write_trace``),
  the floor any exporter of this trace pays.

Ratios are against that reference. Target (issue 16): every export of a 70 s scenario
in well under a second, so a study's sessions export in a batch without waiting.

Run: ``python bench/bench_export.py``
"""

from __future__ import annotations

import importlib.util
import shutil
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

from mentorguide.export import export_trace
from mentorguide.export.model import build_recording, room_from_tour
from mentorguide.player import run
from mentorguide.player.session import default_tour
from mentorguide.tour import bundled_corpus_path
from mentorguide.trace import read_trace, write_trace


def _best(fn: Callable[[], object], repeat: int = 5) -> float:
    fn()  # warm-up: imports, caches
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def _size(path: Path) -> int:
    return sum(p.stat().st_size for p in path.rglob("*")) if path.is_dir() else path.stat().st_size


def main() -> None:
    tour = default_tour()
    text = (bundled_corpus_path() / "mentor1_robot" / "scenario.txt").read_text(encoding="utf-8")
    events = run(text, tour=tour, seed=1).trace.events
    duration = float(events[-1]["t"])
    tmp = Path(tempfile.mkdtemp(prefix="bench-export-"))
    try:
        jsonl = tmp / "trace.jsonl"
        reference = _best(lambda: read_trace(write_trace(events, jsonl)))
        rows: list[tuple[str, float, int | None]] = [
            ("reference: JSONL write + read", reference, _size(jsonl))
        ]
        room = room_from_tour(tour)
        rows.append(
            ("pure step (build_recording)", _best(lambda: build_recording(events, room)), None)
        )
        outputs = {"csv": "run.csv", "eaf": "run.eaf"}
        if importlib.util.find_spec("mcap") and importlib.util.find_spec("rosbags"):
            outputs.update({"mcap": "run.mcap", "rosbag2": "run_bag"})
        for fmt, name in outputs.items():
            out = tmp / name
            took = _best(lambda out=out: export_trace(events, out, tour=tour))
            rows.append((f"export {fmt}", took, _size(out)))
        if importlib.util.find_spec("foxglove"):
            from mentorguide.export.live import FoxgloveLive

            with FoxgloveLive(port=0, room=room) as live:

                def stream() -> None:
                    for e in events:
                        live.on_event(e)

                took = _best(stream, repeat=3)
                rows.append(("live: every event (no client)", took, None))
                per_event = took / len(events)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    print(f"trace: {len(events)} events, {duration:.1f} s scenario (mentor1_robot, seed 1)")
    print(f"{'what':<32} {'time':>10} {'× ref':>7} {'size':>10}")
    for what, took, size in rows:
        kib = f"{size / 1024:.1f} KiB" if size is not None else ""
        print(f"{what:<32} {took * 1000:8.1f} ms {took / reference:7.1f} {kib:>10}")
    if importlib.util.find_spec("foxglove"):
        print(f"live stream: {per_event * 1e6:.0f} µs per event")


if __name__ == "__main__":
    main()
