"""The tour level (SPEC §10, §11): a behaviour tree over the exhibits, navigation,
operator control and recovery. Reference: docs/tour.md."""

from mentorguide.guide.faults import TourFaults, parse_fault
from mentorguide.guide.present import ChosenScenario, ScenarioChooser
from mentorguide.guide.runner import (
    EXHIBIT_OUTCOMES,
    ExhibitRecord,
    ExhibitTrace,
    TourResult,
    TourRunner,
    robot_available,
)
from mentorguide.guide.tree import build_tree, render_tree

__all__ = [
    "EXHIBIT_OUTCOMES",
    "ChosenScenario",
    "ExhibitRecord",
    "ExhibitTrace",
    "ScenarioChooser",
    "TourFaults",
    "TourResult",
    "TourRunner",
    "build_tree",
    "parse_fault",
    "render_tree",
    "robot_available",
]
