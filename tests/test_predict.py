"""Simulate before playing (SPEC §8): predictions are exactly what ``play --fast`` records."""

from __future__ import annotations

import json
import tempfile
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from mentorguide.cli import main
from mentorguide.language import parse
from mentorguide.predict import predictions_from_trace, simulate
from mentorguide.profile import Profile, load_profile
from mentorguide.tour import Corpus, Tour, bundled_corpus_path, load_tour
from mentorguide.trace import read_trace
from scenario_gen import scenario_texts

MENTOR1 = load_profile("mentor1")
TOUR = load_tour(bundled_corpus_path() / "tour.toml")
SYSTEMS = ("multiagent", "baseline")


def _played(path: Path, tour: Path, system: str, seed: int, *extra: str) -> list[dict]:  # type: ignore[type-arg]
    """The trace ``mentorguide play --fast`` writes for ``path``."""
    out = path.with_suffix(f".{system}.{seed}.jsonl")
    argv = ["play", str(path), "--fast", "--quiet", "--repair", "--trace", str(out)]
    argv += ["--tour", str(tour), "--system", system, "--seed", str(seed), *extra]
    assert main(argv) == 0
    return read_trace(out)


def _same(
    path: Path,
    tour_path: Path,
    tour: Tour,
    system: str,
    seed: int,
    *,
    same_instant: str | None = None,
    lead: float = 0.0,
) -> None:
    text = path.read_text(encoding="utf-8")
    extra = ["--lead", str(lead)]
    if same_instant is not None:
        extra += ["--same-instant", same_instant]
    played = _played(path, tour_path, system, seed, *extra)
    sim = simulate(
        text, profile=MENTOR1, tour=tour, system=system, seed=seed, same_instant=same_instant,
        lead=lead,
    )  # fmt: skip
    scenario = parse(text, MENTOR1, tour)
    assert predictions_from_trace(played, scenario) == list(sim.predictions)
    body = [e for e in played if e.get("event") != "header"]
    assert body == [e for e in sim.events if e.get("event") != "header"]  # the same run


@pytest.mark.parametrize("system", SYSTEMS)
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_every_corpus_scenario_is_predicted_exactly(
    corpus: Corpus, tmp_path: Path, system: str, seed: int
) -> None:
    tour_path = corpus.folder / "tour.toml"
    for exhibit in corpus.exhibits:
        for name, text in (("scenario", exhibit.scenario), ("baseline", exhibit.baseline)):
            assert text is not None
            path = tmp_path / f"{exhibit.id}-{name}.txt"
            path.write_text(text, encoding="utf-8")
            _same(path, tour_path, corpus.tour, system, seed)


