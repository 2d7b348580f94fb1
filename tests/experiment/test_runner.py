"""The experiment on the shared corpus: both systems, the paper's directions, outputs."""

from __future__ import annotations

import csv
import json
import re
from pathlib import Path

import pytest

from mentorguide.cli import main
from mentorguide.clock import VirtualClock
from mentorguide.experiment.metrics import compute_metrics
from mentorguide.experiment.report import format_table, render_report, write_report
from mentorguide.experiment.runner import (
    SYSTEMS,
    ExperimentResult,
    relative_change,
    run_experiment,
    run_scenario,
)
from mentorguide.language import parse
from mentorguide.player.speech import TimingModel
from mentorguide.profile import Profile
from mentorguide.tour import Corpus
from mentorguide.trace import read_trace

from .test_metrics import ISSUE_KEYS
from .test_timeline_html import _CHROMIUM, _chromium

SEEDS = 2


@pytest.fixture(scope="module")
def outdir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return tmp_path_factory.mktemp("experiment")


@pytest.fixture(scope="module")
def result(corpus: Corpus, profile: Profile, outdir: Path) -> ExperimentResult:
    return run_experiment(corpus, profile, seeds=SEEDS, out=outdir)


def test_every_exhibit_runs_on_both_systems_to_done(
    result: ExperimentResult, corpus: Corpus
) -> None:
    assert len(result.runs) == len(corpus.exhibits) * 2 * SEEDS
    for run in result.runs:
        assert run.events[-1]["event"] == "done", (run.exhibit, run.system)
        assert "reason" not in run.events[-1]
        assert run.metrics.duration_s > 10
    assert result.problems() == []


def test_multiagent_beats_baseline_in_the_papers_directions(result: ExperimentResult) -> None:
    old, new = result.mean("baseline"), result.mean("multiagent")
    assert new["interrupted"] < old["interrupted"]
    assert new["total_actions"] > old["total_actions"]
    assert new["idle_right_arm_pct"] < old["idle_right_arm_pct"]
    assert new["idle_left_arm_pct"] < old["idle_left_arm_pct"]
    assert new["silent_animation_s"] > old["silent_animation_s"]


def test_baseline_never_delays_and_plays_every_tag(result: ExperimentResult) -> None:
    for run in result.of("baseline"):
        assert run.metrics.delayed == 0 and run.metrics.ignored == 0
        assert {e.get("source") for e in run.events if e["event"] == "start"} <= {
            "scenario",
            "stop",
        }


def test_the_scenario_with_mistakes_plays_repaired(
    result: ExperimentResult, corpus: Corpus
) -> None:
    run = next(r for r in result.of("multiagent") if r.exhibit == "quadruped_robot")
    item = corpus.get("quadruped_robot")
    assert item.expected is not None
    drops = sum(1 for m in item.expected.mistakes if m.kind == "drop")
    assert run.dropped == drops and run.diagnostics >= len(item.expected.mistakes)
    requested = [e["action"] for e in run.events if e["event"] == "request" and "offset" in e]
    assert "anim:head;nodding;2" in requested
    assert not any("excited" in a for a in requested)


def test_traces_and_csvs_are_written_and_reread_to_the_same_metrics(
    result: ExperimentResult, profile: Profile, outdir: Path
) -> None:
    for run in result.runs[:4]:
        assert run.trace_path is not None and run.trace_path.parent == outdir / "traces"
        assert compute_metrics(read_trace(run.trace_path), profile) == run.metrics
    with (outdir / "scenarios.csv").open(encoding="utf-8") as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == len(result.exhibits) * 2
    row = next(r for r in rows if r["exhibit"] == result.exhibits[0] and r["system"] == "baseline")
    assert float(row["total_actions"]) == pytest.approx(
        result.mean("baseline", result.exhibits[0])["total_actions"], abs=1e-3
    )
    with (outdir / "runs.csv").open(encoding="utf-8") as fh:
        assert len(list(csv.DictReader(fh))) == len(result.runs)


def test_json_payload_shape(result: ExperimentResult) -> None:
    payload = json.loads(json.dumps(result.to_json()))
    assert set(payload["systems"]) == set(SYSTEMS)
    keys = set(payload["systems"]["baseline"])
    for k in ISSUE_KEYS:
        assert k in keys and k in payload["relative_change"]
    old = payload["systems"]["baseline"]["total_actions"]
    new = payload["systems"]["multiagent"]["total_actions"]
    assert payload["relative_change"]["total_actions"] == pytest.approx(
        (new - old) / old * 100, abs=0.01
    )
    assert len(payload["runs"]) == len(result.runs)


def test_relative_change() -> None:
    assert relative_change(0.92, 0.23) == pytest.approx(-75.0)
    assert relative_change(16.77, 25.31) == pytest.approx(50.9, abs=0.05)
    assert relative_change(0.0, 1.0) is None
    assert relative_change(0.0, 0.0) == 0.0


def test_table_and_report(result: ExperimentResult, profile: Profile, outdir: Path) -> None:
    table = format_table(result)
    assert "Interrupted actions, pcs ↓" in table and "Change, %" in table
    assert len(table.splitlines()) == len(result.keys) + 3
    page = render_report(result, profile)
    assert page.count('<svg xmlns="http://www.w3.org/2000/svg" class="timeline"') == 2 * len(
        result.exhibits
    )
    assert 'class="chart"' in page and "http://" not in page.replace(
        'xmlns="http://www.w3.org/2000/svg"', ""
    )
    path = write_report(result, profile, outdir)
    assert path.is_file() and (outdir / "table.txt").read_text(encoding="utf-8").startswith(
        "Metric"
    )


