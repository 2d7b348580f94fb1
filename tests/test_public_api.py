"""The public surface: every module declares ``__all__``; the top level exports what users write."""

from __future__ import annotations

import importlib
import pkgutil

import pytest

import mentorguide


def _modules() -> list[str]:
    names = ["mentorguide"]
    for info in pkgutil.walk_packages(mentorguide.__path__, prefix="mentorguide."):
        leaf = info.name.rsplit(".", 1)[-1]
        if leaf.startswith("_") and leaf != "__init__":
            continue
        if info.name.startswith(("mentorguide.backends.zenoh", "mentorguide.backends.ros")):
            continue  # optional extras: imported only when named
        names.append(info.name)
    return names


@pytest.mark.parametrize("name", _modules())
def test_every_public_module_declares_all(name: str) -> None:
    module = importlib.import_module(name)
    exported = getattr(module, "__all__", None)
    assert exported is not None, f"{name} has no __all__"
    for item in exported:
        assert hasattr(module, item), f"{name}.__all__ names {item!r}, which it does not define"


def test_top_level_exports_are_sorted_and_importable() -> None:
    exported = list(mentorguide.__all__)
    assert exported == sorted(exported)
    for item in exported:
        assert getattr(mentorguide, item) is not None


def test_one_error_root() -> None:
    errors = [
        getattr(mentorguide, n)
        for n in mentorguide.__all__
        if n.endswith(("Error", "Unavailable", "Timeout", "Failed"))
    ]
    assert errors
    for cls in errors:
        assert issubclass(cls, mentorguide.MentorguideError), cls


def test_top_level_names_load_lazily_from_the_module_that_defines_them() -> None:
    import subprocess
    import sys

    assert sorted(mentorguide._EXPORTS) == list(mentorguide.__all__)
    for name, module in mentorguide._EXPORTS.items():
        assert getattr(importlib.import_module(module), name) is getattr(mentorguide, name)
    # A fresh interpreter: importing the package costs nothing heavy until a name is used.
    probe = (
        "import sys, mentorguide; "
        "heavy = [m for m in ('httpx', 'ssl', 'asyncio', 'zenoh', 'lark', 'pydantic') "
        "if m in sys.modules]; print(','.join(heavy))"
    )
    out = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == ""
