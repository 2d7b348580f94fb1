"""The multi-agent control system: agent forest, conflict policy, defaults, dispatcher.

``Dispatcher`` is what the player drives; ``resolve`` is Algorithm 1 (SPEC §4) as one
pure function (``interrupt`` is the baseline's rule, pluggable into the same forest); ``check_trace`` checks the SPEC's invariants on a trace alone;
``build_command`` turns a typed action into a backend command (reused by the baseline).
"""

from mentorguide.control.agent import Agent, Outcome, Run
from mentorguide.control.android import AndroidAgent, ExhibitPlan
from mentorguide.control.commands import (
    CommandBuilder,
    action_agent,
    action_tag,
    build_command,
    exhibit_plan,
)
from mentorguide.control.defaults import Defaults
from mentorguide.control.dispatcher import Dispatcher
from mentorguide.control.forest import AgentForest, ForestListener
from mentorguide.control.invariants import check_trace
from mentorguide.control.policy import Decision, Entry, Policy, Request, interrupt, resolve

__all__ = [
    "Agent",
    "AgentForest",
    "AndroidAgent",
    "CommandBuilder",
    "Decision",
    "Defaults",
    "Dispatcher",
    "Entry",
    "ExhibitPlan",
    "ForestListener",
    "Outcome",
    "Policy",
    "Request",
    "Run",
    "action_agent",
    "action_tag",
    "build_command",
    "check_trace",
    "exhibit_plan",
    "interrupt",
    "resolve",
]