def test_same_seed_same_trace(corpus: Corpus, profile: Profile) -> None:
    item = corpus.get("soft_gripper")
    assert item.scenario is not None
    scenario = parse(item.scenario, profile, corpus.tour)
    clock = VirtualClock()

    async def twice() -> tuple[list[dict[str, object]], list[dict[str, object]]]:
        a = await run_scenario(scenario, "multiagent", profile, corpus.tour, clock=clock, seed=3)
        b = await run_scenario(scenario, "multiagent", profile, corpus.tour, clock=clock, seed=3)
        return a, b

    a, b = clock.run(twice())
    assert a == b


def test_the_players_trace_has_the_plans_pauses(
    result: ExperimentResult, corpus: Corpus, profile: Profile
) -> None:
    item = corpus.get("mentor1_robot")
    assert item.scenario is not None
    scenario = parse(item.scenario, profile, corpus.tour)
    plan = TimingModel(VirtualClock()).plan(scenario.utterance(item.exhibit.language))
    assert plan.pauses
    assert any(length == pytest.approx(0.8 + 0.4) for _, length in plan.pauses)  # ". <pause:0.8>"
    run = next(r for r in result.of("multiagent") if r.exhibit == "mentor1_robot")
    t0 = next(float(e["t"]) for e in run.events if e["event"] == "speech_start")
    recorded = [
        (round(float(e["t"]) - t0, 6), e["pause"])
        for e in run.events
        if e["event"] == "speech_mark" and "pause" in e
    ]
    assert [x for p in recorded for x in p] == pytest.approx([x for p in plan.pauses for x in p])
    words = [e for e in run.events if e["event"] == "speech_mark" and e.get("mark") == "word"]
    assert len(words) == len(plan.words)


@pytest.mark.parametrize("system", SYSTEMS)
@pytest.mark.parametrize("exhibit", ["mentor1_robot", "quadruped_robot"])
def test_play_cli_trace_gives_the_experiments_metrics(
    result: ExperimentResult,
    corpus: Corpus,
    profile: Profile,
    tmp_path: Path,
    system: str,
    exhibit: str,
    capsys: pytest.CaptureFixture[str],
) -> None:
    """`mentorguide play X --fast --seed S --trace t` then the metrics of t alone are the
    experiment runner's for the same scenario, system and seed."""
    seed = SEEDS - 1
    item = corpus.get(exhibit)
    source = item.folder / ("baseline.txt" if system == "baseline" else "scenario.txt")
    out = tmp_path / "t.jsonl"
    args = ["play", str(source), "--fast", "--seed", str(seed), "--system", system]
    args += ["--tour", str(item.folder.parent / "tour.toml"), "--trace", str(out)]
    args += ["--language", item.exhibit.language, "--repair"]
    assert main(args) == 0, capsys.readouterr().err
    run = next(r for r in result.of(system, exhibit) if r.seed == seed)  # type: ignore[arg-type]
    events = read_trace(out)
    assert any("pause" in e for e in events if e["event"] == "speech_mark")
    assert compute_metrics(events, profile) == run.metrics


@pytest.mark.browser
@pytest.mark.skipif(
    _CHROMIUM is None, reason="chromium is not installed (apt-get install chromium)"
)
def test_report_renders_in_a_browser(
    result: ExperimentResult, profile: Profile, tmp_path: Path
) -> None:
    page = render_report(result, profile)
    probe = """<script>
const rows = {};
for (const r of document.querySelectorAll('svg.chart rect[data-metric]')) {
  (rows[r.dataset.metric] ||= {})[r.dataset.system] = [+r.dataset.value, r.getBoundingClientRect().width];
}
const out = document.createElement('pre'); out.id = 'measured';
out.textContent = JSON.stringify({rows, timelines: document.querySelectorAll('svg.timeline').length});
document.body.appendChild(out);
</script>"""
    path = tmp_path / "report.html"
    path.write_text(page.replace("</body>", probe + "</body>"), encoding="utf-8")
    proc = _chromium(tmp_path, "--window-size=1300,900", "--dump-dom", path.as_uri())
    match = re.search(r'<pre id="measured">(.*?)</pre>', proc.stdout, re.S)
    assert match, proc.stderr[-2000:]
    data = json.loads(match.group(1).replace("&quot;", '"'))
    assert data["timelines"] == 2 * len(result.exhibits)
    total = data["rows"]["total_actions"]
    (vb, wb), (vm, wm) = total["baseline"], total["multiagent"]
    assert wb > 0 and wm / wb == pytest.approx(vm / vb, rel=0.02)  # bar lengths follow the values


def test_runs_record_every_word_for_the_speech_row(result: ExperimentResult) -> None:
    from mentorguide.player.speech import split_words

    run = result.of("multiagent")[0]
    words = [e for e in run.events if e["event"] == "speech_mark" and e.get("mark") == "word"]
    assert len(words) == len(split_words(run.text))
    first = split_words(run.text)[0]
    assert (words[0]["offset"], words[0]["length"]) == (first.start, first.end - first.start)
    assert run.events[0]["event"] == "header"
    times = [float(e["t"]) for e in run.events[1:]]
    assert times == sorted(times)
