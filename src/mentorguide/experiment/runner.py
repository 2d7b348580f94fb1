"""The paper's experiment, from one call: every exhibit on both systems, several seeds.

For each exhibit of a corpus, its ``scenario.txt`` plays on the multi-agent system
(:class:`~mentorguide.control.Dispatcher`) and its ``baseline.txt`` on the
:class:`~mentorguide.experiment.baseline.BaselineController`, with the corpus' tour,
through the same :class:`~mentorguide.player.player.Player`, timing-model speech and
simulated robot, in virtual time (the whole corpus takes a fraction of a second). A
scenario with mistakes is played repaired, as the parser leaves it (dropped tags are
dropped), and its diagnostics are counted. The player records the speech pauses
(``speech_mark`` events with ``pause``, so that silent animation can be measured from the
trace) and the words (for the timeline's speech row) itself, exactly as in
``mentorguide play``; :func:`~mentorguide.experiment.metrics.compute_metrics` measures
the trace. ``seed`` drives
every random choice (listeners, background actions).
"""

from __future__ import annotations

import asyncio
import csv
import math
import statistics
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

from mentorguide.backends.sim import SimRobot
from mentorguide.clock import VirtualClock
from mentorguide.control import Dispatcher, check_trace
from mentorguide.errors import ScenarioError
from mentorguide.experiment.baseline import BaselineController
from mentorguide.experiment.metrics import Metrics, compute_metrics, idle_channels, metric_keys
from mentorguide.language import Scenario, parse
from mentorguide.player.player import Player
from mentorguide.player.speech import SpeechPlan, TimingModel
from mentorguide.profile import Profile
from mentorguide.protocols import Clock, Controller, Utterance
from mentorguide.tour import Corpus, CorpusExhibit, Tour
from mentorguide.trace import Trace, TraceEvent, make_header

__all__ = [
    "SYSTEMS",
    "ExperimentResult",
    "RunResult",
    "System",
    "relative_change",
    "run_experiment",
    "run_scenario",
]

System = Literal["baseline", "multiagent"]
SYSTEMS: tuple[System, ...] = ("baseline", "multiagent")
"""The two systems, in the order Table 3 lists them (old, new)."""

_RUN_TIMEOUT = 3600.0
"""Virtual seconds one run may take before it is reported as wedged."""

_BASELINE_EXEMPT = ("I2", "I3", "I5")
"""Invariants about priorities and delays: the baseline has neither, by design."""


@dataclass(frozen=True, slots=True)
class RunResult:
    """One scenario run: which, its metrics, its diagnostics, its invariant check."""

    exhibit: str
    system: System
    seed: int
    metrics: Metrics
    diagnostics: int
    dropped: int
    problems: tuple[str, ...]
    events: tuple[TraceEvent, ...] = field(repr=False)
    text: str = field(default="", repr=False)
    trace_path: Path | None = None
    wall_s: float = 0.0

    def to_json(self) -> dict[str, Any]:
        return {
            "exhibit": self.exhibit,
            "system": self.system,
            "seed": self.seed,
            "diagnostics": self.diagnostics,
            "dropped": self.dropped,
            "problems": list(self.problems),
            "trace": str(self.trace_path) if self.trace_path is not None else None,
            "metrics": self.metrics.to_json(),
        }


def relative_change(old: float, new: float) -> float | None:
    """The paper's (new − old) / old × 100; ``None`` when ``old`` is 0."""
    if old == 0:
        return None if new != 0 else 0.0
    return (new - old) / abs(old) * 100.0


@dataclass(frozen=True, slots=True)
class ExperimentResult:
    """Every run of an experiment and the Table 3 aggregates over them.

    A system's value of a metric is the mean over all its runs (exhibits × seeds); the
    spread is the standard deviation, over seeds, of the per-seed mean over exhibits.
    """

    runs: tuple[RunResult, ...]
    keys: tuple[str, ...]
    exhibits: tuple[str, ...]
    seeds: tuple[int, ...]
    wall_s: float = 0.0
    sources: Mapping[str, Mapping[str, Mapping[str, Any]]] = field(default_factory=dict)
    """Where each scenario came from: exhibit → system → ``ScenarioSource.to_json()``."""
    same_instant: str = "together"

    def of(self, system: System, exhibit: str | None = None) -> list[RunResult]:
        return [
            r for r in self.runs if r.system == system and (exhibit is None or r.exhibit == exhibit)
        ]

    def mean(self, system: System, exhibit: str | None = None) -> dict[str, float]:
        runs = self.of(system, exhibit)
        return {k: _mean([r.metrics.as_dict()[k] for r in runs]) for k in self.keys}

    def spread(self, system: System) -> dict[str, float]:
        """Standard deviation over seeds of the per-seed mean over exhibits."""
        out: dict[str, float] = {}
        for k in self.keys:
            per_seed = [
                _mean([r.metrics.as_dict()[k] for r in self.of(system) if r.seed == s])
                for s in self.seeds
            ]
            out[k] = statistics.pstdev(per_seed) if len(per_seed) > 1 else 0.0
        return out

    def relative_change(self) -> dict[str, float | None]:
        old, new = self.mean("baseline"), self.mean("multiagent")
        return {k: relative_change(old[k], new[k]) for k in self.keys}

    def problems(self) -> list[str]:
        """Invariant violations of every run, prefixed with the run."""
        return [f"{r.exhibit}/{r.system}/seed {r.seed}: {p}" for r in self.runs for p in r.problems]

    def to_json(self) -> dict[str, Any]:
        """The ``--json`` payload: systems' means, relative change, spread, every run."""
        return {
            "systems": {s: _rounded(self.mean(s)) for s in SYSTEMS},
            "relative_change": {
                k: (None if v is None else round(v, 3)) for k, v in self.relative_change().items()
            },
            "spread": {s: _rounded(self.spread(s)) for s in SYSTEMS},
            "exhibits": list(self.exhibits),
            "seeds": list(self.seeds),
            "same_instant": self.same_instant,
            "sources": {e: dict(v) for e, v in self.sources.items()},
            "runs": [r.to_json() for r in self.runs],
        }


