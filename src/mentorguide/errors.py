"""The one exception tree of mentorguide.

Everything mentorguide raises on purpose derives from :class:`MentorguideError`, so a
caller can catch one root::

    MentorguideError
    ├── ProfileError          (also ValueError)  a robot profile or tour file is invalid
    ├── ScenarioError         (also ValueError)  a scenario cannot be used (e.g. lint errors)
    ├── OperatorCommandError  (also ValueError)  an operator command is malformed
    ├── TraceError            (also ValueError)  a trace file is malformed (file and line)
    ├── BackendError                             a robot backend misbehaved
    │   ├── BackendUnavailable                   not installed / peer not reachable
    │   │   ├── RobotLost                        the robot went away mid-run
    │   │   └── RobotBusy                        another controller owns the robot
    │   ├── ActuatorFailed                       an actuator reported failure
    │   ├── NavigationFailed                     the base could not reach its goal
    │   └── ActuatorTimeout                      an actuator did not answer in time
    ├── SpeechError                              speech synthesis or playback failed
    │   └── SpeechUnavailable                    no engine (e.g. libespeak-ng missing)
    ├── GenerationError                          scenario generation failed
    │   ├── LLMUnavailable                       endpoint unreachable / timed out / 5xx
    │   └── LLMResponseError                     endpoint answered, but not usefully
    └── ExportError                              a trace cannot be exported or streamed

Bad *scenario text* is not an exception: the parser returns diagnostics. A failed
actuator inside a running scenario is a ``fail`` outcome in the trace, not a crash.
Messages name the place (file, key, agent), what was expected, what was found, and
what to do next.
"""

from __future__ import annotations

__all__ = [
    "ActuatorFailed",
    "ActuatorTimeout",
    "BackendError",
    "BackendUnavailable",
    "ExportError",
    "GenerationError",
    "LLMResponseError",
    "LLMUnavailable",
    "MentorguideError",
    "NavigationFailed",
    "OperatorCommandError",
    "ProfileError",
    "RobotBusy",
    "RobotLost",
    "ScenarioError",
    "SpeechError",
    "SpeechUnavailable",
    "TraceError",
]


class MentorguideError(Exception):
    """Root of every error mentorguide raises on purpose."""


class ProfileError(MentorguideError, ValueError):
    """A robot profile, tour or corpus file is invalid; the message names file and key."""


class ScenarioError(MentorguideError, ValueError):
    """A scenario cannot be played as given (for example it has error diagnostics)."""


class OperatorCommandError(MentorguideError, ValueError):
    """An operator command (keys, script, Zenoh, console) is malformed; names the source."""


class TraceError(MentorguideError, ValueError):
    """A trace file cannot be read as a trace: the message names the file and the line."""


class BackendError(MentorguideError):
    """A robot backend (sim, Zenoh, ROS) misbehaved."""


class BackendUnavailable(BackendError):
    """The backend cannot be used: an extra is not installed or the peer is not there."""


class RobotLost(BackendUnavailable):
    """The robot was there and went away (its liveliness ended): stop speech, end the run.

    Raised by :meth:`mentorguide.protocols.RobotLiveness.wait_lost`'s callers (the
    player records ``done`` with reason ``robot_lost`` and raises it); a tour treats
    it as a failed exhibit and waits for the robot to come back.
    """


class RobotBusy(BackendUnavailable):
    """Another controller owns the robot (SPEC §12: one controller at a time).

    ``owner`` names the controller that holds the claim (as the robot reports it).
    """

    def __init__(self, message: str, owner: str | None = None) -> None:
        super().__init__(message)
        self.owner = owner


class ActuatorFailed(BackendError):
    """An actuator reported that it could not perform a command."""


class NavigationFailed(BackendError):
    """The robot's base gave up on a goal; ``pose`` is where it stopped, when known."""

    def __init__(self, message: str, pose: tuple[float, float, float] | None = None) -> None:
        super().__init__(message)
        self.pose = pose


class ActuatorTimeout(BackendError):
    """An actuator did not finish a command within the deadline derived from its duration."""


class SpeechError(MentorguideError):
    """Speech synthesis or playback failed."""


class SpeechUnavailable(SpeechError):
    """No speech engine of the requested kind can be used on this machine."""


class GenerationError(MentorguideError):
    """Scenario generation failed."""


class LLMUnavailable(GenerationError):
    """The LLM endpoint could not be reached, timed out, or kept failing (5xx, 429)."""


class LLMResponseError(GenerationError):
    """The LLM endpoint answered, but with an error (401, 404) or an unusable body."""


class ExportError(MentorguideError):
    """A trace cannot be exported (unknown format, extra not installed) or streamed live."""
