"""``mentorguide generate DESCRIPTION_OR_EXHIBIT_DIR``: write an exhibit's scenario.

The argument is a corpus exhibit folder (``meta.toml``, ``description.txt``, and the
hand-written ``scenario.txt`` used as the base fallback), a description file, or the
description text itself. ``--llm offline`` (the default) needs no network; ``--llm
openai`` talks to any OpenAI-compatible endpoint (``--base-url``, ``--model``; the key
comes from the environment variable named by ``--api-key-env`` and is never printed).

Progress lines go to stderr, one per stage; the scenario goes to stdout; where it was
saved goes to stderr. Exit code 0 when a scenario was generated, 3 when the LLM failed and
a fallback scenario was printed instead (the message says which and why), 2 on bad input.
"""

from __future__ import annotations

import argparse
import asyncio
import contextlib
import os
import sys
from pathlib import Path
from typing import Any

from pydantic import ValidationError

from mentorguide._files import (
    MAX_SCENARIO_BYTES,
    check_regular_file,
    decode_utf8,
    read_text_file,
)
from mentorguide._secrets import scrub
from mentorguide.cli._common import (
    add_llm_args,
    add_profile_args,
    fail,
    llm_client,
    llm_url_refusal,
    scenario_tour,
)
from mentorguide.errors import MentorguideError, ProfileError
from mentorguide.generation.fallback import GenerationOutcome, generate_or_fallback
from mentorguide.generation.llm import (
    OpenAIChatClient,
)
from mentorguide.generation.prompts import PromptSet
from mentorguide.generation.store import ScenarioStore
from mentorguide.profile import Profile, load_profile
from mentorguide.profile.loader import parse_toml
from mentorguide.tour import CorpusExhibit, Exhibit, GenerationParams, Tour, load_corpus, load_tour

__all__ = ["EXIT_FALLBACK", "register", "resolve_source"]

EXIT_FALLBACK = 3
"""Exit code when the LLM failed and a fallback scenario was printed."""


