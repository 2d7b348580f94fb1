"""Issue 15's two time targets counted in instructions, which repeat on a loaded machine.

The 70 s play (≤ 5 ms) and the experiment (≤ 0.5 s) are times on the machine the issue
was filed on. Wall time on a shared 2-core machine moves 2–3× with the load, and
another machine moves it again (the one of session 4 ran the same code 2–2.5× slower
than the one of session 3). ``valgrind --tool=callgrind`` counts the instructions a
process executes: the same for the same interpreter, code and input, whatever else
runs. This bench counts one unit of each target as the difference between a process
doing ``n`` units and one doing ``n + k`` (setup, imports and warm-up cancel out), and
judges it against a budget: the target time × the instructions per second that the same
workload ran at on the filing machine (quiet, at 3e26649: a 70 s play, 53.4 M
instructions, took 11.88 ms; the experiment, 3 553 M, 0.57 s).

Two things would not cancel out, and are taken out of both processes alike. The
collector's first gen-1 collection, which walks the ~3 700 objects setup left in the
young generations (pydantic's and the dataclasses' fields, functions, types), falls
within the ``k`` units of one process and not the other: a ``gc.collect()`` after the
warm-up moves setup's objects to the old generation first, as a long-running process
has them (the plays' own collections are still counted). And address randomisation
moves CPython's method-cache hits by up to ±0.13 M a play from run to run: the
children run under ``setarch -R`` (no randomisation) where it is installed.

Usage: ``python bench/bench_instructions.py [play|experiment ...]`` (needs valgrind;
about a minute under it for the experiment).
"""

from __future__ import annotations

import argparse
import gc
import re
import shutil
import subprocess
import sys
import tempfile
from collections.abc import Callable
from pathlib import Path

__all__ = ["BUDGETS", "count", "main"]

BUDGETS: dict[str, tuple[str, float]] = {
    # unit: (what, budget in instructions)
    "play": ("70 s scenario with words, virtual time (≤ 5 ms)", 5.0 * 53.4e6 / 11.88),
    "experiment": ("experiment, bundled corpus, 5 seeds (≤ 0.5 s)", 0.5 * 3553e6 / 0.57),
}
_EXTRA = {"play": 4, "experiment": 1}  # the k units counted on top of one


def _unit(name: str) -> Callable[[], None]:
    """The workload of one unit, set up (imports, profile, corpus) before it is returned."""
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    from mentorguide.profile import load_profile

    profile = load_profile("mentor1")
    if name == "play":
        import bench_player

        _, scenario, tour, _ = bench_player.pick_70s(profile)
        return lambda: bench_player.full_play(profile, scenario, tour)
    from mentorguide.experiment.runner import run_experiment
    from mentorguide.tour import bundled_corpus_path, load_corpus

    corpus = load_corpus(bundled_corpus_path())
    return lambda: run_experiment(corpus, profile, seeds=5) and None


def _collected(name: str, units: int) -> int:
    with tempfile.TemporaryDirectory() as tmp:
        fixed = ["setarch", "-R"] if shutil.which("setarch") else []  # no address randomisation
        out = subprocess.run(
            [
                *fixed,
                "valgrind",
                "--tool=callgrind",
                f"--callgrind-out-file={Path(tmp) / 'cg'}",
                sys.executable,
                __file__,
                "--child",
                name,
                str(units),
            ],
            capture_output=True,
            text=True,
            check=True,
        )
    found = re.search(r"Collected : (\d+)", out.stderr)
    if found is None:
        raise RuntimeError(f"callgrind printed no count for {name}:\n{out.stderr[-2000:]}")
    return int(found.group(1))


def count(name: str) -> float:
    """Instructions of one unit: (n + k units) − (n units), over k."""
    k = _EXTRA[name]
    return (_collected(name, 1 + k) - _collected(name, 1)) / k


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0] if __doc__ else None)
    parser.add_argument("units", nargs="*", metavar="UNIT", help="play, experiment (default: both)")
    parser.add_argument("--child", nargs=2, metavar=("UNIT", "N"), help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.child:
        run = _unit(args.child[0])
        run()  # warm-up: first-use costs (schemas, prepared checks) out of the count
        gc.collect()  # setup's objects to the old generation, as in a long-running process
        for _ in range(int(args.child[1])):
            run()
        return 0
    unknown = sorted(set(args.units) - set(BUDGETS))
    if unknown:
        parser.error(f"unknown unit {', '.join(unknown)}: choose from {', '.join(BUDGETS)}")
    if shutil.which("valgrind") is None:
        print("valgrind is not installed (Debian: apt install valgrind); nothing counted")
        return 1
    print(f"{'issue 15 target':<48}  {'instructions':>13}  {'budget':>9}  {'ratio':>6}  verdict")
    print("-" * 92)
    for name in args.units or BUDGETS:
        what, budget = BUDGETS[name]
        n = count(name)
        verdict = "meets" if n <= budget else "MISSES"
        print(
            f"{what:<48}  {n / 1e6:>11.1f} M  {budget / 1e6:>7.1f} M  {n / budget:>5.2f}×  {verdict}"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
