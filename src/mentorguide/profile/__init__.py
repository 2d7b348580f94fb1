"""Robot profiles: a robot described as data (agents, resources, catalog, defaults)."""

from mentorguide.profile.loader import BUNDLED_PROFILES, load_profile, profile_from_dict
from mentorguide.profile.model import AgentSpec, ControlSettings, Priorities, Profile, TagSpec

__all__ = [
    "BUNDLED_PROFILES",
    "AgentSpec",
    "ControlSettings",
    "Priorities",
    "Profile",
    "TagSpec",
    "load_profile",
    "profile_from_dict",
]
