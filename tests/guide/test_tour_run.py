"""Whole tours in virtual time on the bundled corpus: the tree, navigation, safety,
operator commands at awkward moments and every fault (SPEC §10, §11)."""

from __future__ import annotations

import math
from typing import Any

import pytest

from mentorguide.backends.sim import NavFault, SimRobot
from mentorguide.clock import LoopClock, VirtualClock
from mentorguide.control import check_trace
from mentorguide.guide import TourResult, TourRunner, parse_fault
from mentorguide.guide.report import split_tour_trace, tour_metrics
from mentorguide.language import parse
from mentorguide.operator import OperatorCommand, parse_script_entry
from mentorguide.player.speech import TimingModel
from mentorguide.profile import Profile, load_profile
from mentorguide.protocols import Utterance
from mentorguide.tour import Corpus, bundled_corpus_path, load_corpus
from mentorguide.trace import Trace, timed

CORPUS = load_corpus(bundled_corpus_path())
PROFILE = load_profile("mentor1")


def run_tour(
    *script: str,
    exhibits: list[str] | None = None,
    faults: list[str] = (),  # type: ignore[assignment]
    corpus: Corpus = CORPUS,
    profile: Profile = PROFILE,
    recover_timeout: float | None = None,
    commands: list[OperatorCommand] | None = None,
) -> tuple[TourResult, SimRobot]:
    tf = parse_fault(list(faults))
    tour = corpus.tour
    robot = SimRobot(
        profile,
        nav_faults=tf.nav_faults(tour),  # type: ignore[arg-type]
        base_speed=tour.base_speed,
        base_turn_rate=tour.base_turn_rate,
    )

    async def main() -> TourResult:
        clock = LoopClock()
        runner = TourRunner(
            corpus,
            profile,
            robot,
            clock=clock,
            trace=Trace(clock.now),
            speech=TimingModel(clock, words=False),
            words=True,
            exhibits=exhibits,
            script=[parse_script_entry(s) for s in script] + list(commands or ()),
            losses=tf.losses,
            recover_timeout=recover_timeout,
            header={"schema": 2, "tour": tour.name},
        )
        return await runner.run()

    return VirtualClock().run(main()), robot


def ev(result: TourResult, *kinds: str, **match: Any) -> list[dict[str, Any]]:
    return [
        e
        for e in result.trace.events
        if e["event"] in kinds and all(e.get(k) == v for k, v in match.items())
    ]


@pytest.fixture(scope="module")
def whole() -> tuple[TourResult, SimRobot]:
    return run_tour()


# --------------------------------------------------------------------------- a whole tour


def test_every_exhibit_is_presented_in_order_between_intro_and_outro(
    whole: tuple[TourResult, SimRobot],
) -> None:
    result, _ = whole
    assert result.reason == "completed" and result.ok
    assert [r.exhibit for r in result.records] == list(CORPUS.tour.exhibit_ids)
    assert all(r.outcome == "presented" for r in result.records)
    parts = [p.exhibit for p in split_tour_trace(result.trace.events)]
    assert parts == ["intro", *CORPUS.tour.exhibit_ids, "outro"]
    events = result.trace.events
    assert events[0]["event"] == "header" and events[1]["event"] == "tour_start"
    assert events[-1]["event"] == "tour_done" and events[-1]["reason"] == "completed"
    times = [e["t"] for e in events[1:]]  # the header has no t
    assert times == sorted(times), "t is non-decreasing over the whole tour"


def test_navigation_durations_are_distance_over_speed_plus_turns(
    whole: tuple[TourResult, SimRobot],
) -> None:
    result, _ = whole
    tour = CORPUS.tour
    starts = ev(result, "nav_start")
    dones = ev(result, "nav_done")
    assert len(starts) == len(dones) == len([e for e in tour.exhibits[1:] if e.stand])
    for s, d in zip(starts, dones, strict=True):
        (x0, y0, h0), (x1, y1, h1) = s["start"], s["goal"]
        course = math.degrees(math.atan2(y1 - y0, x1 - x0))
        turn1 = abs((course - h0 + 180) % 360 - 180)
        turn2 = abs((h1 - course + 180) % 360 - 180)
        expect = (
            math.hypot(x1 - x0, y1 - y0) / tour.base_speed + (turn1 + turn2) / tour.base_turn_rate
        )
        assert d["duration"] == pytest.approx(expect, abs=1e-3)
        assert d["pose"] == pytest.approx(s["goal"])
        # three values each rounded to 1 µs: their difference is off by up to 1.5 µs
        assert d["t"] - s["t"] == pytest.approx(d["duration"], abs=2e-6)
        progress = ev(result, "nav_progress", exhibit=s["exhibit"])
        assert [round(p["progress"] * 4) for p in progress] == [1, 2, 3]


