"""The VLM side of ``aas-plan segment``: ``--segmenter vlm`` (the paper's Stage II) or
``vlm+state`` (its cut, each boundary moved to where the replayed states put it), the client
(``--vlm``, `aas_plan.vlm.vlm_client`), the keyframes it is shown, ``--dry-run``, and what a run
spent, written beside the segmentations (``SEG.vlm.json``)."""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

from aas_plan._files import write_text_atomic
from aas_plan.cli.common import _flags, print_err
from aas_plan.cli.types import positive

SEGMENTERS = ("state", "vlm", "vlm+state")

VLM_FLAGS = _flags(
    (
        ("--segmenter",),
        {
            "choices": SEGMENTERS,
            "default": "state",
            "help": "state: from the replayed states (default); vlm: ask a VLM (--vlm); vlm+state: the"
            " VLM's cut, each boundary moved to where the states put it",
        },
    ),
    (("--vlm",), {"metavar": "PROVIDER:MODEL", "help": "gemini:gemini-2.5-pro or openai:MODEL (any server)"}),
    (
        ("--vlm-base-url",),
        {"metavar": "URL", "help": "an OpenAI-compatible server (vLLM, Ollama …) or a proxy"},
    ),
    (("--vlm-cache",), {"metavar": "DIR", "help": "the reply cache (default: the user's cache folder)"}),
    (("--no-vlm-cache",), {"action": "store_true", "help": "ask again, keep nothing"}),
    (("--vlm-timeout",), {"type": float, "default": 120.0, "metavar": "S", "help": "per request (s)"}),
    (("--keyframes",), {"type": positive, "default": 16, "metavar": "N", "help": "frames shown (16)"}),
    (("--frame-size",), {"type": positive, "default": 256, "metavar": "PX", "help": "longer side (256)"}),
    (("--frame-format",), {"choices": ("jpeg", "png"), "default": "jpeg", "help": "jpeg (default) or png"}),
    (("--contact-sheet",), {"type": int, "default": 0, "metavar": "N", "help": "tile N frames an image"}),
    (("--camera",), {"choices": ("agentview", "eye_in_hand"), "default": "agentview", "help": "agentview"}),
    (("--dry-run",), {"action": "store_true", "help": "say what would be sent (requests, images, tokens)"}),
    (
        ("--vlm-concurrency",),
        {"type": positive, "default": 4, "metavar": "N", "help": "requests at once (4)"},
    ),
)


def settings(args: argparse.Namespace) -> dict[str, Any]:
    """The VLM flags as picklable settings: the client's, the keyframes' and the images'."""
    client: dict[str, Any] = {"base_url": args.vlm_base_url, "timeout": args.vlm_timeout}
    if args.no_vlm_cache:
        client["cache"] = None
    elif args.vlm_cache:
        client["cache"] = args.vlm_cache  # else the user's cache folder (`default_cache_dir`)
    frames = {"camera": args.camera, "size": args.frame_size, "format": args.frame_format}
    frames["sheet"] = args.contact_sheet
    return {
        "vlm": args.vlm,
        "segmenter": args.segmenter,
        "keyframes": args.keyframes,
        "client": client,
        "frames": frames,
        "concurrency": args.vlm_concurrency,
    }


def vlm_segmenter(durations: Any, settings: dict[str, Any], client: Any = None) -> Any:
    """The `VLMSegmenter` the settings describe, asking ``client`` (default: the one they name)."""
    from functools import partial

    from aas_plan.segments.vlm import VLMSegmenter
    from aas_plan.vlm import vlm_client
    from aas_plan.vlm.frames import FrameOptions, with_images

    client = client or vlm_client(settings["vlm"], **settings["client"])
    images = partial(with_images, options=FrameOptions(**settings["frames"]))
    return VLMSegmenter(client, durations=durations, keyframe_budget=settings["keyframes"], images=images)