def _mean(values: Sequence[float]) -> float:
    return sum(values) / len(values) if values else math.nan


def _rounded(d: Mapping[str, float]) -> dict[str, float]:
    return {k: round(v, 4) for k, v in d.items()}


# --------------------------------------------------------------------------- one run


def _controller(
    system: System,
    profile: Profile,
    robot: SimRobot,
    clock: Clock,
    trace: Trace,
    tour: Tour,
    seed: int,
) -> Controller:
    if system == "baseline":
        return BaselineController(profile, robot, clock=clock, trace=trace, tour=tour, seed=seed)
    if system == "multiagent":
        return Dispatcher(profile, robot, clock=clock, trace=trace, tour=tour, seed=seed)
    raise ScenarioError(f"experiment: unknown system {system!r}; use one of {list(SYSTEMS)}")


class _PlansOfOneExperiment(TimingModel):
    """The timing model (words left out, as in :func:`run_scenario`) of one
    :func:`run_experiment` call. A plan is a pure function of the utterance, and every
    seed speaks the same utterances, so each one is planned once per call, not once per
    seed (nothing is kept across calls)."""

    def __init__(self, clock: Clock) -> None:
        super().__init__(clock, words=False)
        self._plans: dict[Utterance, SpeechPlan] = {}

    def plan(self, utterance: Utterance) -> SpeechPlan:
        plan = self._plans.get(utterance)
        if plan is None:
            plan = self._plans[utterance] = self._compute(utterance)
        return plan


async def run_scenario(
    scenario: Scenario,
    system: System,
    profile: Profile,
    tour: Tour,
    *,
    clock: Clock,
    language: str = "en",
    seed: int = 0,
    words: bool = True,
    speech: TimingModel | None = None,
) -> list[TraceEvent]:
    """Play one parsed scenario on one system (SimRobot, timing model); its trace events.

    The player records the speech pauses (and, with ``words``, every word) of the
    timing plan in the trace as ``speech_mark`` events. ``speech``: the timing model to
    speak through (a fresh one, words left out, when not given; :func:`run_experiment`
    gives every run of a call one that plans each utterance once).

    The first record is the trace header (:func:`mentorguide.trace.make_header`).

    Must run on a loop whose clock is ``clock`` (a :class:`VirtualClock` for experiments).
    """
    trace = Trace(
        clock.now,
        header=make_header(
            profile=profile.name,
            system=system,
            seed=seed,
            clock="virtual" if getattr(clock, "is_virtual", True) else "real",
            tour=tour.name,
            backend="sim",
        ),
    )
    robot = SimRobot(profile)
    controller = _controller(system, profile, robot, clock, trace, tour, seed)
    if speech is None:
        speech = TimingModel(clock, words=False)  # the player records words from the plan
    player = Player(controller, speech, clock=clock, trace=trace, words=words)
    try:
        async with asyncio.timeout(_RUN_TIMEOUT):
            await player.play(scenario, language=language)
    except TimeoutError:
        trace.emit("done", reason=f"experiment: run did not finish within {_RUN_TIMEOUT:.0f} s")
    return list(trace.events)


def _text_of(item: CorpusExhibit, system: System) -> str:
    text = item.baseline if system == "baseline" else item.scenario
    if text is None:
        name = "baseline.txt" if system == "baseline" else "scenario.txt"
        raise ScenarioError(
            f"corpus {item.folder}: no {name}; every exhibit folder needs scenario.txt and baseline.txt"
        )
    return text


ProgressFn = Callable[[int, int, RunResult], None]