def test_every_agent_is_safe_before_the_base_moves(whole: tuple[TourResult, SimRobot]) -> None:
    result, robot = whole
    moves = [(n.started, n.ended) for n in robot.nav_log]
    assert moves and all(end is not None for _, end in moves)
    for entry in robot.log:  # no body command runs while the base moves
        for a, b in moves:
            assert entry.ended is not None
            assert entry.ended <= a + 1e-9 or entry.started >= b - 1e-9, entry.command
    for nav in ev(result, "nav_start"):  # every scenario before it is done
        before = [e for e in timed(result.trace.events) if e["t"] <= nav["t"] and "scenario" in e]
        parts = {e["scenario"] for e in before}
        done = {e["scenario"] for e in before if e["event"] == "done"}
        assert parts == done
    for leaf in ("right_arm", "left_arm", "head"):
        assert robot.state.poses[leaf] == "neutral"
    assert (robot.state.expression, robot.state.brows, robot.state.eyes) == ("neutral",) * 3
    for nav in ev(result, "nav_start"):  # the last scenario's stop made every agent safe
        last = max(
            e["scenario"] for e in result.trace.events[1:] if e["t"] <= nav["t"] and "scenario" in e
        )
        safe = {
            e["action"]
            for e in result.trace.events
            if e["event"] == "complete" and e.get("source") == "stop" and e.get("scenario") == last
        }
        assert {
            "pose:right_arm;neutral",
            "pose:left_arm;neutral",
            "pose:head;neutral",
            "facial:neutral",
            "turn:audience",
        } <= safe, nav["exhibit"]


def test_each_exhibit_part_passes_check_trace(whole: tuple[TourResult, SimRobot]) -> None:
    result, _ = whole
    for part in split_tour_trace(result.trace.events):
        assert not check_trace(part.events, PROFILE), part.exhibit
        ids = {e["action_id"] for e in part.events if "action_id" in e}
        assert all(i.startswith(f"{part.number}.a") for i in ids)


def test_bearings_come_from_the_stand(whole: tuple[TourResult, SimRobot]) -> None:
    result, robot = whole
    (part,) = [
        p for p in split_tour_trace(result.trace.events) if p.exhibit == "surgical_robot_model"
    ]
    points = [
        e
        for e in part.events
        if e["event"] == "start" and str(e.get("action", "")).startswith("point:")
    ]
    assert points and all(e["agent"] == "right_arm" for e in points)  # on its right, from the stand
    # the audience moved with the robot: eye contact looks at listeners near the stand
    t0, t1 = part.events[0]["t"], part.events[-1]["t"]
    looks = [
        e.command.target
        for e in robot.log
        if e.command.kind == "look" and e.command.name == "listener" and t0 <= e.started <= t1
    ]
    assert looks and all(t is not None and math.hypot(t[0] - 9.2, t[1] + 2.0) < 3.5 for t in looks)


def test_tour_metrics_per_exhibit_and_whole(whole: tuple[TourResult, SimRobot]) -> None:
    result, _ = whole
    m = tour_metrics(result.trace.events, PROFILE)
    assert m["tour"]["presented"] == 6 and m["tour"]["reason"] == "completed"
    assert [x["exhibit"] for x in m["exhibits"]] == ["intro", *CORPUS.tour.exhibit_ids, "outro"]
    assert m["whole"]["total_actions"] == sum(x["total_actions"] for x in m["exhibits"])
    assert m["tour"]["navigation_s"] > 0


