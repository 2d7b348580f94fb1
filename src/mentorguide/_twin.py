"""Frozen slots dataclasses built by the hundred a play, without their ``__init__``.

A frozen dataclass's ``__init__`` stores each field through ``object.__setattr__``: a
frame and a call per field. Words, speech events, cues and commands are built hundreds
of times a play, so they are filled instead through a *slots twin*: a plain class with
the same ``__slots__`` (the same memory layout), whose instance takes plain attribute
stores and is then given the real class as ``__class__``. The result is what the
constructor makes, equal and hashing the same (``tests/test_twin.py`` checks each one),
at about a third of the cost. Only for classes whose ``__init__`` does nothing but store
its fields (no ``__post_init__``, no defaults computed).
"""

from __future__ import annotations

from typing import Any

__all__ = ["slots_twin"]


def slots_twin(cls: type) -> Any:
    """A plain class with the slots of the frozen slots dataclass ``cls``: fill an
    instance by attribute stores, then set its ``__class__`` to ``cls``."""
    slots = cls.__dict__.get("__slots__")
    if slots is None or "__post_init__" in cls.__dict__:
        raise TypeError(
            f"slots_twin: {cls.__name__} is not a slots dataclass without __post_init__"
        )
    return type(f"_{cls.__name__}Twin", (), {"__slots__": slots})
