"""From a typed action to a :class:`~mentorguide.protocols.Command` a backend can execute.

Targets are resolved here, so a backend needs no tour knowledge: ``look:listener`` picks
a random listener (another one than the last time): a tracked person when a people
source is given and someone is tracked (engaged people first, SPEC §11), else one of the
tour's audience positions; the audience centre is the tracked group's centre, else the
tour's. The command names who was chosen (``person``). An exhibit id
becomes the exhibit's position (``look``, ``point``) or the bearing to it (``turn``),
``turn:audience`` becomes the bearing of the audience centre. Durations come from the
profile's catalog; a turn lasts as long as the angle change takes at ``speed_deg_s``.
The multi-agent forest and the baseline system both build their commands here.
"""

from __future__ import annotations

import math
import random
from collections.abc import Callable

from mentorguide._twin import slots_twin
from mentorguide.audience.gaze import choose_person, group_centre
from mentorguide.errors import ScenarioError
from mentorguide.language.actions import (
    Action,
    Anim,
    Exh,
    Look,
    Pause,
    Point,
    Pose,
    Turn,
)
from mentorguide.profile.model import Profile
from mentorguide.protocols import Command, PeopleSource, Person
from mentorguide.tour import Tour, Vec3

__all__ = [
    "CommandBuilder",
    "action_agent",
    "action_tag",
    "build_command",
    "exhibit_plan",
    "wrap_deg",
]


def wrap_deg(angle: float) -> float:
    """An angle in degrees brought into (-180, 180]."""
    a = math.fmod(angle, 360.0)
    if a <= -180.0:
        a += 360.0
    elif a > 180.0:
        a -= 360.0
    return a


def action_tag(action: Action) -> str:
    """The canonical tag without brackets, as the trace writes it: ``anim:right_arm;wave;1``."""
    return action.render()[1:-1]


def action_agent(action: Action, profile: Profile) -> str:
    """The agent an action acts on: named in pose/anim/point, else the tag type's agent."""
    kind = action.type
    if kind in _NAMED_AGENT_KINDS:  # an isinstance on a pydantic model costs more
        named: Pose | Anim | Point = action  # type: ignore[assignment]
        return named.agent
    agent = profile.tag_agent(kind)
    if agent is None:
        raise ScenarioError(
            f"profile {profile.source}: tag type '{action.type}' has no agent "
            f"(key 'tags.{action.type}.agent'); add one to play {action.render()}"
        )
    return agent