def test_each_record_holds_every_event_of_its_visit(whole: tuple[TourResult, SimRobot]) -> None:
    """The summary's counts are the trace's: the tags fired in the visit's first instant
    count too (in virtual time they share its start's t, which the trace rounds; the demo
    said 17 tags in --fast and 19 in real time for the same exhibit)."""
    result, _ = whole
    for rec in result.records:
        visit = [
            e for e in result.trace.events if e.get("exhibit") == rec.exhibit and "scenario" in e
        ]
        top = [e for e in visit if e["event"] == "request" and e.get("source") == "scenario"]
        tags = [e for e in top if e.get("parent") is None]
        assert rec.summary.tags == len(tags), rec.exhibit
        # actions as the metrics count them (a composite once, no pauses), issue 10
        from mentorguide.experiment.metrics import compute_metrics
        from mentorguide.profile import load_profile

        metrics = compute_metrics(visit, load_profile("mentor1"))
        assert rec.summary.started == metrics.total_actions, rec.exhibit


def test_old_tour_files_run_as_a_tour_without_moving() -> None:
    from tests.conftest import corpus_path

    shared = load_corpus(corpus_path())
    result, robot = run_tour(corpus=shared, exhibits=["mentor1_robot", "soft_gripper"])
    assert [r.outcome for r in result.records] == ["presented", "presented"]
    assert not robot.nav_log and not ev(result, "nav_start")


# --------------------------------------------------------------------------- operator


def _rest_plan_time(text: str, word: str, after: str) -> float:
    rest = text[text.index(after) :]
    plan = TimingModel(LoopClock()).plan(Utterance(rest, "en"))
    return next(w.t for w in plan.words if rest[w.offset : w.offset + w.length] == word)


def test_pause_mid_word_stops_at_the_sentence_end_and_resume_replans() -> None:
    result, _ = run_tour("2.5 pause", "20 resume", "20.5 resume", exhibits=["mentor1_robot"])
    ops = ev(result, "operator")
    assert [(o["command"], o["result"]) for o in ops] == [
        ("pause", "accepted"),
        ("resume", "accepted"),
        ("resume", "not_paused"),
    ]
    intro = parse(CORPUS.tour.intro.text or "", PROFILE, CORPUS.tour).text  # type: ignore[union-attr]
    (pause,) = ev(result, "pause")
    assert pause["exhibit"] == "intro" and intro[pause["offset"] :].startswith("My name")
    assert pause["t"] < 4.0
    (resume,) = ev(result, "resume")
    assert resume["t"] == pytest.approx(20.0)
    # no tag fires while paused; the next one fires on its word at its re-planned time
    reqs = ev(result, "request", source="scenario", exhibit="intro")
    assert not [r for r in reqs if pause["t"] < r["t"] < 20.0]
    joy = next(r for r in reqs if r["action"] == "facial:joy")
    assert joy["t"] == pytest.approx(20.0 + _rest_plan_time(intro, "My", "My name"))
    look = next(r for r in reqs if r["action"] == "look:audience")
    assert look["t"] == pytest.approx(20.0 + _rest_plan_time(intro, "Please", "My name"))


def test_pause_during_navigation_halts_the_base_and_resume_drives_on() -> None:
    plain, _ = run_tour(exhibits=["quadruped_robot"])
    (nav,) = ev(plain, "nav_start")
    t_pause = nav["t"] + 4.0
    result, robot = run_tour(
        f"{t_pause} pause", f"{t_pause + 10} resume", exhibits=["quadruped_robot"]
    )
    (pause,) = ev(result, "pause")
    assert pause["during"] == "navigation"
    assert [n.outcome for n in robot.nav_log] == ["cancelled", "complete"]
    halted = robot.nav_log[0]
    assert halted.ended == pytest.approx(robot.nav_log[1].started - 10.0, abs=1e-6)
    (done,) = ev(result, "nav_done")
    (plain_done,) = ev(plain, "nav_done")
    assert done["pose"] == pytest.approx(plain_done["pose"])
    assert done["t"] > plain_done["t"] + 9.0


