"""The scenario language: tags in spoken text, parsed with lark into typed actions.

``parse(text, profile, tour)`` returns a :class:`Scenario` (spoken text, tags with their
offsets, diagnostics) and never raises; ``parse_action`` reads one tag and raises
:class:`~mentorguide.errors.ScenarioError` if it is not valid.
"""

from mentorguide.language.actions import (
    TAG_TYPES,
    Action,
    Anim,
    Brows,
    Exh,
    Eyes,
    Facial,
    Look,
    Pause,
    Point,
    Pose,
    Turn,
    action_adapter,
    format_number,
)
from mentorguide.language.diagnostics import CODES, Diagnostic, Severity
from mentorguide.language.parser import Scenario, Tag, parse, parse_action
from mentorguide.language.ssml import utterance_to_ssml

__all__ = [
    "CODES",
    "TAG_TYPES",
    "Action",
    "Anim",
    "Brows",
    "Diagnostic",
    "Exh",
    "Eyes",
    "Facial",
    "Look",
    "Pause",
    "Point",
    "Pose",
    "Scenario",
    "Severity",
    "Tag",
    "Turn",
    "action_adapter",
    "format_number",
    "parse",
    "parse_action",
    "utterance_to_ssml",
]