class CommandBuilder:
    """Resolves targets and durations for one tour; remembers the last listener looked at
    and the torso heading, so turn durations follow the angle actually changed.

    ``seed`` makes the random listener choice reproducible. ``people`` (with ``now``,
    the run clock) is the live audience, asked at each resolution.
    """

    def __init__(
        self,
        profile: Profile,
        tour: Tour | None = None,
        *,
        seed: int = 0,
        people: PeopleSource | None = None,
        now: Callable[[], float] | None = None,
    ) -> None:
        self.profile = profile
        self.tour = tour if tour is not None else Tour()
        # read once (a read off a pydantic model is not specialized; both are frozen)
        self._tags = profile.tags
        self._audience = self.tour.audience
        self._positions: dict[str, Vec3] = {}  # by exhibit id, as asked
        self.rng = random.Random(seed)
        self.heading_deg = 0.0
        self.people = people
        self.now = now
        self._last_listener: int | None = None
        self._last_person: str | None = None
        self._attend: str | int | None = None
        self._tour_centre: Vec3 | None = None

    # ------------------------------------------------------------------ targets

    def tracked(self) -> list[Person]:
        """Who the people source tracks now (empty without a source)."""
        if self.people is None:
            return []
        t = self.now() if self.now is not None else 0.0
        return list(self.people.people(t))

    def attend(self, person: str | int | None) -> None:
        """Look at ``person`` (a tracked id or a tour listener's index) whenever a listener
        is chosen, until ``attend(None)``: a listener who asked a question keeps the gaze.
        A person who is not there (not tracked, no such index) is ignored."""
        self._attend = person

    def _attended(self, tracked: list[Person]) -> tuple[Vec3, str | int] | None:
        who = self._attend
        if who is None:
            return None
        if isinstance(who, int) and not tracked and 0 <= who < len(self.tour.audience):
            return self.tour.audience[who], who
        for p in tracked:
            if p.id == str(who):
                return p.head, p.id
        return None

    def pick_listener(self) -> tuple[Vec3, str | int]:
        """A listener to look at and who it is: a tracked person's head and id, or (nobody
        tracked) a tour listener's position and index; another one than the last pick
        (or the attended person, see :meth:`attend`)."""
        if self.people is not None or self._attend is not None:  # else nobody to ask about
            tracked = self.tracked()
            attended = self._attended(tracked)
            if attended is not None:
                if isinstance(attended[1], int):
                    self._last_listener = attended[1]
                else:
                    self._last_person = attended[1]
                return attended
            person = choose_person(tracked, self._last_person, self.rng)
            if person is not None:
                self._last_person = person.id
                return person.head, person.id
        audience = self._audience
        # every index but the last pick's (a list without a comprehension's frame)
        choices = list(range(len(audience)))
        last = self._last_listener
        if last is not None and 0 <= last < len(choices):
            del choices[last]
        if not choices:
            choices = [0]
        pick = self.rng.choice(choices)
        self._last_listener = pick
        return audience[pick], pick

    def listener(self) -> Vec3:
        """A random listener's head position, another one than the previous pick."""
        return self.pick_listener()[0]

    def audience_centre(self) -> Vec3:
        """The tracked group's centre, else the tour audience's centre."""
        if self.people is None:  # nobody tracked: the tour's, worked out once (a tour is frozen)
            if self._tour_centre is None:
                self._tour_centre = self.tour.audience_centre
            return self._tour_centre
        centre = group_centre(self.tracked())
        return centre if centre is not None else self.tour.audience_centre

    def resolve_look(self, target: str) -> tuple[Vec3, str | int | None]:
        """Where a look (or point) at ``target`` goes, and the person it is, if any."""
        if target == "listener":
            return self.pick_listener()
        return self.look_target(target), None

    def exhibit_position(self, exhibit_id: str) -> Vec3:
        known = self._positions.get(exhibit_id)
        if known is not None:
            return known
        exhibit = self.tour.exhibit(exhibit_id)
        if exhibit is None:
            raise ScenarioError(
                f"tour '{self.tour.name}': no exhibit '{exhibit_id}'; it has "
                f"{list(self.tour.exhibit_ids)}; fix the tag or add the exhibit to the tour file"
            )
        self._positions[exhibit_id] = exhibit.position
        return exhibit.position

    def look_target(self, target: str) -> Vec3:
        if target == "audience":
            return self.audience_centre()
        if target == "listener":
            return self.listener()
        if "," in target:  # only "x,y,z" is a point (the Look validates it): no model per exhibit
            xyz = Look(target=target).point
            if xyz is not None:
                return xyz
        return self.exhibit_position(target)

    def turn_angle(self, target: str) -> float:
        if target == "audience":
            return self.tour.bearing_deg(self.audience_centre())
        try:
            return float(target)
        except ValueError:
            return self.tour.bearing_deg(self.exhibit_position(target))

    def in_place(self, action: Action, tolerance_deg: float = 5.0) -> bool:
        """Whether a re-sent default would change nothing: a turn already faces its target
        (within ``tolerance_deg``; the tracked group may have moved); anything else: yes."""
        if isinstance(action, Turn):
            change = wrap_deg(self.turn_angle(action.target) - self.heading_deg)
            return abs(change) <= tolerance_deg
        return True

    def turn_duration(self, angle: float) -> float:
        spec = self.profile.tags["turn"]
        speed = spec.speed_deg_s or 60.0
        change = abs(wrap_deg(angle - self.heading_deg))
        return max(spec.min_duration or 0.0, change / speed)

    # ------------------------------------------------------------------ commands

    def duration(self, action: Action, agent: str) -> float:
        """The catalog duration of an action (a turn: from the current heading)."""
        tags = self._tags
        kind = action.type  # the discriminator: cheaper than isinstance on a pydantic model
        if kind not in _CATALOG_KINDS:  # (most actions are: one test, then the catalog)
            if kind == "anim":
                anim: Anim = action  # type: ignore[assignment]
                return self.profile.animation_duration(agent, anim.name) * anim.times
            if kind == "turn":
                turn: Turn = action  # type: ignore[assignment]
                return self.turn_duration(self.turn_angle(turn.target))
            if kind == "point":
                return tags["exh"].point_duration or 2.5 if "exh" in tags else 2.5
            if kind == "pause":
                pause: Pause = action  # type: ignore[assignment]
                return pause.seconds
        spec = tags.get(kind)
        seconds = spec.duration if spec is not None else None
        return 0.0 if seconds is None else seconds

    def build(
        self,
        action_id: str,
        action: Action,
        *,
        agent: str | None = None,
        duration: float | None = None,
        resources: tuple[str, ...] | None = None,
    ) -> Command:
        """The command for ``action``; ``duration`` overrides the catalog's (defaults)."""
        name = agent if agent is not None else action_agent(action, self.profile)
        res = (
            resources
            if resources is not None
            else tuple(sorted(self.profile.subtree_resources[name]))
        )
        dur = self.duration(action, name) if duration is None else duration
        # dispatched on the tag type: isinstance on a pydantic model is an ABC check
        kind = action.type
        if kind in _FIXED_KINDS:  # facial, brows, eyes: one name, nothing to resolve
            value = action.params()[0]
            return _command(action_id, name, kind, value, 1, None, None, dur, res, None)
        if kind == "anim":
            anim: Anim = action  # type: ignore[assignment]
            return _command(
                action_id, name, kind, anim.name, anim.times, None, None, dur, res, None
            )
        if kind == "pose":
            pose: Pose = action  # type: ignore[assignment]
            return _command(action_id, name, kind, pose.name, 1, None, None, dur, res, None)
        if kind == "look" or kind == "point":
            aimed: Look | Point = action  # type: ignore[assignment]
            aim = aimed.target
            target, person = self.resolve_look(aim)
            return _command(action_id, name, kind, aim, 1, target, None, dur, res, person)
        if kind == "turn":
            turn: Turn = action  # type: ignore[assignment]
            angle = self.turn_angle(turn.target)
            self.heading_deg = wrap_deg(angle)
            return _command(action_id, name, kind, turn.target, 1, None, angle, dur, res, None)
        raise ScenarioError(
            f"control: {action.render()} is not a command for one agent "
            f"({'a composite of the android' if isinstance(action, Exh) else 'speech only'}); "
            "request it through the dispatcher"
        )