def test_skip_mid_animation_preempts_and_moves_on() -> None:
    plain, _ = run_tour(exhibits=["quadruped_robot", "soft_gripper"])
    first = split_tour_trace(plain.trace.events)[1]
    anim = next(
        e for e in first.events if e["event"] == "start" and str(e["action"]).startswith("anim:")
    )
    t = anim["t"] + 0.3  # mid-animation
    result, _ = run_tour(f"{t} skip", exhibits=["quadruped_robot", "soft_gripper"])
    assert [(r.exhibit, r.outcome) for r in result.records] == [
        ("quadruped_robot", "skipped"),
        ("soft_gripper", "presented"),
    ]
    part = split_tour_trace(result.trace.events)[1]
    cancels = [e for e in part.events if e["event"] == "cancel" and e.get("by") == "preempt"]
    assert cancels
    done = next(e for e in part.events if e["event"] == "done")
    assert done["reason"] == "preempt" and done["t"] >= t
    assert not check_trace(part.events, PROFILE)


def test_skip_twice_in_a_row_skips_two_exhibits() -> None:
    result, _ = run_tour(
        "30 skip", "30 skip", exhibits=["mentor1_robot", "quadruped_robot", "soft_gripper"]
    )
    assert [r.outcome for r in result.records] == ["skipped", "skipped", "presented"]
    assert [r.exhibit for r in result.records] == [
        "mentor1_robot",
        "quadruped_robot",
        "soft_gripper",
    ]


def test_repeat_presents_the_exhibit_again() -> None:
    result, _ = run_tour("40 repeat", exhibits=["mentor1_robot", "soft_gripper"])
    assert [(r.exhibit, r.outcome) for r in result.records] == [
        ("mentor1_robot", "repeated"),
        ("mentor1_robot", "presented"),
        ("soft_gripper", "presented"),
    ]


def test_goto_continues_from_the_target_and_unknown_is_refused() -> None:
    result, _ = run_tour(
        "20 goto nowhere",
        "30 goto exoskeleton",
        exhibits=[
            "mentor1_robot",
            "quadruped_robot",
            "soft_gripper",
            "exoskeleton",
            "3d_printer_lab",
        ],
    )
    assert [(o["command"], o["result"]) for o in ev(result, "operator")] == [
        ("goto nowhere", "unknown_exhibit"),
        ("goto exoskeleton", "accepted"),
    ]
    assert [(r.exhibit, r.outcome) for r in result.records] == [
        ("mentor1_robot", "skipped"),
        ("exoskeleton", "presented"),
        ("3d_printer_lab", "presented"),
    ]


def test_stop_plays_the_outro_and_ends_with_reason_operator() -> None:
    result, robot = run_tour("30 stop", exhibits=["mentor1_robot", "soft_gripper"])
    assert result.reason == "operator" and result.ok
    assert [r.outcome for r in result.records] == ["skipped"]
    assert [p.exhibit for p in split_tour_trace(result.trace.events)] == [
        "intro",
        "mentor1_robot",
        "outro",
    ]
    assert robot.state.poses["right_arm"] == "neutral"
    assert ev(result, "tour_done")[0]["reason"] == "operator"


def test_commands_in_the_intro_and_outro() -> None:
    result, _ = run_tour("1 repeat", "2 skip", exhibits=["mentor1_robot"])
    assert [(o["command"], o["result"]) for o in ev(result, "operator")] == [
        ("repeat", "not_applicable"),
        ("skip", "accepted"),
    ]
    assert [r.outcome for r in result.records] == ["presented"]  # skip cut the intro only
    intro_done = next(
        e for e in result.trace.events if e["event"] == "done" and e["exhibit"] == "intro"
    )
    assert intro_done["reason"] == "preempt"


def test_pause_between_steps_holds_the_tour() -> None:
    plain, _ = run_tour(exhibits=["mentor1_robot", "soft_gripper"])
    (done,) = ev(plain, "exhibit_done", exhibit="mentor1_robot")
    # just after the scenario's done, during the safe state/navigation start
    result, _ = run_tour(
        f"{done['t'] - 0.5} pause",
        f"{done['t'] + 30} resume",
        exhibits=["mentor1_robot", "soft_gripper"],
    )
    assert [o["result"] for o in ev(result, "operator")] == ["accepted", "accepted"]
    (nav,) = ev(result, "nav_start")
    assert nav["t"] >= done["t"] + 30 - 1e-6


# --------------------------------------------------------------------------- faults