def run_experiment(
    corpus: Corpus,
    profile: Profile,
    *,
    seeds: int | Sequence[int] = 5,
    out: str | Path | None = None,
    progress: ProgressFn | None = None,
    check: bool = True,
    scenarios: Mapping[tuple[str, str], str] | None = None,
    sources: Mapping[str, Mapping[str, Mapping[str, Any]]] | None = None,
) -> ExperimentResult:
    """Play every exhibit on both systems for each seed, in virtual time.

    ``seeds`` is a count (seeds 0..N-1) or explicit seeds. With ``out``, each run's
    trace is written to ``out/traces/<exhibit>.<system>.s<seed>.jsonl``. ``progress``
    is called after each run with (done, total, run). ``check`` holds every trace
    against the SPEC invariants (the baseline is exempt from I2, I3, I5: it has no
    priorities and no delays, by design). ``scenarios`` maps (exhibit, system) to the text
    to play instead of the corpus files (generated ones, :mod:`.sources`); ``sources``
    says where each came from, for the report. The profile's ``[control] same_instant``
    applies to the multi-agent runs (``profile.with_control(same_instant=...)``).
    """
    seed_list = tuple(range(seeds)) if isinstance(seeds, int) else tuple(seeds)
    if not seed_list:
        raise ScenarioError("experiment: need at least one seed (got --seeds 0)")
    parsed: dict[tuple[str, System], Scenario] = {}
    for item in corpus.exhibits:
        for system in SYSTEMS:
            text = scenarios.get((item.id, system)) if scenarios is not None else None
            parsed[(item.id, system)] = parse(
                text if text is not None else _text_of(item, system), profile, corpus.tour
            )
    out_dir = Path(out) if out is not None else None
    total = len(corpus.exhibits) * len(SYSTEMS) * len(seed_list)
    runs: list[RunResult] = []
    clock = VirtualClock()
    speech = _PlansOfOneExperiment(clock)  # every run of this call speaks through it
    channels = idle_channels(profile)  # the profile's, worked out once for every run
    started = time.perf_counter()

    async def main() -> None:
        for seed in seed_list:
            for item in corpus.exhibits:
                for system in SYSTEMS:
                    t_wall = time.perf_counter()
                    scenario = parsed[(item.id, system)]
                    language = item.exhibit.language
                    events = await run_scenario(
                        scenario,
                        system,
                        profile,
                        corpus.tour,
                        clock=clock,
                        language=language,
                        seed=seed,
                        speech=speech,
                    )
                    problems: tuple[str, ...] = ()
                    if check:
                        found = check_trace(events, profile)
                        if system == "baseline":
                            found = [p for p in found if not p.startswith(_BASELINE_EXEMPT)]
                        problems = tuple(found)
                    path = None
                    if out_dir is not None:
                        path = _write_jsonl(
                            events, out_dir / "traces" / f"{item.id}.{system}.s{seed}.jsonl"
                        )
                    run = RunResult(
                        exhibit=item.id,
                        system=system,
                        seed=seed,
                        metrics=compute_metrics(events, profile, channels=channels),
                        diagnostics=len(scenario.diagnostics),
                        dropped=sum(1 for d in scenario.diagnostics if d.severity == "error"),
                        problems=problems,
                        events=tuple(events),
                        text=scenario.text,
                        trace_path=path,
                        wall_s=time.perf_counter() - t_wall,
                    )
                    runs.append(run)
                    if progress is not None:
                        progress(len(runs), total, run)

    clock.run(main())
    result = ExperimentResult(
        runs=tuple(runs),
        keys=metric_keys(profile),
        exhibits=tuple(e.id for e in corpus.exhibits),
        seeds=seed_list,
        wall_s=time.perf_counter() - started,
        sources=dict(sources or {}),
        same_instant=profile.control.same_instant,
    )
    if out_dir is not None:
        write_csvs(result, out_dir)
    return result


def _write_jsonl(events: Sequence[TraceEvent], path: Path) -> Path:
    from mentorguide.trace import write_trace

    return write_trace(events, path)


def write_csvs(result: ExperimentResult, out: Path) -> tuple[Path, Path]:
    """``runs.csv`` (one row per run) and ``scenarios.csv`` (per exhibit × system, mean
    over seeds) in ``out``."""
    out.mkdir(parents=True, exist_ok=True)
    runs_path = out / "runs.csv"
    with runs_path.open("w", newline="", encoding="utf-8") as fh:
        w = csv.writer(fh)
        w.writerow(["exhibit", "system", "seed", "diagnostics", "dropped", *result.keys])
        for r in result.runs:
            d = r.metrics.as_dict()
            w.writerow(
                [
                    r.exhibit,
                    r.system,
                    r.seed,
                    r.diagnostics,
                    r.dropped,
                    *(_cell(d[k]) for k in result.keys),
                ]
            )
    scen_path = out / "scenarios.csv"
    with scen_path.open("w", newline="", encoding="utf-8") as fh:
        w = csv.writer(fh)
        w.writerow(["exhibit", "system", "runs", "diagnostics", *result.keys])
        for exhibit in result.exhibits:
            for system in SYSTEMS:
                runs = result.of(system, exhibit)
                if not runs:
                    continue
                m = result.mean(system, exhibit)
                w.writerow(
                    [
                        exhibit,
                        system,
                        len(runs),
                        runs[0].diagnostics,
                        *(_cell(m[k]) for k in result.keys),
                    ]
                )
    return runs_path, scen_path


def _cell(v: float) -> str:
    return f"{v:.4f}".rstrip("0").rstrip(".") if not float(v).is_integer() else str(int(v))
