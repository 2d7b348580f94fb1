"""Every script in ``examples/`` runs to completion (simulated robot, virtual time, no network)."""

from __future__ import annotations

import importlib.util
import os
import subprocess
import sys
from pathlib import Path

import pytest

EXAMPLES = sorted((Path(__file__).resolve().parent.parent / "examples").glob("*.py"))


def test_there_are_examples() -> None:
    assert len(EXAMPLES) >= 5


@pytest.mark.parametrize("script", EXAMPLES, ids=[p.stem for p in EXAMPLES])
def test_example_runs(script: Path, tmp_path: Path) -> None:
    if "zenoh" in script.stem and importlib.util.find_spec("zenoh") is None:
        pytest.skip("needs the zenoh extra: pip install -e '.[zenoh]'")
    if "console" in script.stem and importlib.util.find_spec("starlette") is None:
        pytest.skip("needs the console extra: pip install -e '.[console]'")
    env = dict(os.environ, MENTORGUIDE_EXAMPLE_OUT=str(tmp_path), PYTHONUNBUFFERED="1")
    env.pop("OPENAI_API_KEY", None)
    proc = subprocess.run(
        [sys.executable, str(script)],
        cwd=tmp_path,
        env=env,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 0, f"{script.name} failed:\n{proc.stdout}\n{proc.stderr}"
    assert proc.stdout.strip(), f"{script.name} printed nothing"