def test_nav_once_is_retried_and_presented() -> None:
    result, robot = run_tour(faults=["nav-once:soft_gripper"], exhibits=["soft_gripper"])
    assert [n.outcome for n in robot.nav_log] == ["failed", "complete"]
    fails = ev(result, "nav_fail")
    assert [f["attempt"] for f in fails] == [1] and ev(result, "nav_done")[0]["attempt"] == 2
    assert result.records[0].outcome == "presented" and result.records[0].nav_attempts == 2


def test_nav_fails_twice_then_skipped_with_an_apology() -> None:
    result, _ = run_tour(faults=["nav:soft_gripper"], exhibits=["soft_gripper", "exoskeleton"])
    assert [f["attempt"] for f in ev(result, "nav_fail")] == [1, 2]
    rec = result.records[0]
    assert rec.outcome == "skipped" and rec.reason is not None and "navigation failed" in rec.reason
    apology = ev(result, "speech_start", exhibit="soft_gripper")
    assert len(apology) == 1 and "sorry" in apology[0]["text"].lower()
    assert result.records[1].outcome == "presented" and result.reason == "completed"


def test_a_short_robot_loss_fails_the_exhibit_and_the_tour_goes_on() -> None:
    result, _ = run_tour(faults=["robot-lost:40:5"], exhibits=["mentor1_robot", "soft_gripper"])
    assert [(r.exhibit, r.outcome, r.reason) for r in result.records] == [
        ("mentor1_robot", "failed", "robot_lost"),
        ("soft_gripper", "presented", None),
    ]
    assert result.reason == "completed"
    part = next(p for p in split_tour_trace(result.trace.events) if p.exhibit == "mentor1_robot")
    done = next(e for e in part.events if e["event"] == "done")
    assert 40.0 <= done["t"] <= 41.0  # speech stopped when the robot went away
    assert ev(result, "speech_start", exhibit="mentor1_robot")[-1]["t"] >= 45.0  # back, apology


def test_a_long_robot_loss_ends_the_tour_robot_lost() -> None:
    result, _ = run_tour(
        faults=["robot-lost:40:500"], exhibits=["mentor1_robot", "soft_gripper"], recover_timeout=10
    )
    assert result.reason == "robot_lost" and not result.ok
    assert [r.outcome for r in result.records] == ["failed"]
    (end,) = ev(result, "tour_done")
    assert end["reason"] == "robot_lost" and 50.0 <= end["t"] <= 52.0


def test_robot_lost_during_navigation_fails_the_exhibit() -> None:
    plain, _ = run_tour(exhibits=["quadruped_robot", "soft_gripper"])
    (nav,) = [e for e in ev(plain, "nav_start") if e["exhibit"] == "quadruped_robot"]
    result, _ = run_tour(
        faults=[f"robot-lost:{nav['t'] + 2}:3"], exhibits=["quadruped_robot", "soft_gripper"]
    )
    assert result.records[0].outcome == "failed" and result.records[1].outcome == "presented"
    assert "robot_lost" in ev(result, "nav_fail")[0]["reason"]


def test_a_tour_without_exhibits_speaks_the_intro_and_the_outro() -> None:
    """No exhibit to visit (an empty --exhibits list, a tour file with none): the tree
    went into the exhibit loop anyway and died with an IndexError."""
    result, _ = run_tour(exhibits=[])
    assert result.reason == "completed" and result.records == []
    spoken = [e["exhibit"] for e in ev(result, "speech_start")]
    assert spoken == ["intro", "outro"]


def test_bad_faults_are_named() -> None:
    from mentorguide.errors import ScenarioError

    for bad in ("nav", "robot-lost:1", "robot-lost:x:2", "jump:1", "robot-lost:-1:2"):
        with pytest.raises(ScenarioError, match="expected nav:ID"):
            parse_fault([bad])
    with pytest.raises(ScenarioError, match="no exhibit 'nowhere' with a stand"):
        parse_fault(["nav:nowhere"]).nav_faults(CORPUS.tour)
    with pytest.raises(ScenarioError, match="--fault nav-once:nowhere: the tour has no"):
        parse_fault(["nav-once:nowhere"]).nav_faults(CORPUS.tour)  # said nav:nowhere
    (once,) = parse_fault(["nav-once:soft_gripper"]).nav_faults(CORPUS.tour)
    assert once.message == "--fault nav-once:soft_gripper"  # type: ignore[attr-defined]
    assert NavFault().matches(1.0, 2.0)


