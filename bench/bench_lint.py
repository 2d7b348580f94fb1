"""Benchmark: ``mentorguide lint`` on the paper's listing, whole process, against the
bare import of its two core libraries.

Runs, alternately, ``python -m mentorguide lint LISTING`` (the paper's 2 KB scenario
listing, saved to a temporary file) and two floors, each as a fresh process, and
compares the medians:

- ``python -c "import pydantic, lark"``: issue 15's floor (a lint cannot start faster
  than its dependencies import); target ≤ 1.5×;
- ``python -c "from pydantic import BaseModel; import lark"``: the same with pydantic's
  model layer, which the design card's choice (profiles, tours and actions are pydantic
  models) makes a lint import whatever it does.

Every process runs with bytecode compiled, as an installed package has it: pip compiles
at install time, while an editable checkout under ``PYTHONDONTWRITEBYTECODE`` would
compile mentorguide's 150 KB of source on every run (pydantic and lark come compiled).
The source is compiled with ``compileall`` into a ``PYTHONPYCACHEPREFIX`` folder, the
warm-up runs add what else each process imports (the standard library, pydantic, lark:
with a prefix Python reads bytecode only from there), and the timed runs only read it.
The folder is temporary: nothing is kept across runs of the bench. ``--from-source``
adds the rows of an uncompiled checkout, for reference.

``--instructions`` also counts each process's instructions with callgrind (valgrind),
which, unlike wall time, does not move with the load of a shared machine.

Also lists whether lint imported httpx, ssl, asyncio or zenoh (it needs none of them),
and shows a reference that is not lint: the import plus one pydantic model validated.

Usage: ``python bench/bench_lint.py [--runs N] [--instructions] [--from-source]``.
"""

from __future__ import annotations

import argparse
import os
import re
import resource
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

__all__ = ["FLOORS", "callgrind_instructions", "lint_ratio", "main"]

_ROOT = Path(__file__).resolve().parents[1]
_PAPER = _ROOT.parent / "shared" / "paper" / "000_8b1df26e8d4c5b21.txt"
TARGET = 1.5
_UNWANTED = ("httpx", "ssl", "asyncio", "zenoh")
FLOORS = {
    "floor": "import pydantic, lark",
    "model_floor": "from pydantic import BaseModel; import lark",
}
"""The two floors: issue 15's, and the same with pydantic's model layer."""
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


def _environments(tmp: Path) -> tuple[dict[str, str], dict[str, str], dict[str, str]]:
    """(compiling, compiled, from source): the environment of the warm-up runs, which
    write bytecode into ``tmp/pycache``; of the timed runs, which only read it; and of an
    editable checkout as the brief sets it (``PYTHONDONTWRITEBYTECODE``, no prefix)."""
    base = {
        k: v
        for k, v in os.environ.items()
        if k not in ("PYTHONDONTWRITEBYTECODE", "PYTHONPYCACHEPREFIX")
    }
    compiling = {**base, "PYTHONPYCACHEPREFIX": str(tmp / "pycache")}
    compiled = {**compiling, "PYTHONDONTWRITEBYTECODE": "1"}
    source = {**base, "PYTHONDONTWRITEBYTECODE": "1"}
    return compiling, compiled, source


def _compile_package(compiling: dict[str, str]) -> None:
    """``compileall`` of mentorguide into the prefix, as pip does at install time."""
    import mentorguide

    package = Path(mentorguide.__file__).parent
    code = (
        f"import compileall, sys; sys.exit(not compileall.compile_dir({str(package)!r}, quiet=1))"
    )
    subprocess.run([sys.executable, "-c", code], env=compiling, check=True)


def _commands(listing: Path) -> dict[str, list[str]]:
    py = sys.executable
    return {
        "lint": [py, "-m", "mentorguide", "lint", str(listing)],
        **{name: [py, "-c", code] for name, code in FLOORS.items()},
        "model": [py, "-c", _ONE_MODEL],
    }


def lint_ratio(runs: int = 15, *, from_source: bool = False) -> dict[str, Any]:
    """Median wall (and CPU) seconds of a lint process and of each floor, with bytecode
    compiled, and the ratios; also one pydantic model for reference, and with
    ``from_source`` lint and the floor from an uncompiled checkout."""
    with tempfile.TemporaryDirectory() as tmp_name:
        tmp = Path(tmp_name)
        listing = tmp / "listing.txt"
        listing.write_text(_listing(), encoding="utf-8")
        compiling, compiled, source = _environments(tmp)
        cmds = _commands(listing)
        _compile_package(compiling)
        for cmd in cmds.values():  # warm the file cache and compile what each imports
            _run(cmd, compiling)
        samples: dict[str, list[tuple[float, float]]] = {name: [] for name in cmds}
        if from_source:
            samples["source_lint"], samples["source_floor"] = [], []
        for _ in range(runs):
            for name, cmd in cmds.items():
                samples[name].append(_run(cmd, compiled))
            if from_source:
                samples["source_lint"].append(_run(cmds["lint"], source))
                samples["source_floor"].append(_run(cmds["floor"], source))
        probe = (
            "import runpy, sys; sys.argv = ['mentorguide', 'lint', sys.argv[1]]\n"
            "try:\n    runpy.run_module('mentorguide', run_name='__main__')\n"
            "except SystemExit:\n    pass\n"
            f"print('UNWANTED=' + ','.join(m for m in {_UNWANTED!r} if m in sys.modules))"
        )
        stdout = subprocess.run(
            [sys.executable, "-c", probe, str(listing)],
            capture_output=True,
            text=True,
            env=compiled,
        ).stdout
        out = [
            line.removeprefix("UNWANTED=")
            for line in stdout.splitlines()
            if line.startswith("UNWANTED=")
        ]
    r: dict[str, Any] = {}
    for name, s in samples.items():
        r[f"{name}_s"], r[f"{name}_cpu_s"] = _median(s, 0), _median(s, 1)
    r["ratio"] = r["lint_s"] / r["floor_s"]
    r["model_floor_ratio"] = r["lint_s"] / r["model_floor_s"]
    r["unwanted_names"] = out[-1] if out else ""
    return r


