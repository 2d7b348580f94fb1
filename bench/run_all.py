"""Issue 15's targets in one table: each measured here, its ratio, and a verdict.

Runs the issue-15 row of each bench in this process (the lint row starts processes):

- started / ignored MENTOR-1 request p50 against a bare ``loop.call_soon`` round trip
  on the same virtual loop (bench_control), ≤ 4× each;
- the ~70 s corpus scenario with words, full stack in virtual time (bench_player),
  ≤ 5 ms (the trace byte-identical: tests/player/test_reference_traces.py);
- ``mentorguide lint`` on the paper listing, whole process, against ``python -c
  "import pydantic, lark"`` (bench_lint), ≤ 1.5×;
- parse + validate of a 1 MB scenario, peak extra memory against the input's UTF-8
  size (bench_parse), ≤ 3×;
- ``run_experiment`` on the bundled corpus, 5 seeds, in process (bench_experiment),
  ≤ 0.5 s.

Times are wall time, with CPU time beside them where it is this process's: on a shared
machine wall time includes the other processes' load. No row caches anything across
runs, and no trace event is skipped. ``--instructions`` adds the two absolute-time rows
counted in callgrind instructions against their budgets (bench_instructions; needs
valgrind, about two minutes): the times themselves move 2–2.5× between machines.
Usage: ``python bench/run_all.py [--quick] [--instructions]``.
"""

from __future__ import annotations

import argparse
import shutil
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

import bench_control
import bench_experiment
import bench_instructions
import bench_lint
import bench_parse
import bench_player

__all__ = ["main"]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0] if __doc__ else None)
    parser.add_argument("--quick", action="store_true", help="fewer rounds (a smoke run)")
    parser.add_argument(
        "--instructions",
        action="store_true",
        help="also count the play and experiment in instructions (valgrind)",
    )
    args = parser.parse_args(argv)
    q = args.quick
    rows: list[tuple[str, str, float, float, str]] = []  # what, measured, value, target, unit

    r = bench_control.request_ratios(600 if q else 3000)
    ref = r["call_soon_us"]
    for kind in ("started", "ignored"):
        us = r[f"{kind}_us"]
        rows.append(
            (
                f"MENTOR-1 {kind} request p50 / call_soon",
                f"{us:.2f} µs / {ref:.2f} µs (stock loop {r['stock_call_soon_us']:.2f})",
                us / ref,
                4.0,
                "×",
            )
        )
    p = bench_player.virtual_target(5 if q else 21)
    rows.append(
        (
            "70 s scenario with words, virtual time",
            f"{p['wall_ms']:.2f} ms wall, {p['cpu_ms']:.2f} ms CPU",
            p["wall_ms"],
            5.0,
            " ms",
        )
    )
    lint = bench_lint.lint_ratio(5 if q else 15)
    rows.append(
        (
            "lint whole process / import pydantic, lark",
            f"{lint['lint_s'] * 1000:.0f} ms / {lint['floor_s'] * 1000:.0f} ms"
            f" (unneeded imports: {lint['unwanted_names'] or 'none'})",
            lint["ratio"],
            1.5,
            "×",
        )
    )
    mem = bench_parse.memory(1.0)
    rows.append(
        (
            "parse + validate 1 MB: peak extra / input",
            f"{mem['peak'] / 1e6:.2f} MB / {mem['utf8'] / 1e6:.2f} MB UTF-8"
            f" ({mem['peak'] / mem['str']:.2f}× the str)",
            mem["peak"] / mem["utf8"],
            3.0,
            "×",
        )
    )
    e = bench_experiment.in_process(5, 1 if q else 3)
    rows.append(
        (
            "experiment, bundled corpus, 5 seeds",
            f"{e['wall_s']:.3f} s wall, {e['cpu_s']:.3f} s CPU, {e['runs']:.0f} runs",
            e["wall_s"],
            0.5,
            " s",
        )
    )
    if args.instructions and shutil.which("valgrind") is None:
        print("--instructions: valgrind is not installed (Debian: apt install valgrind)")
    elif args.instructions:
        for unit, (what, budget) in bench_instructions.BUDGETS.items():
            n = bench_instructions.count(unit)
            rows.append(
                (
                    what.split(" (")[0] + ", instructions",
                    f"{n / 1e6:.1f} M / {budget / 1e6:.1f} M budget",
                    n / budget,
                    1.0,
                    "×",
                )
            )

    w = max(len(row[0]) for row in rows)
    m = max(len(row[1]) for row in rows)
    print(f"{'issue 15 target':<{w}}  {'measured':<{m}}  {'value':>9}  {'target':>8}  verdict")
    print("-" * (w + m + 34))
    met = 0
    for what, measured, value, target, unit in rows:
        ok = value <= target
        met += ok
        print(
            f"{what:<{w}}  {measured:<{m}}  {value:>8.2f}{unit.strip() or ' ':<1}"
            f"  {'≤ ' + format(target, 'g') + unit.strip():>8}  {'meets' if ok else 'MISSES'}"
        )
    print(f"\n{met} of {len(rows)} targets met on this run.")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
