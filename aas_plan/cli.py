"""The ``aas-plan`` command line. Exit codes: 0 ok, 1 segmentation rejected, 2 bad input (file or
usage), 3 no plan, 4 an internal error (a bug: please report it)."""

from __future__ import annotations

import argparse
import json
import os
import re
import signal
import sys
import warnings
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from tqdm import tqdm

from aas_plan._files import write_text_atomic
from aas_plan.bddl import BDDLError, BDDLWarning, Scene, formula_atoms, load_bddl, parse_bddl
from aas_plan.domain import domain_text, to_pddl
from aas_plan.errors import AASError
from aas_plan.htn import LIBERO_HTN, to_hddl
from aas_plan.htn.hddl import hddl_domain_text
from aas_plan.options.execute import MAX_RECOVERIES
from aas_plan.planning import DEFAULT_TIME_LIMIT, NoPlan, PlannerError, decompose, plan
from aas_plan.schema import LIBERO_SCHEMA
from aas_plan.segments import (
    DurationModel,
    SegmentationError,
    compare,
    load_segmentations,
    mean_metrics,
    validate,
)
from aas_plan.segments.metrics import pair_by_demo
from aas_plan.segments.model import Segmentation
from aas_plan.sim import DemoFile, DemoFileError, Replay, SimError
from aas_plan.sim.verify import verify

EXIT_OK = 0
EXIT_REJECTED = 1
EXIT_BAD_INPUT = 2
EXIT_NO_PLAN = 3
EXIT_INTERNAL = 4


