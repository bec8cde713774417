"""`aas_plan.workers`: results come back as jobs finish, a dead worker is a message, and an
interrupted batch stops its workers at once instead of running every job still queued."""

from __future__ import annotations

import os
import time
from pathlib import Path

import pytest

from aas_plan.workers import in_processes


def _touch_after(item: str, folder: str) -> str:
    """A job: sleep (``fast`` at once, the others a while), then leave a marker."""
    time.sleep(0 if item == "fast" else 2.0)
    Path(folder, item).write_text(str(os.getpid()))
    return item


def _die(item: str, folder: str) -> str:
    del folder
    if item == "dies":
        os._exit(3)  # as a crash in native code would
    return item


def test_an_interrupted_pool_runs_no_job_it_had_not_finished(tmp_path: Path) -> None:
    items = ["fast", *(f"slow{i}" for i in range(5))]
    with pytest.raises(KeyboardInterrupt), in_processes(2) as run:
        for item, result in run(items, _touch_after, str(tmp_path)):
            assert item == result == "fast"
            raise KeyboardInterrupt  # Ctrl-C, once the first job is back
    time.sleep(3.0)  # long enough for any job still alive to finish and leave its marker
    assert sorted(p.name for p in tmp_path.iterdir()) == ["fast"]


def test_a_worker_that_dies_is_a_message_not_a_dead_batch(tmp_path: Path) -> None:
    with in_processes(2) as run:
        results = dict(run(["dies"], _die, str(tmp_path)))
    assert results["dies"].startswith("worker failed: BrokenProcessPool")
    with in_processes(1) as run:
        assert dict(run(["a", "b"], _die, str(tmp_path))) == {"a": "a", "b": "b"}
