"""Benchmark: scenario parsing throughput and latency (not a test; prints a table).

Measures, on this machine and in this process:

* parse (syntax only) and parse + validate against MENTOR-1 and the tour, on a ~1 MB
  corpus built by repeating the corpus scenarios, with the tag cache warm (as in
  production, where a parser reads many scenarios with the same few dozen tags) and
  cold (every tag validated afresh);
* latency of a ~1.2 KB corpus scenario and of the paper's 2 KB listing;
* reference runs: a bare lark LALR parse of a tag-only grammar over the same corpus
  (lark's speed here), and a regex scan for tags (the speed of light for a scanner);
* the choice of lark parser for the tag grammar: LALR against Earley.

Targets (issue 2): parse >= 5 MB/s, parse + validate >= 3 MB/s, paper listing <= 0.3 ms.
Issue 15: parse + validate of one 1 MB scenario, peak extra memory (tracemalloc) <= 3x
the input (its UTF-8 size, the file; also shown against the ``str`` in memory, which is
larger for the corpus's Cyrillic text: two bytes a character).

Run: ``python bench/bench_parse.py [--mb 1.0]``
"""

from __future__ import annotations

import argparse
import gc
import re
import statistics
import sys
import time
import tracemalloc
from collections.abc import Callable
from pathlib import Path

from lark import Lark

from mentorguide.language import parse
from mentorguide.language import parser as parser_module
from mentorguide.language import validate as validate_module
from mentorguide.profile import load_profile
from mentorguide.tour import bundled_corpus_path, load_corpus

_REPO = Path(__file__).resolve().parent.parent
_PAPER = _REPO.parent / "shared" / "paper" / "000_8b1df26e8d4c5b21.txt"

_BARE_GRAMMAR = r"""
start: (TEXT | tag)*
tag: "<" NAME ":" VALUE (";" VALUE)* ">"
NAME: /[a-z_]+/
VALUE: /[^;<>]+/
TEXT: /[^<]+/
"""


def _corpus_text(target_bytes: int) -> tuple[str, list[str]]:
    corpus = load_corpus(bundled_corpus_path())
    texts = [t for e in corpus.exhibits for t in (e.scenario, e.baseline) if t]
    out: list[str] = []
    size = 0
    while size < target_bytes:
        for t in texts:
            out.append(t)
            size += len(t.encode("utf-8"))
    return "\n".join(out), texts


def _paper_listing() -> str:
    src = _PAPER.read_text(encoding="utf-8")
    return src.split("\\begin{lstlisting}")[1].split("\\end{lstlisting}")[0]


def _best(fn: Callable[[], object], repeat: int) -> float:
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def _latency(fn: Callable[[], object], n: int) -> float:
    samples = []
    for _ in range(n):
        t0 = time.perf_counter()
        fn()
        samples.append(time.perf_counter() - t0)
    return statistics.median(samples)