def _load(path: str, strict: bool) -> tuple[Scene | None, list[str]]:
    """Parse one file; returns the scene (None on error) and the messages to print."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", BDDLWarning)
        try:
            scene = load_bddl(path, strict=strict)
        except BDDLError as err:
            return None, [str(err)]
    notes = [str(w.message) for w in caught if issubclass(w.category, BDDLWarning)]
    return scene, notes


def summary(scene: Scene, path: str) -> str:
    """One line that says what a task holds."""
    goal = sum(1 for _ in formula_atoms(scene.goal))
    counts = ", ".join(
        f"{n} {what}{'' if n == 1 else 's'}"
        for n, what in (
            (len(scene.objects), "object"),
            (len(scene.fixtures), "fixture"),
            (len(scene.regions), "region"),
            (len(scene.init), "init atom"),
            (goal, "goal atom"),
        )
    )
    return f'{path}: {scene.problem}: {counts} — "{scene.language}"'


def _print_err(text: str) -> None:
    sys.stderr.write(text.encode("utf-8", "backslashreplace").decode("utf-8") + "\n")


# "FILE[:LINE[:COL]]: message": where an error message says what it is about
_LOCATED = re.compile(r"(?P<where>[^\s:'\"][^:\n]*?(?::\d+){0,2}): (?P<message>.*)", re.S)


def _error(err: object, about: str | None = None) -> None:
    """One error line in the one format, ``FILE[:LINE:COL]: error: MESSAGE``: the file the message
    starts with, else ``about`` (the file the command was reading), else the command
    (``aas-plan plan: error: …``, as argparse says it)."""
    text = str(err)
    found = _LOCATED.fullmatch(text)
    if found and found["message"].startswith("error:"):  # already so (a BDDLError)
        _print_err(text)
    elif found and ("/" in found["where"] or "." in found["where"]):
        _print_err(f"{found['where']}: error: {found['message']}")
    else:
        _print_err(f"{about or 'aas-plan ' + _NOTES.command}: error: {text}")


def cmd_parse(args: argparse.Namespace) -> int:
    """``aas-plan parse``: summaries, one scene as JSON, or a whole tree checked."""
    if args.check:
        root = Path(args.check)
        if not root.is_dir():
            _print_err(f"{root}: error: not a directory")
            return EXIT_BAD_INPUT
        files = sorted(str(p) for p in root.rglob("*.bddl"))
        failed = warned = 0
        for path in files:
            scene, notes = _load(path, args.strict)
            for note in notes:
                _NOTES.say(note)
            failed += scene is None
            warned += scene is not None and bool(notes)
        tail = f" ({warned} with warnings)" if warned else ""
        print(f"{len(files) - failed} ok{tail}, {failed} failed")
        return EXIT_BAD_INPUT if failed else EXIT_OK
    if not args.files:
        _print_err("aas-plan parse: error: give BDDL files, or --check DIR")
        return EXIT_BAD_INPUT
    if args.json and len(args.files) != 1:
        _print_err("aas-plan parse: error: --json takes exactly one file")
        return EXIT_BAD_INPUT
    status = EXIT_OK
    for path in args.files:
        scene, notes = _load(path, args.strict)
        for note in notes:
            _NOTES.say(note)
        if scene is None:
            status = EXIT_BAD_INPUT
        elif args.json:
            print(scene.model_dump_json(indent=2))
        else:
            print(summary(scene, path))
    return status


def _scene_or_exit(path: str, strict: bool = False) -> Scene | None:
    scene, notes = _load(path, strict)
    for note in notes:
        _NOTES.say(note)
    return scene


def _emit_json(data: object, output: str | None) -> None:
    """JSON to stdout, or written atomically to ``output`` (and say so)."""
    _emit(json.dumps(data, indent=2) + "\n", output)


def _emit(text: str, output: str | None) -> None:
    """Text to stdout, or written atomically to ``output`` (and say so)."""
    if output:
        write_text_atomic(output, text)
        print(f"wrote {output}")
    else:
        sys.stdout.write(text)


def cmd_domain(args: argparse.Namespace) -> int:
    """``aas-plan domain [--hddl]``: the PDDL (or HDDL) domain generated from the schema."""
    text = hddl_domain_text(LIBERO_HTN) if args.hddl else domain_text(LIBERO_SCHEMA)
    if args.output:
        write_text_atomic(args.output, text)
    else:
        sys.stdout.write(text)
    return EXIT_OK


def _write_texts(args: argparse.Namespace, suffix: str) -> int:
    """Write ``domain.<suffix>`` and ``problem.<suffix>`` for one task into ``args.output``."""
    scene = _scene_or_exit(args.file)
    if scene is None:
        return EXIT_BAD_INPUT
    try:
        domain, problem = to_hddl(scene) if suffix == "hddl" else to_pddl(scene)
    except ValueError as err:  # SceneError: a category the catalog lacks; or a goal with or/not
        _print_err(f"{args.file}: error: {err}")
        return EXIT_BAD_INPUT
    if not args.output:  # both to stdout, the domain first, each headed by a comment
        sys.stdout.write(f"; domain.{suffix}\n{domain}\n; problem.{suffix}\n{problem}")
        return EXIT_OK
    out = Path(args.output)
    for name, text in (("domain", domain), ("problem", problem)):
        write_text_atomic(out / f"{name}.{suffix}", text)
    print(f"wrote {out / f'domain.{suffix}'} and {out / f'problem.{suffix}'}")
    return EXIT_OK


def cmd_pddl(args: argparse.Namespace) -> int:
    """``aas-plan pddl FILE -o DIR``: domain.pddl and problem.pddl for one task."""
    return _write_texts(args, "pddl")


def cmd_hddl(args: argparse.Namespace) -> int:
    """``aas-plan hddl FILE -o DIR``: domain.hddl and problem.hddl for one task."""
    return _write_texts(args, "hddl")


def _print_tree(scene: Scene) -> int:
    tree = decompose(scene)
    if isinstance(tree, NoPlan):
        _print_err(f"{scene.source}: no plan: {tree.message}")
        return EXIT_NO_PLAN
    print(tree.render())
    return EXIT_OK if tree.plan.valid else EXIT_NO_PLAN


def cmd_plan(args: argparse.Namespace) -> int:
    """``aas-plan plan FILE``: numbered atomic steps with their language, or JSON."""
    scene = _scene_or_exit(args.file)
    if scene is None:
        return EXIT_BAD_INPUT
    if args.tree:
        if args.planner != "htn":
            _print_err("aas-plan plan: error: --tree needs --planner htn")
            return EXIT_BAD_INPUT
        return _print_tree(scene)
    try:
        result = plan(scene, planner=args.planner, time_limit=args.time_limit)
    except PlannerError as err:
        _error(err)
        return EXIT_BAD_INPUT
    if isinstance(result, NoPlan):
        _print_err(f"{args.file}: no plan: {result.message}")
        return EXIT_NO_PLAN
    form = "json" if args.json else args.format or ("json" if args.output else "text")
    if form == "text" and args.output:
        _print_err("aas-plan plan: error: -o writes --format json or pddl, not text")
        return EXIT_BAD_INPUT
    if form == "pddl":
        _emit(result.pddl_text(), args.output)
        return EXIT_OK if result.valid else EXIT_NO_PLAN
    if form == "json":
        _emit_json(result.to_json_dict(), args.output)
        return EXIT_OK
    steps = f"{len(result)} step{'' if len(result) == 1 else 's'}"
    print(
        f'{scene.problem}: "{scene.language}" ({result.planner}, {steps}, '
        f"{'valid' if result.valid else 'INVALID: ' + str(result.validation.reason)})"
    )
    for i, step in enumerate(result.steps, start=1):
        print(f"{i:3d}. {step}  — {step.text}")
    return EXIT_OK if result.valid else EXIT_NO_PLAN


def _plan_labels(path: str) -> list[tuple[str, tuple[str, ...]]]:
    """The step labels of a plan JSON (what ``aas-plan plan --json`` writes)."""
    try:
        data = json.loads(Path(path).read_text(encoding="utf-8"))
        return [(str(s["op"]), tuple(str(a) for a in s["args"])) for s in data["steps"]]
    except (OSError, UnicodeDecodeError, json.JSONDecodeError, KeyError, TypeError) as err:
        raise SegmentationError(f"{path}: not a plan JSON with steps [{{op, args}}]: {err}") from None


def cmd_validate(args: argparse.Namespace) -> int:
    """``aas-plan validate SEG.json --plan PLAN.json``: the Stage III report (exit 1: rejected)."""
    try:
        segmentations = load_segmentations(args.segmentation)
        labels = _plan_labels(args.plan)
    except SegmentationError as err:
        _error(err)
        return EXIT_BAD_INPUT
    reports = [validate(s, labels, task=args.task) for s in segmentations]
    if args.json:
        print(
            json.dumps(
                [
                    {"demo": r.demo, "accepted": r.accepted, "checks": [c.__dict__ for c in r.checks]}
                    for r in reports
                ],
                indent=2,
            )
        )
    else:
        print("\n".join(str(r) for r in reports))
    return EXIT_OK if all(r.accepted for r in reports) else EXIT_REJECTED


def cmd_metrics(args: argparse.Namespace) -> int:
    """``aas-plan metrics PRED.json GOLD.json``: the paper's metrics, means over demo pairs."""
    try:
        pairs = pair_by_demo(load_segmentations(args.pred), load_segmentations(args.gold))
    except (SegmentationError, ValueError) as err:
        _error(err)
        return EXIT_BAD_INPUT
    per_pair = [compare(p, g) for p, g in pairs]
    means = mean_metrics(per_pair)
    if args.json:
        print(json.dumps({**means, "pairs": len(per_pair)}, indent=2))
        return EXIT_OK
    names = {
        "seq_acc": "SeqAcc",
        "edit_sim": "EditSim",
        "cnt_ord": "Cnt/Ord",
        "iou": "IoU_idx",
        "mae_start": "MAE start",
        "mae_end": "MAE end",
        "mae_dur": "MAE duration",
    }
    print(f"{len(per_pair)} demo pair(s)")
    for key, label in names.items():
        print(f"  {label:<13} {means[key]:.4f}")
    return EXIT_OK


