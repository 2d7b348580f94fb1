"""Benchmark: ``mentorguide lint`` on the paper's listing, whole process, against the
bare import of its two core libraries.

Runs, alternately, ``python -m mentorguide lint LISTING`` (the paper's 2 KB scenario
listing, saved to a temporary file) and ``python -c "import pydantic, lark"`` (the
floor: a lint cannot start faster than its dependencies import), each as a fresh
process, and compares the medians. Issue 15's target: ≤ 1.5× the import. Also lists
whether lint imported httpx, ssl, asyncio or zenoh (it needs none of them).

Usage: ``python bench/bench_lint.py [--runs N]``.
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

__all__ = ["lint_ratio", "main"]

_PAPER = Path(__file__).resolve().parents[2] / "shared" / "paper" / "000_8b1df26e8d4c5b21.txt"
TARGET = 1.5
_UNWANTED = ("httpx", "ssl", "asyncio", "zenoh")


def _listing() -> str:
    if _PAPER.is_file():
        src = _PAPER.read_text(encoding="utf-8")
        return src.split("\\begin{lstlisting}")[1].split("\\end{lstlisting}")[0]
    from mentorguide.tour import bundled_corpus_path, load_corpus  # no paper: a corpus one

    corpus = load_corpus(bundled_corpus_path())
    return next(e.scenario for e in corpus.exhibits if e.scenario)


def _wall(cmd: list[str]) -> float:
    t0 = time.perf_counter()
    subprocess.run(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, check=False)
    return time.perf_counter() - t0


def lint_ratio(runs: int = 15) -> dict[str, Any]:
    """Median wall seconds of a lint process and of the import floor, and their ratio."""
    with tempfile.TemporaryDirectory() as tmp:
        listing = Path(tmp) / "listing.txt"
        listing.write_text(_listing(), encoding="utf-8")
        lint = [sys.executable, "-m", "mentorguide", "lint", str(listing)]
        floor = [sys.executable, "-c", "import pydantic, lark"]
        _wall(lint), _wall(floor)  # warm the file cache
        lint_s, floor_s = [], []
        for _ in range(runs):
            lint_s.append(_wall(lint))
            floor_s.append(_wall(floor))
        probe = (
            "import runpy, sys; sys.argv = ['mentorguide', 'lint', sys.argv[1]]\n"
            "try:\n    runpy.run_module('mentorguide', run_name='__main__')\n"
            "except SystemExit:\n    pass\n"
            f"print('UNWANTED=' + ','.join(m for m in {_UNWANTED!r} if m in sys.modules))"
        )
        stdout = subprocess.run(
            [sys.executable, "-c", probe, str(listing)], capture_output=True, text=True
        ).stdout
        out = [
            line.removeprefix("UNWANTED=")
            for line in stdout.splitlines()
            if line.startswith("UNWANTED=")
        ]
    lint_med, floor_med = statistics.median(lint_s), statistics.median(floor_s)
    return {
        "lint_s": lint_med,
        "floor_s": floor_med,
        "ratio": lint_med / floor_med,
        "unwanted_names": out[-1] if out else "",
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0] if __doc__ else None)
    parser.add_argument("--runs", type=int, default=15, help="processes of each kind")
    args = parser.parse_args(argv)
    r = lint_ratio(args.runs)
    print(f"mentorguide lint on the paper listing, whole process, median of {args.runs}")
    print(f"{'what':<34}{'wall ms':>9}{'ratio':>8}{'target':>8}  verdict")
    floor_label = 'python -c "import pydantic, lark"'
    print(f"{floor_label:<34}{r['floor_s'] * 1000:>9.1f}{1.0:>7.2f}×")
    verdict = "meets" if r["ratio"] <= TARGET else "MISSES"
    print(
        f"{'mentorguide lint LISTING':<34}{r['lint_s'] * 1000:>9.1f}{r['ratio']:>7.2f}×"
        f"{'≤ 1.5×':>8}  {verdict}"
    )
    names = r["unwanted_names"]
    print(f"imported by lint, not needed: {names or 'none'} (of {', '.join(_UNWANTED)})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