def register(subparsers: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    parser = subparsers.add_parser(
        "generate",
        help="generate an exhibit's scenario (offline or with an LLM)",
        description=(
            "Two-stage scenario generation (narrative, then action tags), validated against "
            "the robot profile. With --llm openai and the endpoint down, prints the stored "
            "scenario closest in parameters, else the exhibit's base scenario (exit 3). "
            "Reference: docs/generation.md."
        ),
    )
    parser.add_argument(
        "source",
        metavar="DESCRIPTION_OR_EXHIBIT_DIR",
        help="an exhibit folder (meta.toml, description.txt), a description file, or the text",
    )
    parser.add_argument("--length", type=int, default=None, help="narrative length in characters")
    parser.add_argument("--style", choices=("formal", "humorous"), default=None)
    parser.add_argument(
        "--audience",
        choices=("schoolchildren", "adults", "specialists"),
        default=None,
        help="adults = adults without a technical background",
    )
    parser.add_argument("--language", choices=("en", "ru"), default=None)
    parser.add_argument(
        "--llm", choices=("offline", "openai"), default="offline", help="default: offline"
    )
    add_llm_args(parser)
    parser.add_argument("--stream", action="store_true", help="stream the LLM's answers")
    parser.add_argument("--repair-rounds", type=int, default=2, help="LLM repair rounds (2)")
    parser.add_argument(
        "--max-conflicts",
        type=int,
        default=0,
        metavar="N",
        help="predicted conflicts (tags a run would ignore, delay or interrupt) the scenario "
        "may keep; more go back to the LLM, then are repaired locally (default 0)",
    )
    parser.add_argument(
        "--format",
        choices=("multiagent", "baseline"),
        default="multiagent",
        help="baseline: the paper's baseline annotation stage (exactly one emotion tag and "
        "one other action tag per sentence, default behaviours as explicit tags)",
    )
    parser.add_argument("--store", type=Path, default=None, help="scenario store folder")
    parser.add_argument("--exhibit", default=None, help="exhibit id (for a description text)")
    parser.add_argument("--title", default=None, help="exhibit title (for a description text)")
    parser.add_argument(
        "--location", default=None, help="where the tour is (default: the tour's name)"
    )
    parser.add_argument("--prompts", type=Path, default=None, help="folder of prompt files")
    add_profile_args(parser)
    parser.set_defaults(func=_run)


def _exhibit_from_folder(folder: Path) -> tuple[CorpusExhibit, Tour | None]:
    """An exhibit folder: through its corpus when the parent has a tour.toml."""
    meta_path = folder / "meta.toml"
    if (folder.parent / "tour.toml").is_file():
        corpus = load_corpus(folder.parent)
        meta_id = _read_meta(meta_path).get("id", folder.name)
        return corpus.get(str(meta_id)), corpus.tour
    meta = _read_meta(meta_path)
    gen = dict(meta.pop("generation", {}))
    gen.setdefault("language", meta.get("language", "en"))
    meta.setdefault("position", (1.5, 0.0, 1.0))
    meta.setdefault("id", folder.name)

    def text(name: str) -> str | None:
        f = folder / name
        if not f.is_file():
            return None
        return decode_utf8(f.read_bytes(), str(f), what="text file", error=ProfileError)

    try:
        checked = Exhibit.model_validate(meta)
    except ValidationError as exc:
        first = exc.errors()[0]
        key = ".".join(str(p) for p in first["loc"])
        raise ProfileError(f"{meta_path}: key '{key}': {first['msg']}") from exc
    exhibit = CorpusExhibit(
        exhibit=checked,
        folder=folder,
        description=text("description.txt") or "",
        scenario=text("scenario.txt"),
        generation=GenerationParams.model_validate(gen),
    )
    return exhibit, None


def _read_meta(path: Path) -> dict[str, Any]:
    check_regular_file(path, what="meta.toml file", error=ProfileError)
    text = decode_utf8(path.read_bytes(), str(path), what="TOML file", error=ProfileError)
    return parse_toml(text, str(path))


def resolve_source(arg: str) -> tuple[CorpusExhibit | str, Tour | None]:
    """The CLI argument as a corpus exhibit (folder) or a description (file or text)."""
    path = Path(arg)
    if len(arg) < 4096 and path.exists() and not path.is_dir():
        # a pipe, a device or a socket is said so (and never opened: a FIFO would block)
        check_regular_file(path, what="description file or exhibit folder", error=ProfileError)
    if len(arg) < 4096 and path.is_dir():
        if not (path / "meta.toml").is_file():
            raise ProfileError(
                f"{path}: not an exhibit folder (no meta.toml); give an exhibit folder, a "
                f"description file or the description text"
            )
        return _exhibit_from_folder(path)
    if len(arg) < 4096 and path.is_file():
        text = read_text_file(
            path,
            what="description file",
            error=ProfileError,
            max_bytes=MAX_SCENARIO_BYTES,
            bytes_option=None,
        )
        return text, None
    if _looks_like_a_path(arg):
        raise ProfileError(
            f"{arg}: no such exhibit folder or description file; check the path, or give "
            f"the description text itself"
        )
    return arg, None


def _looks_like_a_path(arg: str) -> bool:
    """One word with a folder separator or a text-file suffix: a mistyped path, not a text."""
    if not arg or any(c.isspace() for c in arg):
        return False
    return "/" in arg or arg.lower().endswith((".txt", ".md", ".toml"))


def _params(args: argparse.Namespace, source: CorpusExhibit | str) -> GenerationParams:
    base = source.generation if isinstance(source, CorpusExhibit) else GenerationParams()
    changes = {
        k: v
        for k, v in (
            ("length", args.length),
            ("style", args.style),
            ("audience", args.audience),
            ("language", args.language),
        )
        if v is not None
    }
    return GenerationParams.model_validate({**base.model_dump(), **changes})


def _progress(line: str) -> None:
    if line.startswith("fallback: "):
        return  # said once, as the closing warning (with the exit code that goes with it)
    print(f"· {scrub(line)}", file=sys.stderr, flush=True)


def _run(args: argparse.Namespace) -> int:
    refused = llm_url_refusal(args) if args.llm == "openai" else None
    if refused is not None:
        return fail(refused)
    try:
        source, corpus_tour = resolve_source(args.source)
        profile = load_profile(args.profile)
        # the tour play checks against (--tour, the source's corpus, else the bundled one),
        # so that a generated scenario's exhibit tags are ones play accepts
        tour = load_tour(args.tour) if args.tour else corpus_tour
        if args.length is not None and args.length <= 0:
            raise ProfileError(f"--length: must be > 0 characters (got {args.length})")
        if args.max_conflicts < 0:
            raise ProfileError(f"--max-conflicts: must be >= 0 (got {args.max_conflicts})")
        params = _params(args, source)
        prompts = PromptSet.load(params.language, args.prompts)
        if tour is None:
            tour = scenario_tour(args)
            if args.location is None:  # the bundled tour is where it plays, not the topic
                args.location = prompts.words["default_location"]
    except (MentorguideError, OSError, ValueError) as exc:
        if isinstance(exc, MentorguideError | OSError):
            return fail(exc)
        print(f"mentorguide: error: {exc}", file=sys.stderr)
        return 2
    store = ScenarioStore(args.store) if args.store is not None else None
    try:
        outcome = asyncio.run(_generate(args, source, params, profile, tour, prompts, store))
    except (MentorguideError, OSError) as exc:
        return fail(exc)
    print(outcome.text)
    if outcome.source == "generated":
        if outcome.saved is not None:
            print(f"saved: {outcome.saved.path}", file=sys.stderr)
        else:
            print("not saved (give --store DIR to keep it)", file=sys.stderr)
        for note in outcome.result.notes if outcome.result is not None else ():
            print(f"note: {scrub(note)}", file=sys.stderr)
        return 0
    print(f"mentorguide: warning: {scrub(outcome.reason)}", file=sys.stderr)
    return EXIT_FALLBACK


async def _generate(
    args: argparse.Namespace,
    source: CorpusExhibit | str,
    params: GenerationParams,
    profile: Profile,
    tour: Tour | None,
    prompts: PromptSet,
    store: ScenarioStore | None,
) -> GenerationOutcome:
    async with contextlib.AsyncExitStack() as stack:
        client: OpenAIChatClient | None = None
        if args.llm == "openai":
            if not os.environ.get(args.api_key_env) and "api.openai.com" in args.base_url:
                _progress(f"note: {args.api_key_env} is not set; api.openai.com will refuse")
            client = await stack.enter_async_context(llm_client(args, stream=args.stream))
            _progress(f"llm: {client!r}")
        return await generate_or_fallback(
            source,
            params,
            client=client,
            profile=profile,
            tour=tour,
            store=store,
            exhibit_id=args.exhibit,
            title=args.title,
            location=args.location,
            prompts=prompts,
            max_repair_rounds=args.repair_rounds,
            progress=_progress,
            max_conflicts=args.max_conflicts,
            format=args.format,
        )