def _demo_scene(path: str, bddl: str | None, demo_file: DemoFile) -> Scene | None:
    """The scene of a demo file: ``--bddl`` if given, else the task the file records."""
    try:
        source, text = demo_file.task(bddl)
    except DemoFileError:
        _print_err(f"{path}: error: the file names no BDDL task (bddl_file_name); pass --bddl FILE")
        return None
    if text is None:
        return _scene_or_exit(source)
    try:
        return parse_bddl(text, source)
    except BDDLError as err:
        _print_err(str(err))
        return None


def _recorded_task(demo_file: DemoFile) -> str | None:
    """The task a demo file records (its stored BDDL's, else its file name's), None if none."""
    try:
        source, text = demo_file.task()
        return (parse_bddl(text, source) if text is not None else load_bddl(source)).task_name
    except (DemoFileError, BDDLError, OSError):
        return None


def cmd_verify(args: argparse.Namespace) -> int:
    """``aas-plan verify DEMO.hdf5 --segments SEG.json``: pre/postconditions on replayed states,
    for each segmentation in the file (one or a list, as ``segment --json`` writes)."""
    try:
        segmentations = load_segmentations(args.segments)
    except SegmentationError as err:
        _error(err, args.segments)
        return EXIT_BAD_INPUT
    if args.demo:
        segmentations = [s for s in segmentations if s.demo == args.demo] or segmentations[:1]
    reports = []
    try:
        with DemoFile(args.demo_file) as demos:
            scene = _demo_scene(args.demo_file, args.bddl, demos)
            if scene is None:
                return EXIT_BAD_INPUT
            for segmentation in segmentations:
                demo_id = args.demo or segmentation.demo
                if demo_id not in demos.demo_ids:
                    _print_err(
                        f"{args.segments}: error: {args.demo_file} has no demo {demo_id!r}"
                        f" (it has {', '.join(demos.demo_ids)})"
                    )
                    return EXIT_BAD_INPUT
                try:
                    reports.append(verify(demos[demo_id], segmentation, scene))
                except SegmentationError as err:
                    _error(err, args.segments)
                    return EXIT_BAD_INPUT
    except (DemoFileError, SimError) as err:
        _error(err)
        return EXIT_BAD_INPUT
    if args.json:  # a list, as segment --json writes
        print(json.dumps([json.loads(r.to_json()) for r in reports], indent=2))
    else:
        print("\n".join(r.table() for r in reports))
    return EXIT_OK if all(r.passed for r in reports) else EXIT_REJECTED


def cmd_atoms(args: argparse.Namespace) -> int:
    """``aas-plan atoms DEMO.hdf5 --frames 0,50,100``: the truth table of the scene's atoms."""
    try:
        frames = args.frames
        with DemoFile(args.demo_file) as demos:
            scene = _demo_scene(args.demo_file, args.bddl, demos)
            if scene is None:
                return EXIT_BAD_INPUT
            demo = demos[args.demo or demos.demo_ids[0]]
            frames = frames if frames is not None else [0, demo.T - 1]
            table = Replay.from_demo(demo, scene).atoms(frames)
    except (ValueError, DemoFileError, SimError, IndexError) as err:
        _error(err)
        return EXIT_BAD_INPUT
    if args.json:
        print(json.dumps(table.to_dict(), indent=2))
        return EXIT_OK
    width = max(len(" ".join(a)) for a in table.atoms) + 2
    print("atom".ljust(width) + " ".join(f"{f:>6}" for f in table.frames))
    for j, atom in enumerate(table.atoms):
        marks = " ".join(f"{'T' if v else '.':>6}" for v in table.values[:, j])
        print(f"({' '.join(atom)})".ljust(width) + marks)
    return EXIT_OK


_LIBERO_TASKS = "/libero/bddl_files/"  # where LIBERO keeps its own tasks (on any machine)


class _Notes:
    """What the CLI says besides its results: each note (a BDDL warning) once, none with -q, and
    the known quirks of LIBERO's own task files (``bowl_drainer_1`` regions LIBERO drops) only
    when asked for them (``aas-plan parse``)."""

    def __init__(self) -> None:
        self.quiet = False
        self.libero_quirks = False
        self.command = ""
        self.seen: set[str] = set()

    def say(self, text: str) -> None:
        quirk = _LIBERO_TASKS in text.split(":", 1)[0] and ": warning:" in text
        if not self.quiet and text not in self.seen and (self.libero_quirks or not quirk):
            self.seen.add(text)
            _print_err(text)

    def show_warning(self, message: Warning | str, category: type[Warning], *_: object, **__: object) -> None:
        """``warnings.showwarning`` for the CLI: a BDDL warning as one plain line, once."""
        self.say(str(message) if issubclass(category, BDDLWarning) else f"warning: {message}")


_NOTES = _Notes()