def test_a_robot_lost_in_the_outro_ends_the_tour_robot_lost() -> None:
    plain, _ = run_tour(exhibits=["mentor1_robot"])
    outro = next(
        e
        for e in plain.trace.events
        if e["event"] == "speech_start" and e.get("exhibit") == "outro"
    )
    result, _ = run_tour(faults=[f"robot-lost:{outro['t'] + 1}:500"], exhibits=["mentor1_robot"])
    assert [r.outcome for r in result.records] == ["presented"]
    done = next(
        e for e in result.trace.events if e["event"] == "done" and e.get("exhibit") == "outro"
    )
    assert done["reason"] == "robot_lost"
    assert result.reason == "robot_lost" and not result.ok


# --------------------------------------------------------------------------- cut short (QA)


def _run_cut(at: float, exhibits: list[str], *script: str) -> tuple[list[dict[str, Any]], SimRobot]:
    """A tour cancelled at tour time ``at`` (what SIGTERM and Ctrl-C do)."""
    import asyncio

    tour = CORPUS.tour
    robot = SimRobot(PROFILE, base_speed=tour.base_speed, base_turn_rate=tour.base_turn_rate)
    box: dict[str, Trace] = {}

    async def main() -> None:
        clock = LoopClock()
        box["trace"] = trace = Trace(clock.now)
        runner = TourRunner(
            CORPUS,
            PROFILE,
            robot,
            clock=clock,
            trace=trace,
            speech=TimingModel(clock, words=False),
            words=True,
            exhibits=exhibits,
            script=[parse_script_entry(s) for s in script],
            header={"schema": 2, "tour": tour.name},
        )
        task = asyncio.ensure_future(runner.run())
        await clock.sleep(at)
        task.cancel()
        with pytest.raises(asyncio.CancelledError):
            await task

    VirtualClock().run(main())
    return box["trace"].events, robot


def _outcomes_closed(events: list[dict[str, Any]]) -> None:
    navs = [(e["exhibit"], e["attempt"]) for e in events if e["event"] == "nav_start"]
    ends = [(e["exhibit"], e["attempt"]) for e in events if e["event"] in ("nav_done", "nav_fail")]
    assert navs == ends
    opened = [e["exhibit"] for e in events if e["event"] == "exhibit_start"]
    closed = [e["exhibit"] for e in events if e["event"] == "exhibit_done"]
    assert opened == closed


def test_a_tour_cut_during_navigation_records_the_move_and_the_exhibit_ending() -> None:
    """QA: SIGTERM/Ctrl-C mid-navigation left nav_start and exhibit_start without an end."""
    events, _ = _run_cut(16.0, ["quadruped_robot", "soft_gripper"])
    _outcomes_closed(events)
    cut = [e for e in events if e["event"] == "nav_fail"][-1]
    assert "cancelled" in cut["reason"]
    done = [e for e in events if e["event"] == "exhibit_done"][-1]
    assert (done["outcome"], done["reason"]) == ("failed", "interrupted")
    assert events[-1]["event"] == "tour_done"
    assert tour_metrics(events, PROFILE)["tour"]["navigation_failures"] == 0


def test_a_tour_cut_mid_exhibit_sends_no_command_it_does_not_record() -> None:
    """QA: after the player's preempt the tour sent a second, unrecorded safe state
    (6 robot commands without a trace event, 1.3 s more before exit)."""
    events, robot = _run_cut(30.0, ["quadruped_robot", "soft_gripper"])
    _outcomes_closed(events)
    starts = [e for e in events if e["event"] == "start"]
    assert len(robot.log) <= len(starts)  # (a composite's start sends no command itself)
    for part in split_tour_trace(events):
        assert not check_trace(part.events, PROFILE), part.exhibit


def test_skip_during_navigation_ends_the_move_in_the_trace() -> None:
    result, _ = run_tour("16 skip", exhibits=["quadruped_robot", "soft_gripper"])
    _outcomes_closed(result.trace.events)
    assert tour_metrics(result.trace.events, PROFILE)["tour"]["navigation_failures"] == 0