# 100 random scenarios, each on both systems (200 play-vs-simulate comparisons; 300 took
# ~16 s a Python in CI): the prediction reads the run that play records (the bodies are
# compared whole), every corpus scenario and baseline is checked above on 3 seeds, and the
# same generator drives 180 more runs through the player in tests/player/test_same_instant.
@settings(max_examples=100, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(text=scenario_texts(MENTOR1, TOUR, max_words=30), seed=st.integers(0, 2))
def test_hypothesis_scenarios_are_predicted_exactly_on_both_systems(text: str, seed: int) -> None:
    tour_path = bundled_corpus_path() / "tour.toml"
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "s.txt"
        path.write_text(text, encoding="utf-8")
        for system in SYSTEMS:
            _same(path, tour_path, TOUR, system, seed)


def test_one_by_one_is_predicted_exactly_too(tmp_path: Path) -> None:
    path = tmp_path / "s.txt"
    path.write_text("<pose:right_arm;raised> <anim:right_arm;wave;1> Hello there.", "utf-8")
    tour_path = bundled_corpus_path() / "tour.toml"
    _same(path, tour_path, TOUR, "multiagent", 0, same_instant="sequential")


@pytest.mark.parametrize("system", SYSTEMS)
def test_a_lead_is_predicted_exactly_too(corpus: Corpus, tmp_path: Path, system: str) -> None:
    exhibit = corpus.get("mentor1_robot")
    path = tmp_path / "s.txt"
    text = exhibit.scenario if system == "multiagent" else exhibit.baseline
    assert text is not None
    path.write_text(text, encoding="utf-8")
    _same(path, corpus.folder / "tour.toml", corpus.tour, system, 1, lead=0.8)


def test_an_ignored_gesture_names_its_cause_word_and_times(profile: Profile) -> None:
    text = "<anim:right_arm;show_space;1> Welcome to the lab. <anim:right_arm;wave;1> Hello!"
    sim = simulate(text, profile=profile, tour=TOUR)
    [p] = sim.predictions
    assert (p.outcome, p.rule, p.canonical, p.word) == (
        "ignored", "equal_priority_holds", "<anim:right_arm;wave;1>", "Hello",
    )  # fmt: skip
    assert p.by == "anim:right_arm;show_space;1" and p.busy_agent == "right_arm"
    assert p.until is not None and p.t < p.until
    assert (p.line, p.col) == (1, text.index("<anim:right_arm;wave") + 1)
    assert p.message().startswith("`<anim:right_arm;wave;1>` before 'Hello' (at ")
    assert "would be ignored: right_arm is busy with anim:right_arm;show_space;1 until" in (
        p.message()
    )
    assert sim.summary() == "1 ignored, 0 delayed, 0 interrupted of 2 tags"


def test_delayed_and_interrupted_tags(profile: Profile) -> None:
    # the pose is 80 % done when the anim comes: the anim waits (delay); on the baseline
    # the anim interrupts the pose
    text = "<pose:right_arm;raised> One two three four <anim:right_arm;wave;1> five six."
    multi = simulate(text, profile=profile, tour=TOUR)
    base = simulate(text, profile=profile, tour=TOUR, system="baseline")
    kinds = {p.outcome for p in multi.predictions} | {p.outcome for p in base.predictions}
    assert kinds <= {"delayed", "interrupted", "ignored"}
    for p in base.predictions:
        if p.outcome == "interrupted":
            assert p.progress is not None and 0.0 <= p.progress <= 1.0
            assert p.at_word is not None and p.rule == "interrupt_all"


def test_simulate_works_inside_a_running_loop(profile: Profile) -> None:
    import asyncio

    async def inside() -> int:
        return len(simulate("<facial:joy> Hi <facial:sad> there", profile=profile).events)

    assert asyncio.run(inside()) > 0


# ---------------------------------------------------------------------- the command


def _scenario(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "scenario.txt"
    path.write_text(text, encoding="utf-8")
    return path


CONFLICT = "<anim:right_arm;show_space;1> Welcome to the lab. <anim:right_arm;wave;1> Hello!"


def test_lint_simulate_reports_compiler_style_and_a_total(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = _scenario(tmp_path, CONFLICT)
    assert main(["lint", str(path), "--simulate"]) == 0
    lines = capsys.readouterr().out.splitlines()
    col = CONFLICT.index("<anim:right_arm;wave") + 1
    assert lines[0].startswith(f"{path}:1:{col}: warning[ignored]: `<anim:right_arm;wave;1>`")
    assert lines[1].startswith("  | ") and lines[2].rstrip().endswith("^")
    assert lines[-1].startswith(f"{path}: simulated ") and lines[-1].endswith(
        "(multiagent, seed 0): 1 ignored, 0 delayed, 0 interrupted of 2 tags"
    )


def test_lint_simulate_strict_conflicts_sets_the_exit_code(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = _scenario(tmp_path, CONFLICT)
    assert main(["lint", str(path), "--simulate", "--strict-conflicts"]) == 1
    clean = _scenario(tmp_path, "<facial:joy> Hello <anim:head;nodding;1> there.")
    assert main(["lint", str(clean), "--simulate", "--strict-conflicts"]) == 0
    capsys.readouterr()


def test_lint_simulate_json_has_the_predictions(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = _scenario(tmp_path, CONFLICT)
    assert main(["lint", str(path), "--simulate", "--json", "--seed", "2"]) == 0
    obj = json.loads(capsys.readouterr().out)
    [p] = obj["predictions"]
    keys = {"offset", "line", "col", "canonical", "outcome", "rule", "by", "t", "delay_s"}
    assert keys | {"progress"} <= set(p)
    assert (p["outcome"], p["canonical"]) == ("ignored", "<anim:right_arm;wave;1>")
    assert obj["simulation"]["seed"] == 2 and obj["simulation"]["ignored"] == 1


def test_lint_without_simulate_is_unchanged(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = _scenario(tmp_path, CONFLICT)
    assert main(["lint", str(path), "--json"]) == 0
    assert "predictions" not in json.loads(capsys.readouterr().out)
