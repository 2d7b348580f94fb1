"""The scenario store: atomic saves, sidecars, closest-parameters lookup, and kill safety."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from mentorguide.errors import GenerationError
from mentorguide.generation.store import (
    ScenarioStore,
    atomic_write_text,
    describe_distance,
    parameter_distance,
)
from mentorguide.tour import GenerationParams


def P(
    length: int = 1000, style: str = "formal", audience: str = "adults", language: str = "en"
) -> GenerationParams:
    return GenerationParams.model_validate(
        {"length": length, "style": style, "audience": audience, "language": language}
    )


def test_save_writes_text_and_sidecar(tmp_path: Path) -> None:
    store = ScenarioStore(tmp_path)
    saved = store.save(
        "soft_gripper", "<facial:joy> Hello.", P(800), {"model": "m", "repair_rounds": 1}
    )
    assert saved.path == tmp_path / "soft_gripper" / "en-formal-adults-800.txt"
    assert saved.read_text() == "<facial:joy> Hello.\n"
    meta = json.loads(saved.sidecar.read_text(encoding="utf-8"))
    assert meta["params"] == {
        "length": 800,
        "style": "formal",
        "audience": "adults",
        "language": "en",
    }
    assert meta["model"] == "m" and meta["repair_rounds"] == 1 and meta["exhibit"] == "soft_gripper"
    assert oct(saved.path.stat().st_mode & 0o777) == "0o644"
    assert not list((tmp_path / "soft_gripper").glob(".*"))  # no temporary files left


def test_same_params_replace_and_load(tmp_path: Path) -> None:
    store = ScenarioStore(tmp_path)
    store.save("x", "old", P())
    store.save("x", "new", P())
    store.save("x", "other", P(500))
    assert len(store.scenarios("x")) == 2
    found = store.load("x", P())
    assert found is not None and found.read_text() == "new\n"
    assert store.load("x", P(1200)) is None
    assert store.scenarios("nothing_here") == []


def test_params_from_name_when_sidecar_is_missing(tmp_path: Path) -> None:
    store = ScenarioStore(tmp_path)
    saved = store.save("x", "text", P(700, "humorous", "specialists", "ru"))
    saved.sidecar.unlink()
    (item,) = store.scenarios("x")
    assert item.params == P(700, "humorous", "specialists", "ru")


@pytest.mark.parametrize("bad", ["../etc", "a/b", "", ".", "..", "x y"])
def test_unsafe_exhibit_ids_are_refused(tmp_path: Path, bad: str) -> None:
    with pytest.raises(GenerationError, match="cannot be a folder name"):
        ScenarioStore(tmp_path).save(bad, "t", P())


def test_distance_order() -> None:
    asked = P(1000, "formal", "adults", "en")
    # a wrong language loses to everything in the right language
    assert parameter_distance(
        asked, P(3000, "humorous", "schoolchildren", "en")
    ) < parameter_distance(asked, P(1000, "formal", "adults", "ru"))
    # within tolerance (±100) counts as the right length: style decides
    assert parameter_distance(asked, P(1080, "formal")) < parameter_distance(
        asked, P(1000, "humorous")
    )
    # outside tolerance, length beats style
    assert parameter_distance(asked, P(1150, "humorous")) < parameter_distance(
        asked, P(1500, "formal")
    )
    # style beats audience
    assert parameter_distance(asked, P(1000, "formal", "specialists")) < parameter_distance(
        asked, P(1000, "humorous", "adults")
    )
    assert parameter_distance(asked, asked) == (0, 0, 0, 0, 0)


def test_closest_and_its_explanation(tmp_path: Path) -> None:
    store = ScenarioStore(tmp_path)
    store.save("x", "ru", P(1000, language="ru"))
    store.save("x", "far", P(2000))
    store.save("x", "near-humorous", P(1050, "humorous"))
    store.save("x", "near-schoolchildren", P(1200, audience="schoolchildren"))
    best = store.closest("x", P(1000))
    assert best is not None and best.read_text() == "near-humorous\n"
    why = describe_distance(P(1000), best.params)
    assert "same language" in why and "within tolerance" in why and "style humorous" in why
    assert store.closest("y", P()) is None


def test_atomic_write_replaces_whole_file(tmp_path: Path) -> None:
    target = tmp_path / "f.txt"
    atomic_write_text(target, "a" * 10)
    atomic_write_text(target, "b" * 5)
    assert target.read_text() == "bbbbb"


def test_clean_removes_stray_temporaries(tmp_path: Path) -> None:
    store = ScenarioStore(tmp_path)
    store.save("x", "t", P())
    (tmp_path / "x" / ".en-formal-adults-1000.txt.abc.tmp").write_text("partial")
    assert len(store.scenarios("x")) == 1  # the stray file is not a scenario
    assert store.clean() == 1
    assert store.clean() == 0


_WRITER = """
import sys
from mentorguide.generation.store import ScenarioStore
from mentorguide.tour import GenerationParams
store = ScenarioStore(sys.argv[1])
params = GenerationParams(length=1000)
big = {"A": "A" * 400_000, "B": "B" * 400_000}
print("ready", flush=True)
i = 0
while True:
    letter = "AB"[i % 2]
    store.save("exhibit", big[letter], params, {"round": i, "letter": letter})
    i += 1
"""


def test_kill_during_save_never_leaves_a_partial_file(tmp_path: Path) -> None:
    script = tmp_path / "writer.py"
    script.write_text(_WRITER, encoding="utf-8")
    store_root = tmp_path / "store"
    target = store_root / "exhibit" / "en-formal-adults-1000.txt"
    expected = {"A" * 400_000 + "\n", "B" * 400_000 + "\n"}
    kills = 0
    for delay in (0.05, 0.11, 0.17, 0.23, 0.31, 0.43):
        proc = subprocess.Popen(
            [sys.executable, str(script), str(store_root)],
            stdout=subprocess.PIPE,
            env={**os.environ, "PYTHONUNBUFFERED": "1"},
        )
        try:
            assert proc.stdout is not None
            assert proc.stdout.readline().strip() == b"ready"
            time.sleep(delay)
            os.kill(proc.pid, signal.SIGKILL)
            kills += 1
        finally:
            proc.wait(timeout=10)
        assert proc.returncode == -signal.SIGKILL
        if target.exists():
            assert target.read_text(encoding="utf-8") in expected
            meta = json.loads(target.with_suffix(".json").read_text(encoding="utf-8"))
            assert meta["letter"] in ("A", "B")
        store = ScenarioStore(store_root)
        assert all(s.path.name == target.name for s in store.scenarios("exhibit"))
    assert kills == 6
    assert target.exists()  # the writer did save at least once in all that time