def _causal_visits(events: list[dict[str, Any]]) -> None:
    """Every move ends before its visit ends, and a visit ends before the next begins;
    each exhibit_start records the pose the last move ended at."""
    open_nav: dict[str, Any] | None = None
    visit: str | None = None
    pose = None
    for e in events:
        kind = e["event"]
        if kind == "tour_start":
            pose = e["pose"]
        elif kind == "tour_done":
            assert open_nav is None and visit is None and e["pose"] == pose, e
        elif kind == "nav_start":
            assert open_nav is None, e
            assert e["start"] == pose, e
            open_nav = e
        elif kind in ("nav_done", "nav_fail"):
            assert open_nav is not None and open_nav["exhibit"] == e["exhibit"], e
            open_nav, pose = None, e["pose"]
        elif kind == "exhibit_done":
            assert open_nav is None, f"{e} while {open_nav} is still under way"
            assert visit == e["exhibit"], e
            visit = None
        elif kind == "exhibit_start":
            assert open_nav is None and visit is None, e
            assert e["pose"] == pose, e
            visit = e["exhibit"]


@pytest.mark.parametrize(
    ("command", "outcomes"),
    [
        (
            "skip",
            [("quadruped_robot", "skipped", "operator skip"), ("soft_gripper", "presented", None)],
        ),
        (
            "goto soft_gripper",
            [
                ("quadruped_robot", "skipped", "operator goto soft_gripper"),
                ("soft_gripper", "presented", None),
            ],
        ),
        ("stop", [("quadruped_robot", "skipped", "operator stop")]),
    ],
)
def test_a_move_cut_by_the_operator_ends_before_the_next_exhibit_starts(
    command: str, outcomes: list[tuple[str, str, str | None]]
) -> None:
    """Session 3: after a skip mid-move the cut move's nav_fail came after the next
    exhibit_start, and that exhibit_start recorded the pose before the move."""
    order = ["quadruped_robot", "soft_gripper"]
    if command.startswith("goto"):
        order.insert(1, "mentor1_robot")
    result, robot = run_tour(f"16 {command}", exhibits=order)
    events = result.trace.events
    _causal_visits(events)
    assert [(r.exhibit, r.outcome, r.reason) for r in result.records] == outcomes
    (cut,) = ev(result, "nav_fail", exhibit="quadruped_robot")
    assert cut["reason"] == "cancelled" and cut["by"] == command.split()[0]
    assert cut["t"] == pytest.approx(16.0)
    assert robot.nav_log[0].outcome == "cancelled"
    assert math.dist(cut["pose"][:2], (0.0, 0.0)) > 0.1  # it had left its start
    # the cut goal is not driven to again (the move was not taken for a pause)
    assert [n.goal for n in robot.nav_log].count((2.6, 1.8, 0.0)) == 1
    assert tour_metrics(events, PROFILE)["tour"]["navigation_failures"] == 0


def test_a_move_halted_by_a_pause_then_skipped_is_not_driven_again() -> None:
    result, robot = run_tour("16 pause", "20 skip", exhibits=["quadruped_robot", "soft_gripper"])
    _causal_visits(result.trace.events)
    (cut,) = ev(result, "nav_fail", exhibit="quadruped_robot")
    assert (cut["t"], cut["reason"], cut["by"]) == (pytest.approx(20.0), "cancelled", "skip")
    assert [n.goal for n in robot.nav_log].count((2.6, 1.8, 0.0)) == 1


def test_a_tour_cut_while_a_paused_move_waits_records_the_move_ending() -> None:
    events, _ = _run_cut(20.0, ["quadruped_robot"], "16 pause")
    _causal_visits(events)
    cut = [e for e in events if e["event"] == "nav_fail"]
    assert [(e["t"], e["by"]) for e in cut] == [(pytest.approx(20.0), "interrupted")]


@pytest.mark.parametrize(
    ("script", "faults"),
    [
        ((), ()),
        ((), ("nav-once:quadruped_robot", "nav:soft_gripper")),
        (("30 repeat", "120 goto mentor1_robot"), ()),
        ((), ("robot-lost:16:3",)),
    ],
)
def test_every_tour_trace_is_causal(script: tuple[str, ...], faults: tuple[str, ...]) -> None:
    result, _ = run_tour(*script, faults=list(faults))
    _causal_visits(result.trace.events)
