"""Benchmark: ``mentorguide lint`` on the paper's listing, whole process, against the
bare import of its two core libraries.

Runs, alternately, ``python -m mentorguide lint LISTING`` (the paper's 2 KB scenario
listing, saved to a temporary file) and ``python -c "import pydantic, lark"`` (the
floor: a lint cannot start faster than its dependencies import), each as a fresh
process, and compares the medians. Issue 15's target: ≤ 1.5× the import. Also lists
whether lint imported httpx, ssl, asyncio or zenoh (it needs none of them), and shows a
reference that is not lint: the same import plus one pydantic model validated (what any
command that checks input with a pydantic ``BaseModel`` pays before doing anything).

Usage: ``python bench/bench_lint.py [--runs N]``.
"""

from __future__ import annotations

import argparse
import os
import resource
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
_ONE_MODEL = (
    "import pydantic, lark\nfrom pydantic import BaseModel\nclass M(BaseModel):\n    x: int\nM(x=1)"
)
"""The floor plus one pydantic model: its import, schema build and plugin discovery."""


def _listing() -> str:
    if _PAPER.is_file():
        src = _PAPER.read_text(encoding="utf-8")
        return src.split("\\begin{lstlisting}")[1].split("\\end{lstlisting}")[0]
    from mentorguide.tour import bundled_corpus_path, load_corpus  # no paper: a corpus one

    corpus = load_corpus(bundled_corpus_path())
    return next(e.scenario for e in corpus.exhibits if e.scenario)


def _run(cmd: list[str], env: dict[str, str] | None = None) -> tuple[float, float]:
    """Wall and CPU (user + system) seconds of one process."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    subprocess.run(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, check=False, env=env)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return wall, (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)


def _median(samples: list[tuple[float, float]], which: int) -> float:
    return statistics.median(s[which] for s in samples)


def lint_ratio(runs: int = 15) -> dict[str, Any]:
    """Median wall (and CPU) seconds of a lint process and of the import floor, and their
    ratio; also, for reference, one pydantic model, and both with bytecode compiled."""
    with tempfile.TemporaryDirectory() as tmp:
        listing = Path(tmp) / "listing.txt"
        listing.write_text(_listing(), encoding="utf-8")
        lint = [sys.executable, "-m", "mentorguide", "lint", str(listing)]
        floor = [sys.executable, "-c", "import pydantic, lark"]
        model = [sys.executable, "-c", _ONE_MODEL]
        # As installed: pip compiles a package's bytecode at install time, while an editable
        # checkout under PYTHONDONTWRITEBYTECODE compiles mentorguide's 150 KB of source on
        # every run (pydantic and lark come compiled). Both sides get bytecode here, kept
        # in this temporary folder (written by the warm-up runs, gone after the bench).
        compiled = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
        compiled["PYTHONPYCACHEPREFIX"] = str(Path(tmp) / "pycache")
        for cmd in (lint, floor, model):  # warm the file cache
            _run(cmd)
        _run(lint, compiled), _run(floor, compiled)  # and compile
        lint_s, floor_s, model_s, lint_c, floor_c = [], [], [], [], []
        for _ in range(runs):
            lint_s.append(_run(lint))
            floor_s.append(_run(floor))
            model_s.append(_run(model))
            lint_c.append(_run(lint, compiled))
            floor_c.append(_run(floor, compiled))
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
    lint_med, floor_med = _median(lint_s, 0), _median(floor_s, 0)
    return {
        "lint_s": lint_med,
        "floor_s": floor_med,
        "ratio": lint_med / floor_med,
        "lint_cpu_s": _median(lint_s, 1),
        "floor_cpu_s": _median(floor_s, 1),
        "model_s": _median(model_s, 0),
        "model_cpu_s": _median(model_s, 1),
        "compiled_lint_s": _median(lint_c, 0),
        "compiled_lint_cpu_s": _median(lint_c, 1),
        "compiled_floor_s": _median(floor_c, 0),
        "compiled_floor_cpu_s": _median(floor_c, 1),
        "unwanted_names": out[-1] if out else "",
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0] if __doc__ else None)
    parser.add_argument("--runs", type=int, default=15, help="processes of each kind")
    args = parser.parse_args(argv)
    r = lint_ratio(args.runs)
    print(f"mentorguide lint on the paper listing, whole process, median of {args.runs}")
    print(f"{'what':<36}{'wall ms':>9}{'ratio':>8}{'cpu ms':>8}{'ratio':>8}{'target':>8}  verdict")

    def row(
        label: str, wall: float, cpu: float, floor: tuple[float, float], tail: str = ""
    ) -> None:
        print(
            f"{label:<36}{wall * 1000:>9.1f}{wall / floor[0]:>7.2f}×"
            f"{cpu * 1000:>8.1f}{cpu / floor[1]:>7.2f}×{tail}"
        )

    floor = (r["floor_s"], r["floor_cpu_s"])
    row('python -c "import pydantic, lark"', *floor, floor)
    verdict = "meets" if r["ratio"] <= TARGET else "MISSES"
    row(
        "mentorguide lint LISTING", r["lint_s"], r["lint_cpu_s"], floor, f"{'≤ 1.5×':>8}  {verdict}"
    )
    row("reference: + one pydantic model", r["model_s"], r["model_cpu_s"], floor)
    compiled = (r["compiled_floor_s"], r["compiled_floor_cpu_s"])
    print("with bytecode compiled, as an installed package has it (for reference):")
    row('python -c "import pydantic, lark"', *compiled, compiled)
    row("mentorguide lint LISTING", r["compiled_lint_s"], r["compiled_lint_cpu_s"], compiled)
    names = r["unwanted_names"]
    print(f"imported by lint, not needed: {names or 'none'} (of {', '.join(_UNWANTED)})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
