"""An ELAN annotation document (EAF 3.0, milliseconds), written as plain XML.

Tiers, for coding a session next to its video:

- ``words``: every spoken word; ``pauses``: the silences speech planned;
- one tier per agent (``right_arm``, ``head``, ``android``…) with one annotation per
  executed action: its tag (``(default)``/``(background)``/``(stop)`` when a tag did not
  send it), and under it a ``<agent> outcome`` tier (``complete``, ``cancel by a12``,
  ``fail: …``, ``unfinished``);
- ``ignored`` (each ignored request, its tag and reason) and ``delayed`` (from the delay
  to when the action started);
- for tours: ``exhibits`` (presented / skipped / failed), ``navigation``, ``operator``
  and ``paused``; for listeners' questions (SPEC §11): ``questions`` (asked → the answer's
  first word) and ``answers`` (its text).

ELAN keeps annotations of one tier apart, so when two would overlap (two ignored tags at
one instant) the second goes to a tier of the same name with ``#2``. An annotation lasts
at least 1 ms; one that marks an instant (an ignored tag, an operator command) lasts
``INSTANT_MS``.
"""

from __future__ import annotations

import mimetypes
import xml.etree.ElementTree as ET
from collections.abc import Iterable
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path

from mentorguide.export import atomic_output
from mentorguide.export.model import ActionInterval, Recording

__all__ = ["INSTANT_MS", "EafAnnotation", "eaf_tiers", "ms", "write_eaf"]

INSTANT_MS = 300
"""How long an annotation of an instant lasts, in milliseconds."""


def ms(t: float) -> int:
    """Trace seconds as ELAN milliseconds."""
    return max(0, round(t * 1000))


@dataclass(frozen=True, slots=True)
class EafAnnotation:
    start: int
    end: int
    value: str
    child: str | None = None
    """The value of the annotation on the tier's dependent outcome tier."""


def _source(i: ActionInterval) -> str:
    return "" if i.source == "scenario" else f" ({i.source})"


def _outcome(i: ActionInterval) -> str:
    if i.outcome == "cancel" and i.by:
        return f"cancel by {i.by}"
    if i.outcome == "fail" and i.reason:
        return f"fail: {i.reason}"
    return i.outcome


def _span(start: float, end: float | None = None) -> tuple[int, int]:
    a = ms(start)
    b = ms(end) if end is not None else a + INSTANT_MS
    return a, max(b, a + 1)


def eaf_tiers(recording: Recording) -> dict[str, list[EafAnnotation]]:
    """Every tier's annotations (before lanes split overlaps), tiers in display order."""
    tiers: dict[str, list[EafAnnotation]] = {"words": [], "pauses": []}
    for w in recording.words:
        a, b = _span(w.t, w.end)
        tiers["words"].append(EafAnnotation(a, b, w.text))
    for m in recording.marks:
        if m.kind == "pause":
            a, b = _span(m.t, m.end)
            tiers["pauses"].append(EafAnnotation(a, b, m.label))
    for agent in recording.agents:
        tiers[agent] = []
    for i in recording.intervals:
        a, b = _span(i.start, i.end)
        tiers[i.agent].append(EafAnnotation(a, b, i.action + _source(i), _outcome(i)))
    tiers["ignored"] = []
    tiers["delayed"] = []
    for d in recording.decisions:
        if d.kind == "ignore":
            a, b = _span(d.t)
            reason = f": {d.reason}" if d.reason else ""
            tiers["ignored"].append(EafAnnotation(a, b, f"{d.action}{reason}"))
        elif d.kind == "delay":
            a, b = _span(d.t, d.until)
            tiers["delayed"].append(
                EafAnnotation(a, b, f"{d.action} waits for {d.waits_for or '?'}")
            )
    names = {
        "exhibit": "exhibits",
        "nav": "navigation",
        "operator": "operator",
        "pause": "paused",
        "question": "questions",
        "answer": "answers",
    }
    for span in recording.spans:
        tier = tiers.setdefault(names.get(span.kind, span.kind), [])
        a, b = _span(span.start, span.end if span.end > span.start else None)
        label = (
            recording.room.titles.get(span.label, span.label)
            if span.kind == "exhibit"
            else span.label
        )
        value = label if span.kind in ("operator", "answer") else f"{label}: {span.outcome}"
        if span.reason:
            value += f" ({span.reason})"
        tier.append(EafAnnotation(a, b, value))
    return tiers


def _lanes(annotations: Iterable[EafAnnotation]) -> list[list[EafAnnotation]]:
    """Split overlapping annotations into as few non-overlapping lanes as needed."""
    lanes: list[list[EafAnnotation]] = []
    for ann in sorted(annotations, key=lambda a: (a.start, a.end)):
        for lane in lanes:
            if lane[-1].end <= ann.start:
                lane.append(ann)
                break
        else:
            lanes.append([ann])
    return lanes or [[]]