def segmenter(args: argparse.Namespace) -> tuple[Any, Any]:
    """The `VLMSegmenter` and its client, as the flags say."""
    asker = vlm_segmenter(None, settings(args))
    return asker, asker.client


def _unsent(messages: list[Any]) -> str:
    raise AssertionError("a dry run sends nothing")


def dry_run(args: argparse.Namespace, demos: Any, ids: list[str], scene: Any, plan: Any) -> int:
    """Print what a run would send (the prompt `VLMSegmenter.prompt` makes), per demo and in
    all; sends nothing."""
    from aas_plan.errors import EXIT_OK
    from aas_plan.vlm.cost import Estimate, estimate

    provider = args.vlm.partition(":")[0]
    asker = vlm_segmenter(None, settings(args), client=_unsent)
    total = Estimate()
    rows = []
    for demo_id in ids:
        one = estimate(asker.prompt(demos[demo_id], scene, plan), provider)
        total = total + one
        rows.append({"demo": demo_id, **one.__dict__, "tokens": one.tokens})
    said = {"vlm": args.vlm, "demos": rows, "requests": total.requests, "images": total.images}
    said.update(tokens=total.tokens, at_most_requests=total.requests * 3)  # VLMSegmenter re-asks twice
    if args.json:
        print(json.dumps(said, indent=2))
    else:
        print(
            f"{args.vlm}: {total.requests} request(s) (at most {total.requests * 3} with re-prompts),"
            f" {total.images} image(s), about {total.tokens} input tokens"
            f" ({total.text_tokens} text, {total.image_tokens} images); nothing sent"
        )
    return EXIT_OK


def record(args: argparse.Namespace, client: Any, per_demo: dict[str, Any]) -> None:
    """What the run spent and what the VLM said, beside ``-o SEG.json`` as ``SEG.vlm.json``
    (never the key), and one line on stderr."""
    totals = client.totals()
    print_err(
        f"{args.vlm}: {totals['requests']} request(s) sent, {totals['cache_hits']} from the cache,"
        f" {totals['prompt_tokens']} + {totals['completion_tokens']} tokens"
    )
    if args.output:
        out = Path(args.output)
        data = {"vlm": args.vlm, "host": client.host, "segmenter": args.segmenter, "totals": totals}
        data["demos"] = per_demo
        write_text_atomic(out.with_name(out.stem + ".vlm.json"), json.dumps(data, indent=2) + "\n")


def _asking(asker: Any, segmenter: str, concurrency: int) -> Any:
    """``asker`` (a `VLMSegmenter`) asking about many demos at once (`Asking`), its cut moved to
    the states' for ``vlm+state``."""
    from aas_plan.vlm.asking import Asking

    return Asking(asker, then_states=segmenter == "vlm+state", concurrency=concurrency)


def make_segmenter(durations: Any, settings: dict[str, Any]) -> Any:
    """A VLM segmenter from picklable settings, in a worker: what ``batch --segmenter vlm`` runs
    instead of the state segmenter (`Asking`: a file's demos asked at once, what each spent kept)."""
    asker = vlm_segmenter(durations, settings)
    return _asking(asker, settings["segmenter"], settings["concurrency"])


def maker(args: argparse.Namespace) -> Any:
    """`make_segmenter` bound to the flags (None for the state segmenter), for `run_batch`."""
    from functools import partial

    return None if args.segmenter == "state" else partial(make_segmenter, settings=settings(args))


def run(
    args: argparse.Namespace, asker: Any, demos: Any, ids: list[str], scene: Any, found: Any
) -> dict[str, tuple[Any, dict[str, object]]]:
    """Each demo's VLM segmentation (``vlm+state``: moved to the states') and what it spent and
    said (`aas_plan.vlm.asking.Asking`: ``--vlm-concurrency`` requests at once)."""
    asking = _asking(asker, args.segmenter, args.vlm_concurrency)
    asking.prefetch([demos[i] for i in ids], scene, found)
    return {i: (asking.segment(demos[i], scene, found), asking.said[i]) for i in ids}