_COLLECTED = re.compile(r"Collected : (\d+)")


def callgrind_instructions(repeat: int = 1) -> dict[str, int] | None:
    """Instructions of each process (lint, the floors, one model) under callgrind, with
    bytecode compiled; the least of ``repeat`` runs. None without valgrind."""
    valgrind = shutil.which("valgrind")
    if valgrind is None:
        return None
    with tempfile.TemporaryDirectory() as tmp_name:
        tmp = Path(tmp_name)
        listing = tmp / "listing.txt"
        listing.write_text(_listing(), encoding="utf-8")
        compiling, compiled, _ = _environments(tmp)
        cmds = _commands(listing)
        _compile_package(compiling)
        for cmd in cmds.values():
            _run(cmd, compiling)
        counts: dict[str, int] = {}
        for _ in range(repeat):
            for name, cmd in cmds.items():
                done = subprocess.run(
                    [valgrind, "--tool=callgrind", f"--callgrind-out-file={tmp / 'cg.out'}", *cmd],
                    env=compiled,
                    capture_output=True,
                    text=True,
                    check=False,
                )
                found = _COLLECTED.search(done.stderr)
                if found is None:
                    raise RuntimeError(f"callgrind gave no count for {name}: {done.stderr[-500:]}")
                n = int(found.group(1))
                counts[name] = min(n, counts.get(name, n))
    return counts


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0] if __doc__ else None)
    parser.add_argument("--runs", type=int, default=15, help="processes of each kind")
    parser.add_argument(
        "--instructions", action="store_true", help="also count instructions (callgrind)"
    )
    parser.add_argument(
        "--from-source", action="store_true", help="also time an uncompiled checkout"
    )
    args = parser.parse_args(argv)
    r = lint_ratio(args.runs, from_source=args.from_source)
    print(f"mentorguide lint on the paper listing, whole process, median of {args.runs},")
    print("bytecode compiled for every process (as installed)")
    head = f"{'what':<50}{'wall ms':>9}{'ratio':>8}{'cpu ms':>8}{'ratio':>8}"
    print(f"{head}{'target':>8}  verdict")

    def row(label: str, name: str, floor: str, target: bool = False) -> None:
        wall, cpu = r[f"{name}_s"], r[f"{name}_cpu_s"]
        fw, fc = r[f"{floor}_s"], r[f"{floor}_cpu_s"]
        tail = ""
        if target:
            verdict = "meets" if wall / fw <= TARGET else "MISSES"
            tail = f"{'≤ 1.5×':>8}  {verdict}"
        print(
            f"{label:<50}{wall * 1000:>9.1f}{wall / fw:>7.2f}×{cpu * 1000:>8.1f}{cpu / fc:>7.2f}×"
            f"{tail}"
        )

    print(f"against the floor, python -c {FLOORS['floor']!r}:")
    row("  the floor", "floor", "floor")
    row("  mentorguide lint LISTING", "lint", "floor", target=True)
    row("  reference: + one pydantic model", "model", "floor")
    print(f"against the model floor, python -c {FLOORS['model_floor']!r}:")
    row("  the model floor", "model_floor", "model_floor")
    row("  mentorguide lint LISTING", "lint", "model_floor", target=True)
    if args.from_source:
        print("from source (an editable checkout, PYTHONDONTWRITEBYTECODE), for reference:")
        row("  the floor", "source_floor", "source_floor")
        row("  mentorguide lint LISTING", "source_lint", "source_floor")
    names = r["unwanted_names"]
    print(f"imported by lint, not needed: {names or 'none'} (of {', '.join(_UNWANTED)})")
    if args.instructions:
        counts = callgrind_instructions()
        if counts is None:
            print("instructions: valgrind not found, not counted")
        else:
            print("instructions (callgrind, bytecode compiled):")
            print(f"{'what':<50}{'M instr':>9}{'/ floor':>9}{'/ model floor':>15}  verdict")
            for label, name in (
                ("  the floor", "floor"),
                ("  the model floor", "model_floor"),
                ("  reference: + one pydantic model", "model"),
                ("  mentorguide lint LISTING", "lint"),
            ):
                n = counts[name]
                verdict = ""
                if name == "lint":
                    verdict = "  ".join(
                        f"{'meets' if n / counts[f] <= TARGET else 'MISSES'} ({label})"
                        for f, label in (("floor", "floor"), ("model_floor", "model floor"))
                    )
                print(
                    f"{label:<50}{n / 1e6:>9.0f}{n / counts['floor']:>8.2f}×"
                    f"{n / counts['model_floor']:>14.2f}×  {verdict}"
                )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