def write_eaf(recording: Recording, out: Path, *, media: str | Path | None = None) -> Path:
    """Write ``recording`` as an EAF 3.0 document at ``out`` (atomically)."""
    root = ET.Element(
        "ANNOTATION_DOCUMENT",
        {
            "AUTHOR": "mentorguide",
            "DATE": datetime.now(UTC).isoformat(timespec="seconds"),
            "FORMAT": "3.0",
            "VERSION": "3.0",
            "xmlns:xsi": "http://www.w3.org/2001/XMLSchema-instance",
            "xsi:noNamespaceSchemaLocation": "http://www.mpi.nl/tools/elan/EAFv3.0.xsd",
        },
    )
    header = ET.SubElement(root, "HEADER", {"MEDIA_FILE": "", "TIME_UNITS": "milliseconds"})
    if media is not None:
        path = Path(media).resolve()
        mime = mimetypes.guess_type(path.name)[0] or "video/mp4"
        try:
            relative = "./" + str(path.relative_to(out.resolve().parent))
        except ValueError:
            relative = str(path)
        ET.SubElement(
            header,
            "MEDIA_DESCRIPTOR",
            {"MEDIA_URL": path.as_uri(), "MIME_TYPE": mime, "RELATIVE_MEDIA_URL": relative},
        )
    time_order = ET.SubElement(root, "TIME_ORDER")
    slots: dict[int, str] = {}

    def slot(value: int) -> str:
        if value not in slots:
            slots[value] = f"ts{len(slots) + 1}"
        return slots[value]

    tiers: list[ET.Element] = []
    count = 0
    for name, tier_annotations in eaf_tiers(recording).items():
        has_child = any(a.child is not None for a in tier_annotations)
        for n, lane in enumerate(_lanes(tier_annotations), start=1):
            tier_id = name if n == 1 else f"{name} #{n}"
            tier = ET.Element("TIER", {"LINGUISTIC_TYPE_REF": "default-lt", "TIER_ID": tier_id})
            child = None
            if has_child:
                child = ET.Element(
                    "TIER",
                    {
                        "LINGUISTIC_TYPE_REF": "outcome-lt",
                        "PARENT_REF": tier_id,
                        "TIER_ID": f"{tier_id} outcome",
                    },
                )
            for ann in lane:
                count += 1
                aid = f"a{count}"
                box = ET.SubElement(ET.SubElement(tier, "ANNOTATION"), "ALIGNABLE_ANNOTATION")
                box.set("ANNOTATION_ID", aid)
                box.set("TIME_SLOT_REF1", slot(ann.start))
                box.set("TIME_SLOT_REF2", slot(ann.end))
                ET.SubElement(box, "ANNOTATION_VALUE").text = ann.value
                if child is not None and ann.child is not None:
                    count += 1
                    ref = ET.SubElement(ET.SubElement(child, "ANNOTATION"), "REF_ANNOTATION")
                    ref.set("ANNOTATION_ID", f"a{count}")
                    ref.set("ANNOTATION_REF", aid)
                    ET.SubElement(ref, "ANNOTATION_VALUE").text = ann.child
            tiers.append(tier)
            if child is not None:
                tiers.append(child)
    ET.SubElement(header, "PROPERTY", {"NAME": "lastUsedAnnotationId"}).text = str(count)
    for value, sid in sorted(slots.items()):
        ET.SubElement(time_order, "TIME_SLOT", {"TIME_SLOT_ID": sid, "TIME_VALUE": str(value)})
    root.extend(tiers)
    ET.SubElement(
        root,
        "LINGUISTIC_TYPE",
        {
            "GRAPHIC_REFERENCES": "false",
            "LINGUISTIC_TYPE_ID": "default-lt",
            "TIME_ALIGNABLE": "true",
        },
    )
    ET.SubElement(
        root,
        "LINGUISTIC_TYPE",
        {
            "CONSTRAINTS": "Symbolic_Association",
            "GRAPHIC_REFERENCES": "false",
            "LINGUISTIC_TYPE_ID": "outcome-lt",
            "TIME_ALIGNABLE": "false",
        },
    )
    for stereotype, text in (
        (
            "Time_Subdivision",
            "Time subdivision of parent annotation's time interval, no time gaps allowed within this interval",
        ),
        (
            "Symbolic_Subdivision",
            "Symbolic subdivision of a parent annotation. Annotations refering to the same parent are ordered",
        ),
        ("Symbolic_Association", "1-1 association with a parent annotation"),
        (
            "Included_In",
            "Time alignable annotations within the parent annotation's time interval, gaps are allowed",
        ),
    ):
        ET.SubElement(root, "CONSTRAINT", {"DESCRIPTION": text, "STEREOTYPE": stereotype})
    ET.indent(root)
    with atomic_output(out) as tmp:
        ET.ElementTree(root).write(tmp, encoding="UTF-8", xml_declaration=True)
    return out
