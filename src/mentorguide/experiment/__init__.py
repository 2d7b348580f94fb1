"""The paper's experiment: baseline system, metrics, runner, timeline picture, report.

``BaselineController`` is the paper's comparison system (SPEC §6); ``compute_metrics``
measures one run from its trace alone (SPEC §7); ``run_experiment`` plays a corpus on
both systems over several seeds; ``write_timeline`` draws one run, ``write_report`` the
whole experiment (Table 3, a chart, both systems' timelines per exhibit).
"""

from mentorguide.experiment.baseline import BaselineController
from mentorguide.experiment.lifecycle import ActionRecord, action_records, speech_intervals
from mentorguide.experiment.metrics import (
    Metrics,
    compute_metrics,
    idle_channels,
    is_default_action,
    metric_keys,
    metric_label,
)
from mentorguide.experiment.report import format_table, render_report, write_report
from mentorguide.experiment.runner import (
    SYSTEMS,
    ExperimentResult,
    RunResult,
    relative_change,
    run_experiment,
    run_scenario,
)
from mentorguide.experiment.timeline_html import render_timeline, timeline_svg, write_timeline

__all__ = [
    "SYSTEMS",
    "ActionRecord",
    "BaselineController",
    "ExperimentResult",
    "Metrics",
    "RunResult",
    "action_records",
    "compute_metrics",
    "format_table",
    "idle_channels",
    "is_default_action",
    "metric_keys",
    "metric_label",
    "relative_change",
    "render_report",
    "render_timeline",
    "run_experiment",
    "run_scenario",
    "speech_intervals",
    "timeline_svg",
    "write_report",
    "write_timeline",
]