class _Progress:
    """A tqdm bar on stderr (``5/10 rollouts, 4 succeeded``), only on a terminal (never written
    into a log) and not with -q."""

    def __init__(self, total: int, noun: str, good: str) -> None:
        self.good, self.ok = good, 0
        self.bar = tqdm(
            total=total, unit=noun, file=sys.stderr, disable=_NOTES.quiet or not sys.stderr.isatty()
        )

    def step(self, good: int) -> None:
        """One more item done, bringing ``good`` good ones (a bool: it is good; demos of a task)."""
        self.ok += good
        self.bar.set_postfix_str(f"{self.ok} {self.good}", refresh=False)
        self.bar.update()
        if self.bar.n >= (self.bar.total or 0):
            self.bar.close()

    def close(self) -> None:
        """Done, whether or not every item came (some were done before, or an error stopped it)."""
        self.bar.close()

    def write(self, text: str) -> None:
        """A line that stays, above the bar."""
        tqdm.write(text, file=sys.stderr)


def _non_negative(text: str) -> int:
    """An argparse type: a whole number, zero or more."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number, got {text!r}") from None
    if value < 0:
        raise argparse.ArgumentTypeError(f"expected 0 or more, got {value}")
    return value


def _rollout_settings(args: argparse.Namespace) -> dict[str, Any]:
    """How ``generate`` runs each rollout, as the command line gave it (one task or a corpus)."""
    return {
        "seed": args.seed,
        "init": args.init,
        "images": args.images,
        "keep_failures": args.keep_failures,
        "max_recoveries": args.max_recoveries,
    }


def cmd_generate(args: argparse.Namespace) -> int:
    """``aas-plan generate FILE.bddl -n 10 -o OUT.hdf5``: scripted demos with known boundaries;
    with folders, several files or ``--suite``, a corpus (`cmd_generate_corpus`)."""
    if not args.tasks and not args.suites:
        _print_err("aas-plan generate: error: give a BDDL file, folders or files of tasks, or --suite NAME")
        return EXIT_BAD_INPUT
    folder_out = Path(args.output).is_dir() or args.output.endswith(("/", os.sep))
    if args.suites or len(args.tasks) > 1 or Path(args.tasks[0]).is_dir() or folder_out:
        return cmd_generate_corpus(args)
    if args.workers > 1 or args.backend != "process":
        _print_err(
            "aas-plan generate: error: --workers and --backend run several tasks at once: give a"
            " folder, several files or --suite (one task's rollouts run in order)"
        )
        return EXIT_BAD_INPUT
    bddl_file = args.tasks[0]
    if _scene_or_exit(bddl_file) is None:
        return EXIT_BAD_INPUT
    try:
        from aas_plan.options.generate import generate
    except ImportError as err:  # pragma: no cover - the libero extra is missing
        _error(err)
        return EXIT_BAD_INPUT
    bar = _Progress(args.n, "rollouts", "succeeded")
    try:
        report = generate(
            bddl_file,
            args.n,
            args.output,
            progress=lambda rollout: bar.step(rollout.success),
            **_rollout_settings(args),
        )
    except ImportError as err:
        _error(err)
        return EXIT_BAD_INPUT
    except ValueError as err:
        _error(err)
        return EXIT_NO_PLAN
    recovered = sum(1 for k in report.recoveries if k)
    print(
        f"{report.task}: {report.successes}/{report.attempts} rollouts succeeded"
        f" ({recovered} with recoveries); wrote {report.path}"
    )
    for failure in report.failures:
        print(f"  failed: {failure}")
    if report.failed_path is not None:
        print(f"kept the failed rollouts in {report.failed_path}")
    return EXIT_OK if report.successes else EXIT_REJECTED


def cmd_generate_corpus(args: argparse.Namespace) -> int:
    """``aas-plan generate --suite libero_90 -n 50 -o DIR --workers N``: every task's demos in
    ``DIR/<suite>/<task>_demo.hdf5``; a run again completes what is missing."""
    from aas_plan.options.corpus import CorpusError, TaskOutcome, corpus_targets, generate_corpus, suite_tasks
    from aas_plan.workers import BackendError

    if Path(args.output).is_file():
        _print_err(f"{args.output}: error: a file: several tasks are written into a folder")
        return EXIT_BAD_INPUT
    try:
        suites = [path for name in args.suites for path in suite_tasks(name)]
    except CorpusError as err:
        _print_err(f"aas-plan generate: error: {err}")
        return EXIT_BAD_INPUT
    tasks = [*args.tasks, *suites]
    try:
        targets = corpus_targets(tasks, args.output)
    except CorpusError as err:
        _error(err)
        return EXIT_BAD_INPUT
    bad = [path for path in targets if _scene_or_exit(path) is None]  # all read before any runs
    if bad:
        return EXIT_BAD_INPUT
    bar = _Progress(len(targets), "tasks", "demos")

    def progress(outcome: TaskOutcome) -> None:
        if outcome.error:
            bar.write(f"{outcome.bddl}: error: {outcome.error}")
        bar.step(outcome.successes)

    try:
        report = generate_corpus(
            tasks,
            args.output,
            args.n,
            workers=args.workers,
            backend=args.backend,
            progress=progress,
            **_rollout_settings(args),
        )
    except (CorpusError, BackendError) as err:
        bar.close()
        _error(err)
        return EXIT_BAD_INPUT
    except OSError as err:  # the folder, or a Ray cluster that cannot be reached
        bar.close()
        _error(f"{args.output}: {type(err).__name__}: {err}")
        return EXIT_BAD_INPUT
    bar.close()
    print(report.table())
    return EXIT_REJECTED if report.failed else EXIT_OK


def _formats(text: str) -> list[str]:
    """An argparse type: batch output formats, comma-separated."""
    from aas_plan.datasets.batch import FORMATS

    names = [name.strip() for name in text.split(",") if name.strip()]
    unknown = [name for name in names if name not in FORMATS]
    if unknown or not names:
        raise argparse.ArgumentTypeError(
            f"unknown format {', '.join(unknown) or repr(text)}: expected {', '.join(FORMATS)}"
        )
    return names


def _positive(text: str) -> int:
    """An argparse type: a whole number, 1 or more."""
    value = _non_negative(text)
    if value < 1:
        raise argparse.ArgumentTypeError(f"expected 1 or more, got {value}")
    return value


def _number(ok: Callable[[float], bool], parse: str, bound: str) -> Callable[[str], float]:
    """An argparse type: a number for which ``ok`` holds; ``parse`` and ``bound`` say what was
    expected when the text is no number, or the number is out of bounds."""

    def convert(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{parse}, got {text!r}") from None
        if not ok(value):
            raise argparse.ArgumentTypeError(f"{bound}, got {value}")
        return value

    return convert


_unit = _number(lambda v: 0.0 <= v <= 1.0, "expected a number from 0 to 1", "expected a number from 0 to 1")
_seconds = _number(lambda v: v > 0, "expected a number of seconds", "expected more than 0 seconds")
_stretch = _number(lambda v: v >= 1.0, "expected a number", "expected 1 or more (1.6: motion 1.6x slower)")


def _frame_list(text: str) -> list[int]:
    """An argparse type: ``0,60,120``."""
    try:
        return [int(x) for x in text.split(",")]
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected comma-separated frame numbers, got {text!r}") from None


def _frame_range(text: str) -> tuple[int, int]:
    """An argparse type: ``LOW-HIGH`` frames (or one number), 1 <= LOW <= HIGH."""
    low, _, high = text.partition("-")
    try:
        span = (int(low), int(high or low))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected LOW-HIGH frames (10-40), got {text!r}") from None
    if not 1 <= span[0] <= span[1]:
        raise argparse.ArgumentTypeError(f"expected 1 <= LOW <= HIGH, got {text!r}")
    return span


def cmd_perturb(args: argparse.Namespace) -> int:
    """``aas-plan perturb DEMO.hdf5 -o OUT.hdf5 --pauses 3 --slow 1.6 --regrasps 1``: human timing
    put into generated demos, re-simulated in LIBERO, kept where LIBERO still judges success."""
    if Path(args.output).resolve() == Path(args.demo_file).resolve():
        _print_err(f"{args.output}: error: the output would overwrite the demos it is made from")
        return EXIT_BAD_INPUT
    try:
        from aas_plan.sim.retime import Timing, retime_file

        timing = Timing(
            pauses=args.pauses,
            pause_frames=args.pause_frames,
            slow=args.slow,
            regrasps=args.regrasps,
            seed=args.seed,
        )
        report = retime_file(args.demo_file, args.output, timing, demos=args.demo)
    except (DemoFileError, SimError, ImportError) as err:
        _error(err)
        return EXIT_BAD_INPUT
    for why in report.dropped:
        print(f"  dropped {why}")
    if report.path is None and all(why.endswith("no ground-truth segmentation") for why in report.dropped):
        _print_err(
            f"{args.demo_file}: error: no demo has a ground-truth segmentation to carry through"
            " the retiming (aas-plan generate writes them)"
        )
        return EXIT_BAD_INPUT
    if report.path is None:
        _print_err(f"{args.demo_file}: no demo is left a success after retiming; nothing written")
        return EXIT_REJECTED
    print(f"{len(report.kept)} demos kept, {len(report.dropped)} dropped; wrote {report.path}")
    return EXIT_OK


def cmd_segment(args: argparse.Namespace) -> int:
    """``aas-plan segment DEMO.hdf5 [--bddl FILE] --json``: segment demos from replayed states."""
    from aas_plan.sim.state_segmenter import StateSegmenter

    results: list[dict[str, object]] = []
    rejected = 0
    try:
        with DemoFile(args.demo_file) as demos:
            scene = _demo_scene(args.demo_file, args.bddl, demos)
            if scene is None:
                return EXIT_BAD_INPUT
            if args.bddl and not args.force:
                recorded = _recorded_task(demos)
                if recorded is not None and recorded != scene.task_name:
                    _print_err(
                        f"{args.demo_file}: error: the file records task {recorded!r}, --bddl gives"
                        f" {scene.task_name!r}; pass --force to segment it as that task anyway"
                    )
                    return EXIT_BAD_INPUT
            found = plan(scene)
            if isinstance(found, NoPlan):
                _print_err(f"{scene.task_name}: no plan: {found.message}")
                return EXIT_NO_PLAN
            ids = [args.demo] if args.demo else demos.demo_ids
            try:
                durations = DurationModel.load(args.durations) if args.durations else None
            except ValueError as err:
                _error(err)
                return EXIT_BAD_INPUT
            segmenter = StateSegmenter(durations=durations)
            for demo_id in ids:
                result = segmenter.segment(demos[demo_id], scene, found)
                if isinstance(result, Segmentation):
                    results.append(json.loads(result.model_dump_json()))
                    if not (args.json or args.output):
                        print(
                            f"{demo_id}: "
                            + "  ".join(
                                f"{s.op}({', '.join(s.args)})[{s.start}-{s.end}] c={s.confidence:.2f}"
                                for s in result.segments
                            )
                        )
                else:
                    rejected += 1
                    results.append({"demo": demo_id, "rejected": list(result.reasons)})
                    if not (args.json or args.output):
                        print(str(result))
    except (DemoFileError, SimError, KeyError) as err:  # SimError: the task names what the scene lacks
        _error(err if not isinstance(err, KeyError) else err.args[0], args.demo_file)
        return EXIT_BAD_INPUT
    if args.json or args.output:  # always a list, which validate, metrics and verify all read
        _emit_json(results, args.output)
    return EXIT_REJECTED if rejected else EXIT_OK


def cmd_batch(args: argparse.Namespace) -> int:
    """``aas-plan batch DIR -o OUT [--workers N] [--backend process|ray]``: slice every demo file of DIR
    into the dataset OUT."""
    from aas_plan.datasets.batch import demo_files, run_batch
    from aas_plan.datasets.lerobot import LeRobotError
    from aas_plan.datasets.video import VideoError
    from aas_plan.workers import BackendError

    if not Path(args.folder).is_dir():
        _print_err(f"{args.folder}: error: not a folder")
        return EXIT_BAD_INPUT
    if Path(args.output).resolve() == Path(args.folder).resolve():
        _print_err(f"{args.output}: error: the dataset folder must not be the folder of demos it reads")
        return EXIT_BAD_INPUT
    files = demo_files(args.folder, args.output)
    if not files:
        _print_err(f"{args.folder}: error: no demo files (*.hdf5) in it or below")
        return EXIT_BAD_INPUT
    if args.frames:  # frame folders need camera images: say so before slicing anything
        for path in files:
            try:
                with DemoFile(path) as demos:
                    first = demos[demos.demo_ids[0]] if len(demos) else None
                    if first is not None and "obs/agentview_rgb" not in first.names():
                        _print_err(
                            f"{path}: error: --frames needs camera images (obs/agentview_rgb), which"
                            " this file lacks (aas-plan generate --images records them)"
                        )
                        return EXIT_BAD_INPUT
            except DemoFileError:
                continue  # an unreadable file is reported and skipped by the batch itself
    bar = _Progress(len(files), "files", "read")

    def progress(path: str, result: object) -> None:
        if isinstance(result, str):
            bar.write(f"{path}: skipped: {result}")
        bar.step(not isinstance(result, str))

    try:
        durations = (
            None
            if args.durations is None
            else DurationModel.from_schema()
            if args.durations == "schema"
            else DurationModel.load(args.durations)
        )
    except ValueError as err:
        _error(err)
        return EXIT_BAD_INPUT
    try:
        report = run_batch(
            args.folder,
            args.output,
            workers=args.workers,
            min_confidence=args.min_confidence,
            frames=args.frames,
            progress=progress,
            backend=args.backend,
            durations=durations,
            formats=tuple(dict.fromkeys(args.formats or ["hdf5"])),
            whole_demos=args.whole_demos,
        )
    except (BackendError, LeRobotError, VideoError) as err:
        _error(err)
        return EXIT_BAD_INPUT
    print(report.table())
    return EXIT_OK if not report.failed else EXIT_REJECTED


#: One example per subcommand, shown by its --help (docs/cli.md runs each for real).
EXAMPLES = {
    "parse": "aas-plan parse bddl/tabletop_bowl_on_plate.bddl  (or: --check DIR --strict)",
    "domain": "aas-plan domain -o domains/libero.pddl",
    "hddl": "aas-plan hddl bddl/kitchen_bowl_in_drawer.bddl -o out",
    "pddl": "aas-plan pddl bddl/kitchen_bowl_in_drawer.bddl -o out",
    "plan": "aas-plan plan bddl/kitchen_bowl_in_drawer.bddl --format pddl -o plan.pddl",
    "validate": "aas-plan validate seg.json --plan plan.json",
    "metrics": "aas-plan metrics pred.json gold.json",
    "verify": "aas-plan verify demos/bowl.hdf5 --segments seg.json",
    "atoms": "aas-plan atoms demos/bowl.hdf5 --frames 0,60",
    "generate": "aas-plan generate bddl/tabletop_bowl_on_plate.bddl -n 2 -o demos/bowl.hdf5"
    "  (or: --suite libero_90 -n 50 -o corpus --workers 8)",
    "perturb": "aas-plan perturb demos/bowl.hdf5 -o human/bowl.hdf5 --pauses 3 --slow 1.6 --regrasps 1",
    "segment": "aas-plan segment demos/bowl.hdf5 --json -o seg.json",
    "batch": "aas-plan batch demos -o atomic --workers 2",
}


def _command(sub: Any, name: str, help: str) -> argparse.ArgumentParser:
    """A subcommand whose --help says what it does and shows an example."""
    parser: argparse.ArgumentParser = sub.add_parser(
        name,
        help=help,
        description=help[0].upper() + help[1:] + ".",
        epilog=f"example:\n  {EXAMPLES[name]}",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    return parser


def build_parser() -> argparse.ArgumentParser:
    """The argument parser with every subcommand."""
    parser = argparse.ArgumentParser(prog="aas-plan", description="Atomic Action Slicing for LIBERO tasks.")
    from aas_plan import __version__

    parser.add_argument("--version", action="version", version=f"aas-plan {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    p = _command(sub, "parse", help="parse BDDL files and print a summary or JSON")
    p.add_argument("files", nargs="*", metavar="FILE", help="BDDL files")
    p.add_argument("--json", action="store_true", help="print the scene of one file as JSON")
    p.add_argument("--check", metavar="DIR", help="parse every .bddl under DIR; report N ok, M failed")
    p.add_argument(
        "--strict",
        action="store_true",
        help="treat doubtful values LIBERO accepts (undeclared region targets, inverted ranges) as errors",
    )
    p.set_defaults(run=cmd_parse)

    p = _command(sub, "domain", help="print (or write) the PDDL domain generated from the schema")
    p.add_argument("-o", "--output", metavar="FILE", help="write here instead of stdout")
    p.add_argument("--hddl", action="store_true", help="the HDDL domain (schema + HTN methods)")
    p.set_defaults(run=cmd_domain)

    p = _command(sub, "hddl", help="domain.hddl and problem.hddl for a task (printed, or written to DIR)")
    p.add_argument("file", metavar="FILE")
    p.add_argument("-o", "--output", metavar="DIR", help="write both files here (default: print them)")
    p.set_defaults(run=cmd_hddl)

    p = _command(sub, "pddl", help="domain.pddl and problem.pddl for a task (printed, or written to DIR)")
    p.add_argument("file", metavar="FILE")
    p.add_argument("-o", "--output", metavar="DIR", help="write both files here (default: print them)")
    p.set_defaults(run=cmd_pddl)

    p = _command(sub, "plan", help="plan a task as atomic steps")
    p.add_argument("file", metavar="FILE")
    p.add_argument("--planner", default="pyperplan", help="'pyperplan' (default), 'htn' or 'up:<engine>'")
    p.add_argument("--tree", action="store_true", help="with --planner htn: print the task tree")
    p.add_argument("--time-limit", type=_seconds, default=DEFAULT_TIME_LIMIT, metavar="SECONDS")
    p.add_argument("--json", action="store_true", help="print the plan as JSON (--format json)")
    p.add_argument(
        "--format",
        choices=("text", "json", "pddl"),
        help="text (default), json (reads back: Plan.from_json_dict), or pddl: the IPC plan format"
        " with every action's full arguments, for VAL or UP against `aas-plan pddl`'s files",
    )
    p.add_argument("-o", "--output", metavar="FILE", help="write the plan here (JSON unless --format pddl)")
    p.set_defaults(run=cmd_plan)

    p = _command(sub, "validate", help="Stage III: check a segmentation against its plan")
    p.add_argument("segmentation", metavar="SEG.json", help="one segmentation or a list")
    p.add_argument("--plan", metavar="PLAN.json", required=True, help="as written by `aas-plan plan --json`")
    p.add_argument("--task", help="task name for per-task duration overrides")
    p.add_argument("--json", action="store_true", help="print the reports as JSON")
    p.set_defaults(run=cmd_validate)

    p = _command(sub, "metrics", help="the paper's metrics of predicted against gold segmentations")
    p.add_argument("pred", metavar="PRED.json")
    p.add_argument("gold", metavar="GOLD.json")
    p.add_argument("--json", action="store_true", help="print the means as JSON")
    p.set_defaults(run=cmd_metrics)

    p = _command(sub, "verify", help="check each segment's pre/postconditions on replayed states")
    p.add_argument("demo_file", metavar="DEMO.hdf5")
    p.add_argument(
        "--segments", metavar="SEG.json", required=True, help="one segmentation or a list (segment --json)"
    )
    p.add_argument("--demo", help="only this demo group (default: each segmentation's own demo id)")
    p.add_argument("--bddl", metavar="FILE", help="the task (default: the file's bddl_file_name)")
    p.add_argument("--json", action="store_true", help="print the report as JSON")
    p.set_defaults(run=cmd_verify)

    p = _command(sub, "atoms", help="print the truth table of a demo's atoms at some frames")
    p.add_argument("demo_file", metavar="DEMO.hdf5")
    p.add_argument(
        "--frames", type=_frame_list, help="comma-separated frame indices (default: first and last)"
    )
    p.add_argument("--demo", help="demo group (default: the first)")
    p.add_argument("--bddl", metavar="FILE", help="the task (default: the file's bddl_file_name)")
    p.add_argument("--json", action="store_true", help="print the table as JSON")
    p.set_defaults(run=cmd_atoms)

    p = _command(
        sub, "generate", help="run the scripted options in LIBERO and write demos with known boundaries"
    )
    p.add_argument(
        "tasks", nargs="*", metavar="TASK", help="a BDDL file; or several, or folders of them (a corpus)"
    )
    p.add_argument(
        "--suite",
        dest="suites",
        action="append",
        default=[],
        metavar="NAME",
        help="every task of a suite LIBERO ships (repeatable; libero_90, libero_goal …)",
    )
    p.add_argument("-n", type=_positive, default=10, help="rollouts to run per task (default 10)")
    p.add_argument(
        "-o",
        "--output",
        metavar="OUT",
        required=True,
        help="OUT.hdf5 for one task; for a corpus, a folder: OUT/<suite>/<task>_demo.hdf5 (resumed if there)",
    )
    p.add_argument("--seed", type=int, default=0, help="first init state / reset seed (default 0)")
    p.add_argument(
        "--init",
        choices=("libero", "sampled"),
        default="libero",
        help="LIBERO's own init states (default) or freshly sampled ones",
    )
    p.add_argument(
        "--images", action="store_true", help="also record agentview and wrist images (needs rendering)"
    )
    p.add_argument(
        "--keep-failures",
        action="store_true",
        help="keep failed rollouts too, in OUT.failures.hdf5 beside OUT (batch skips that file)",
    )
    p.add_argument(
        "--max-recoveries",
        type=_non_negative,
        default=MAX_RECOVERIES,
        help=f"how often a rollout may plan again from what it observes (default {MAX_RECOVERIES})",
    )
    p.add_argument("--workers", type=_positive, default=1, metavar="N", help="tasks at once (a corpus)")
    p.add_argument(
        "--backend",
        choices=["process", "ray"],
        default="process",
        help="worker processes (default) or Ray tasks (a local Ray cluster unless one is joined)",
    )
    p.set_defaults(run=cmd_generate)

    p = _command(
        sub,
        "perturb",
        help="human timing (pauses, slow motion, second grasps) put into generated demos, re-simulated",
    )
    p.add_argument("demo_file", metavar="DEMO.hdf5", help="demos with ground truth (aas-plan generate)")
    p.add_argument("-o", "--output", metavar="OUT.hdf5", required=True)
    p.add_argument("--pauses", type=_non_negative, default=0, help="holds put inside steps (default 0)")
    p.add_argument(
        "--pause-frames",
        type=_frame_range,
        default=(10, 40),
        metavar="LOW-HIGH",
        help="how long each hold is, in frames (default 10-40)",
    )
    p.add_argument(
        "--slow", type=_stretch, default=1.0, help="every motion this many times slower (default 1)"
    )
    p.add_argument(
        "--regrasps", type=_non_negative, default=0, help="grasps let slip and taken again (default 0)"
    )
    p.add_argument(
        "--demo", action="append", metavar="ID", help="only this demo (repeatable; default: every demo)"
    )
    p.add_argument("--seed", type=int, default=0, help="where the pauses and regrasps go (default 0)")
    p.set_defaults(run=cmd_perturb)

    p = _command(sub, "segment", help="segment demos into the plan's steps from replayed states (no VLM)")
    p.add_argument("demo_file", metavar="DEMO.hdf5")
    p.add_argument("--bddl", metavar="FILE", help="the task (default: the file's bddl_file_name)")
    p.add_argument("--demo", help="one demo group (default: every demo)")
    p.add_argument("--json", action="store_true", help="print segmentations as JSON")
    p.add_argument("-o", "--output", metavar="SEG.json", help="write the segmentations' JSON here")
    p.add_argument(
        "--durations", metavar="FILE", help="duration bounds for Stage III (JSON; default: the schema's)"
    )
    p.add_argument(
        "--force", action="store_true", help="segment with --bddl even where the file records another task"
    )
    p.set_defaults(run=cmd_segment)

    p = _command(sub, "batch", help="plan, segment, validate, verify and export every demo file of a folder")
    p.add_argument("folder", metavar="DIR")
    p.add_argument(
        "-o", "--output", metavar="OUT", required=True, help="the dataset folder (resumed if there)"
    )
    p.add_argument("--workers", type=_positive, default=1, metavar="N")
    p.add_argument(
        "--backend",
        choices=["process", "ray"],
        default="process",
        help="worker processes (default) or Ray tasks (a local Ray cluster unless one is joined)",
    )
    p.add_argument(
        "--min-confidence",
        type=_unit,
        default=0.0,
        metavar="C",
        help="export only segments at least this confident (0 to 1; default 0)",
    )
    p.add_argument(
        "--durations",
        metavar="FILE",
        help="Stage III's duration bounds: a JSON file (DurationModel.save), or 'schema' for the"
        " schema's own (default: fitted to the folder first; written to OUT/durations.json)",
    )
    p.add_argument(
        "--frames", action="store_true", help="also write per-segment frame folders (needs images)"
    )
    p.add_argument(
        "--format",
        dest="formats",
        type=_formats,
        action="extend",
        metavar="FORMAT[,FORMAT]",
        help="what to write (repeatable; default hdf5): hdf5 (OUT/atomic.hdf5 + manifest.jsonl),"
        " lerobot (LeRobot v3.0, OUT/lerobot/), lerobot-v2.1 (OUT/lerobot-v2.1/), mimicgen"
        " (MimicGen source demos with datagen_info per subtask, OUT/mimicgen/)",
    )
    p.add_argument(
        "--whole-demos",
        action="store_true",
        help="LeRobot: one episode per demo, subtask language per frame (default: one per atomic segment)",
    )
    p.set_defaults(run=cmd_batch)
    for command in sub.choices.values():
        command.add_argument(
            "-q", "--quiet", action="store_true", help="no progress bars and no BDDL warnings; errors still"
        )
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the CLI; returns the exit code."""
    args = build_parser().parse_args(argv)
    _NOTES.quiet, _NOTES.seen, _NOTES.libero_quirks = args.quiet, set(), args.command == "parse"
    _NOTES.command = args.command
    with _terminated_as_exit():
        return _run(args)