_CommandTwin = slots_twin(Command)  # see mentorguide._twin


def _command(
    action_id: str,
    agent: str,
    kind: str,
    name: str | None,
    times: int,
    target: Vec3 | None,
    angle_deg: float | None,
    duration: float,
    resources: tuple[str, ...],
    person: str | int | None,
) -> Command:
    """``Command(...)`` with every field given in order, filled by plain stores into its
    slots twin that then becomes a Command: a frozen dataclass's ``__init__`` goes through
    ``object.__setattr__`` per field, three times as slow (one command per started
    action; a test checks both build equal commands)."""
    command = _CommandTwin()
    command.action_id = action_id
    command.agent = agent
    command.kind = kind
    command.name = name
    command.times = times
    command.target = target
    command.angle_deg = angle_deg
    command.duration = duration
    command.resources = resources
    command.person = person
    command.__class__ = Command
    return command  # type: ignore[no-any-return]


_NAMED_AGENT_KINDS = frozenset({"pose", "anim", "point"})
"""Tag types that name their agent."""
_CATALOG_KINDS = frozenset({"pose", "facial", "brows", "eyes", "look"})
"""Tag types whose duration is the catalog's, whatever the action says."""
_FIXED_KINDS = frozenset({"facial", "brows", "eyes"})


def build_command(
    action_id: str,
    action: Action,
    profile: Profile,
    tour: Tour | None = None,
    *,
    builder: CommandBuilder | None = None,
    duration: float | None = None,
) -> Command:
    """One-shot :meth:`CommandBuilder.build`; pass ``builder`` to keep listener and heading
    state across calls (the forest and the baseline do)."""
    b = builder if builder is not None else CommandBuilder(profile, tour)
    return b.build(action_id, action, duration=duration)


def exhibit_plan(
    profile: Profile, tour: Tour, exhibit_id: str, audience_centre: Vec3 | None = None
) -> tuple[float, str, str]:
    """Geometry of ``<exh:ID>`` (SPEC §4 rule 4): the carriage heading halfway between the
    audience centre (``audience_centre``, default the tour's) and the exhibit, the
    preferred pointing arm (the one on the exhibit's side of that heading, a tie goes
    right) and the mirror arm."""
    exhibit = tour.exhibit(exhibit_id)
    if exhibit is None:
        raise ScenarioError(
            f"tour '{tour.name}': no exhibit '{exhibit_id}'; it has {list(tour.exhibit_ids)}"
        )
    centre = audience_centre if audience_centre is not None else tour.audience_centre
    audience = tour.bearing_deg(centre)
    target = tour.bearing_deg(exhibit.position)
    heading = wrap_deg(audience + wrap_deg(target - audience) / 2.0)
    arms = profile.tags["exh"].pointing_arms
    right, left = arms.get("right", "right_arm"), arms.get("left", "left_arm")
    side = wrap_deg(target - heading)
    return (heading, left, right) if side > 0 else (heading, right, left)
