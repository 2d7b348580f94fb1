"""Robot backends by name: the simulated robot (default), Zenoh and ROS 1 (optional extras).

``open_backend(name, profile, **options)`` is the one place a backend is chosen, as
anyio's ``get_async_backend`` does: the module ``mentorguide.backends.<name>`` is
imported only the first time that name is asked for, so ``sim`` needs nothing
installed, and a missing extra fails with its install line
(:class:`~mentorguide.errors.BackendUnavailable`). Each backend module names its entry
point ``open_actuator(profile, **options)``. A backend that also carries the robot's
voice or can publish the trace exposes ``speech(clock)`` / ``publish_trace(trace)``;
:func:`backend_speech` and :func:`publish_trace` ask for them without knowing the kind.
A backend that can tell when its robot goes away (Zenoh, the simulated robot) is a
:class:`~mentorguide.protocols.RobotLiveness`; :func:`robot_liveness` returns it (the
player watches it and ends a run ``robot_lost``).
"""

from __future__ import annotations

import importlib
import weakref
from collections.abc import AsyncIterator, Awaitable, Callable
from contextlib import asynccontextmanager
from types import ModuleType
from typing import Any, cast

from mentorguide.backends.sim import Fault, SimRobot
from mentorguide.errors import BackendUnavailable
from mentorguide.profile import Profile
from mentorguide.protocols import Actuator, Clock, RobotLiveness, SpeechEngine
from mentorguide.trace import Trace

__all__ = [
    "BACKENDS",
    "Fault",
    "SimRobot",
    "backend_name",
    "backend_speech",
    "open_backend",
    "publish_trace",
    "robot_liveness",
]

BACKENDS: tuple[str, ...] = ("sim", "zenoh", "ros")
"""Names :func:`open_backend` accepts."""

_INSTALL = {
    "zenoh": "pip install 'mentorguide[zenoh]'",
    "ros": (
        "apt-get install ros-core python3-rospy python3-actionlib python3-genpy, and make "
        "/usr/lib/python3/dist-packages importable (a .pth file in the venv)"
    ),
}
_loaded: dict[str, ModuleType] = {}


def _backend_module(name: str) -> ModuleType:
    if name not in BACKENDS:
        raise BackendUnavailable(f"backend {name!r}: expected one of {', '.join(BACKENDS)}")
    module = _loaded.get(name)
    if module is None:
        try:
            module = importlib.import_module(f"mentorguide.backends.{name}")
        except ImportError as exc:
            raise BackendUnavailable(
                f"backend {name!r} is not available ({exc}); install it with: {_INSTALL[name]}"
            ) from exc
        _loaded[name] = module
    return module


async def _open_sim(profile: Profile, **options: Any) -> Actuator:
    return SimRobot(profile, **options)


@asynccontextmanager
async def open_backend(name: str, profile: Profile, **options: Any) -> AsyncIterator[Actuator]:
    """``async with open_backend("zenoh", profile, endpoint=...) as actuator: ...``.

    Options by backend — ``sim``: ``faults``, ``progress_interval``; ``zenoh``:
    ``endpoint`` (default ``tcp/127.0.0.1:7447``), ``robot`` (id, default from the
    profile name), ``timeout`` (seconds to find the robot), ``cancel_timeout``; ``ros``:
    ``namespace``, ``timeout``, ``cancel_timeout`` (the master comes from
    ``ROS_MASTER_URI``). The actuator is closed on exit.
    """
    opener: Callable[..., Awaitable[Actuator]]
    if name == "sim":
        opener = _open_sim
    else:
        opener = cast(Callable[..., Awaitable[Actuator]], _backend_module(name).open_actuator)
    actuator = await opener(profile, **options)
    try:
        yield actuator
    finally:
        await actuator.aclose()


def backend_speech(actuator: Actuator, clock: Clock) -> SpeechEngine | None:
    """The robot's own speech service when the backend has one (Zenoh, ROS), else None."""
    speech = getattr(actuator, "speech", None)
    if speech is None:
        return None
    return cast(SpeechEngine, speech(clock))


def publish_trace(actuator: Actuator, trace: Trace) -> bool:
    """Publish ``trace`` live over the backend if it can (Zenoh); True when it does."""
    publish = getattr(actuator, "publish_trace", None)
    if publish is None:
        return False
    publish(trace)
    return True


def backend_name(actuator: Actuator) -> str:
    """The name an actuator's backend goes by (``sim``, ``zenoh``, ``ros``), for the trace
    header; an actuator of one's own gives its ``backend_name`` or its class name."""
    own = getattr(actuator, "backend_name", None)
    if isinstance(own, str):
        return own
    module = type(actuator).__module__
    prefix = "mentorguide.backends."
    if module.startswith(prefix) and module[len(prefix) :] in BACKENDS:
        return module[len(prefix) :]
    return type(actuator).__name__


_CONFORMS: weakref.WeakKeyDictionary[type, dict[type, bool]] = weakref.WeakKeyDictionary()
"""Per backend class, whether it is each runtime-checkable protocol asked about (a
protocol's members are the class's methods and properties; an ``isinstance`` against a
protocol looks up every member, ~90 k instructions, once per scenario)."""


def conforms(actuator: object, protocol: type) -> bool:
    """``isinstance(actuator, protocol)`` for a runtime-checkable protocol, worked out once
    per class of actuator."""
    known = _CONFORMS.get(type(actuator))
    if known is None:
        known = _CONFORMS[type(actuator)] = {}
    result = known.get(protocol)
    if result is None:
        result = known[protocol] = isinstance(actuator, protocol)
    return result


def robot_liveness(actuator: Actuator) -> RobotLiveness | None:
    """The backend as a :class:`~mentorguide.protocols.RobotLiveness` when it can tell
    whether its robot is there (Zenoh, sim), else None."""
    return cast(RobotLiveness, actuator) if conforms(actuator, RobotLiveness) else None