def memory(mb: float = 1.0) -> dict[str, float]:
    """Peak extra memory of parse + validate of one ``mb`` MB scenario (warm tag cache,
    as in production), in bytes, with the input's UTF-8 and in-memory ``str`` sizes."""
    profile = load_profile("mentor1")
    tour = load_corpus(bundled_corpus_path()).tour
    big, _ = _corpus_text(int(mb * 1_000_000))
    parse(big, profile, tour)  # the tag cache warm, the grammar loaded
    gc.collect()
    tracemalloc.start()
    try:
        parse(big, profile, tour)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    return {"peak": peak, "utf8": len(big.encode("utf-8")), "str": sys.getsizeof(big)}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--mb", type=float, default=1.0, help="corpus size in MB (default 1)")
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()

    profile = load_profile("mentor1")
    tour = load_corpus(bundled_corpus_path()).tour
    big, texts = _corpus_text(int(args.mb * 1_000_000))
    mb = len(big.encode("utf-8")) / 1e6
    docs = big.split("\n")
    one = min(texts, key=lambda t: abs(len(t.encode("utf-8")) - 1200))
    paper = _paper_listing()

    def cold(fn: Callable[[], object]) -> Callable[[], object]:
        def run() -> object:
            validate_module._VALIDATORS.clear()
            return fn()

        return run

    def parse_docs(p: object = None, t: object = None) -> Callable[[], object]:
        return lambda: [parse(d, p, t) for d in docs]  # type: ignore[arg-type]

    bare = Lark(_BARE_GRAMMAR, parser="lalr")
    scan = re.compile(r"<[^<>\n]*>")

    rows: list[tuple[str, float]] = []  # (name, MB/s)
    ref_lark = mb / _best(lambda: [bare.parse(d) for d in docs], args.repeat)
    ref_regex = mb / _best(lambda: [scan.findall(d) for d in docs], args.repeat)
    rows.append(("reference: bare lark LALR parse", ref_lark))
    rows.append(("reference: regex scan", ref_regex))
    parse_docs()()  # warm caches
    parse_docs(profile, tour)()
    rows.append(("parse (syntax only, warm cache)", mb / _best(parse_docs(), args.repeat)))
    rows.append(
        ("parse + validate (warm cache)", mb / _best(parse_docs(profile, tour), args.repeat))
    )
    rows.append(("parse (syntax only, cold cache)", mb / _best(cold(parse_docs()), args.repeat)))

    def no_cache() -> object:
        validate_module._VALIDATORS.clear()
        validate_module.validator_for(profile, tour).caching = False
        try:
            return [parse(d, profile, tour) for d in docs]
        finally:
            validate_module._VALIDATORS.clear()

    rows.append(("parse + validate (no cache at all)", mb / _best(no_cache, 1)))

    print(f"corpus: {mb:.2f} MB, {len(docs)} scenarios, repeated from {len(texts)} files\n")
    print(f"{'throughput':<40} {'MB/s':>9} {'x lark':>8} {'x regex':>8}")
    for name, rate in rows:
        print(f"{name:<40} {rate:9.2f} {rate / ref_lark:8.2f} {rate / ref_regex:8.4f}")

    parse(one, profile, tour)
    parse(paper, profile, tour)
    lat = [
        (
            f"1.2 KB scenario ({len(one.encode('utf-8'))} B), warm",
            _latency(lambda: parse(one, profile, tour), 300),
        ),
        (
            f"paper listing ({len(paper.encode('utf-8'))} B), warm",
            _latency(lambda: parse(paper, profile, tour), 300),
        ),
        (
            "paper listing, cold (new validator)",
            _latency(cold(lambda: parse(paper, profile, tour)), 100),
        ),
        (
            "paper listing, bare lark LALR (reference)",
            _latency(lambda: bare.parse(paper.replace("\\_", "_")), 100),
        ),
    ]
    print(f"\n{'latency (median)':<46} {'ms':>8}")
    for name, sec in lat:
        print(f"{name:<46} {sec * 1000:8.3f}")

    tag_texts = scan.findall(big)[:2000]
    lalr = parser_module.grammar()
    earley = Lark.open_from_package("mentorguide.language", "scenario.lark", parser="earley")
    t_lalr = _best(lambda: [lalr.parse(t) for t in tag_texts], 2)
    t_earley = _best(lambda: [earley.parse(t) for t in tag_texts], 1)
    print(f"\n{'tag grammar, per tag (' + str(len(tag_texts)) + ' tags)':<46} {'us':>8}")
    print(f"{'LALR':<46} {t_lalr / len(tag_texts) * 1e6:8.1f}")
    print(f"{'Earley':<46} {t_earley / len(tag_texts) * 1e6:8.1f}")
    print(f"{'Earley / LALR':<46} {t_earley / t_lalr:8.1f}")

    targets = {
        "parse (syntax only, warm cache)": 5.0,
        "parse + validate (warm cache)": 3.0,
    }
    print("\ntargets:")
    for name, rate in rows:
        if name in targets:
            ok = "ok" if rate >= targets[name] else "SHORT"
            print(f"  {name}: {rate:.2f} MB/s (target >= {targets[name]}) {ok}")
    paper_ms = lat[1][1] * 1000
    print(
        f"  paper listing: {paper_ms:.3f} ms (target <= 0.3) {'ok' if paper_ms <= 0.3 else 'SHORT'}"
    )
    mem = memory(args.mb)
    print(f"\nmemory: parse + validate of one {mem['utf8'] / 1e6:.2f} MB scenario (tracemalloc)")
    print(f"{'peak extra':<24} {'MB':>7} {'ratio':>7} {'target':>7}  verdict")
    for label, size in (("× UTF-8 input", mem["utf8"]), ("× input str in memory", mem["str"])):
        ratio = mem["peak"] / size
        print(
            f"{label:<24} {mem['peak'] / 1e6:7.2f} {ratio:6.2f}× {'≤ 3×':>7}  "
            f"{'meets' if ratio <= 3.0 else 'MISSES'}"
        )


if __name__ == "__main__":
    main()