@contextmanager
def _terminated_as_exit() -> Iterator[None]:
    """SIGTERM (``kill``, a pod's stop, a job's time limit) ends the command as Ctrl-C does —
    an exception, so that worker pools are stopped on the way out — with exit 143."""

    def stop(signum: int, _: object) -> None:
        raise SystemExit(128 + signum)

    try:
        previous = signal.signal(signal.SIGTERM, stop)
    except ValueError:  # not the main thread: leave the signal as it is
        yield
        return
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


def _run(args: argparse.Namespace) -> int:
    """The parsed command, with what can go wrong turned into an exit code and one message."""
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("always", BDDLWarning)  # said once each by _NOTES, not by Python
            warnings.showwarning = _NOTES.show_warning
            return int(args.run(args))
    except KeyboardInterrupt:
        return 130
    except BrokenPipeError:
        return EXIT_OK
    except AASError as err:  # bad input a command did not catch itself: still no traceback
        _error(err)
        return EXIT_BAD_INPUT
    except Exception as err:  # a bug, not the input: say so, and how to see where
        if os.environ.get("AAS_DEBUG"):
            raise
        _print_err(
            f"aas-plan {args.command}: internal error: {type(err).__name__}: {err}\n"
            "  this is a bug in aas_plan, not in your input: please report it with the command"
            " (AAS_DEBUG=1 shows the traceback)"
        )
        return EXIT_INTERNAL


if __name__ == "__main__":
    sys.exit(main())
