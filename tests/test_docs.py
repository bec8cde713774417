"""The examples in README.md and docs/ run, and print what they say.

Every ```python block runs and prints what its comments say; a ```py block is an illustration
that needs data the docs cannot ship (a recorded demo file) and is exercised by the tests named in
it instead. Every ```console block is a shell session of ``$ aas-plan …`` commands, run in order
(through the CLI's ``main``) in one scratch folder holding this repository's ``bddl/``; each must
exit 0 and print the lines shown (a line ``…`` stands for any lines, a ``…`` within a line for any
text). A ```sh block is a
usage synopsis with placeholders (``FILE.bddl``); docs/cli.md runs every subcommand for real."""

from __future__ import annotations

import contextlib
import io
import os
import re
import shlex
from pathlib import Path

import pytest
from conftest import need_libero

from aas_plan.libero_paths import LiberoNotInstalled

ROOT = Path(__file__).resolve().parents[1]
DOCS = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
BLOCK = re.compile(r"```python\n(.*?)```", re.S)
CONSOLE = re.compile(r"```console\n(.*?)```", re.S)


def _blocks() -> list[tuple[str, str]]:
    return [(f"{p.name}#{i}", code) for p in DOCS for i, code in enumerate(BLOCK.findall(p.read_text()))]


@pytest.mark.parametrize(("where", "code"), _blocks(), ids=[w for w, _ in _blocks()])
def test_example_runs_and_prints_what_it_says(where: str, code: str, tmp_path: Path) -> None:
    expected = [
        line.split("#", 1)[1].strip()
        for line in code.splitlines()
        if line.lstrip().startswith("print(") and "#" in line
    ]
    out = io.StringIO()
    cwd = os.getcwd()
    os.chdir(ROOT)
    try:
        with contextlib.redirect_stdout(out):
            exec(compile(code, where, "exec"), {"__name__": "__doc_example__"})
    except LiberoNotInstalled as err:  # an example that runs LIBERO: skipped without it, but in CI
        need_libero(str(err))
    finally:
        os.chdir(cwd)
    printed = out.getvalue().splitlines()
    assert len(printed) == len(expected), printed
    for got, want in zip(printed, expected, strict=True):
        assert got.startswith(want.split("…")[0].rstrip()), (got, want)


def _session(page: Path) -> list[tuple[str, list[str]]]:
    """The page's console blocks as (command, expected output lines), in order."""
    steps: list[tuple[str, list[str]]] = []
    for block in CONSOLE.findall(page.read_text()):
        for line in block.splitlines():
            if line.startswith("$ "):
                steps.append((line[2:], []))
            else:
                assert steps, f"{page.name}: output before any command: {line!r}"
                steps[-1][1].append(line)
    return steps


def _matches(got: list[str], want: list[str]) -> bool:
    """Whether the printed lines fit the shown ones (``…`` lines and line ends elide)."""
    if not want:
        return not got
    head, rest = want[0], want[1:]
    if head == "…":
        return any(_matches(got[i:], rest) for i in range(len(got) + 1))
    if not got:
        return False
    pattern = ".*".join(re.escape(part) for part in head.rstrip().split("…"))
    return bool(re.fullmatch(pattern, got[0].rstrip())) and _matches(got[1:], rest)


PAGES = [p for p in DOCS if CONSOLE.search(p.read_text())]


@pytest.mark.slow
@pytest.mark.libero
@pytest.mark.parametrize("page", PAGES, ids=[p.name for p in PAGES])
def test_console_session_runs_and_prints_what_it_shows(
    page: Path,
    libero_files: list[Path],
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
) -> None:
    """Each command runs through the CLI's `main` in this process (the installed entry point
    itself is run by test_cli's ``python -m aas_plan``): what a shell would print, without
    starting Python, LIBERO and UP again for every line of the page."""
    from aas_plan.cli import main

    (tmp_path / "bddl").symlink_to(ROOT / "bddl")
    monkeypatch.chdir(tmp_path)
    for command, want in _session(page):
        argv = shlex.split(command)
        assert argv[0] == "aas-plan", f"{page.name}: only aas-plan commands can be shown: {command}"
        code = main(argv[1:])
        out, err = capsys.readouterr()
        assert code == 0, (command, err[-2000:])
        got = out.splitlines()
        assert _matches(got, want), (command, "\n".join(got))


def test_console_matcher_elides_only_where_told() -> None:
    assert _matches(["a 12 b", "x", "y", "end"], ["a … b", "…", "end"])
    assert not _matches(["a 12 c"], ["a … b"])
    assert not _matches(["a", "extra"], ["a"])  # every printed line must be shown or elided
    assert not _matches(["a"], ["a", "b"])
