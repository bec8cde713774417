"""Plan → segment → validate → verify → export over every demonstration file of a folder, in
worker processes. A file that cannot be read is reported and skipped; the batch goes on."""

from __future__ import annotations

import os
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass, field
from pathlib import Path

from aas_plan.datasets.export import ExportSummary, export
from aas_plan.datasets.slicing import SliceResult, slice_file


@dataclass
class BatchReport:
    """Per file what was sliced, the files that failed (with why), and the export."""

    results: list[SliceResult] = field(default_factory=list)
    failed: dict[str, str] = field(default_factory=dict)
    export: ExportSummary | None = None

    @property
    def demos(self) -> int:
        return sum(r.demos for r in self.results)

    @property
    def segments(self) -> int:
        return sum(len(r.segments) for r in self.results)

    @property
    def segmented(self) -> int:
        """Demos whose segmentation Stage III accepted."""
        return sum(r.segmented for r in self.results)

    def table(self) -> str:
        """The paper's summary rows: demos, segments, success rate, mean segments per demo."""
        rate = self.segmented / self.demos if self.demos else 0.0
        mean = self.segments / self.segmented if self.segmented else 0.0
        rows = [
            ("files", f"{len(self.results)} ok, {len(self.failed)} failed"),
            ("demos", str(self.demos)),
            ("segments", str(self.segments)),
            ("segmentation success", f"{rate:.1%}"),
            ("mean segments per demo", f"{mean:.2f}"),
        ]
        if self.export is not None:
            rows.append(("exported", f"{self.export.written} new, {self.export.total} in the dataset"))
        return "\n".join(f"{name:<24}{value}" for name, value in rows)


def _slice(path: str) -> SliceResult | str:
    """One file in a worker; an error comes back as its message, never as a dead worker."""
    import warnings

    warnings.simplefilter("ignore")
    try:
        return slice_file(path)
    except Exception as err:
        return f"{type(err).__name__}: {err}"


def demo_files(folder: str | os.PathLike[str], out: str | os.PathLike[str]) -> list[str]:
    """Every ``*.hdf5`` under ``folder``, in name order, but none of the dataset's own in ``out``."""
    inside = Path(out).resolve()
    return sorted(str(p) for p in Path(folder).rglob("*.hdf5") if inside not in p.resolve().parents)


def run_batch(
    folder: str | os.PathLike[str],
    out: str | os.PathLike[str],
    workers: int = 1,
    min_confidence: float = 0.0,
    frames: bool = False,
    progress: Callable[[str, SliceResult | str], None] | None = None,
) -> BatchReport:
    """Slice every demo file under ``folder`` (``workers`` processes) and export what passes to ``out``."""
    files = demo_files(folder, out)
    report = BatchReport()
    done: dict[str, SliceResult | str] = {}
    if workers <= 1:
        for path in files:
            done[path] = _slice(path)
            if progress:
                progress(path, done[path])
    else:
        with ProcessPoolExecutor(max_workers=workers) as pool:
            futures = {pool.submit(_slice, path): path for path in files}
            for future in as_completed(futures):
                done[futures[future]] = future.result()
                if progress:
                    progress(futures[future], done[futures[future]])
    for path in files:  # in file order, so the dataset's order does not depend on the workers
        result = done[path]
        if isinstance(result, str):
            report.failed[path] = result
        else:
            report.results.append(result)
    segments = [s for r in report.results for s in r.segments]
    report.export = export(segments, out, min_confidence=min_confidence, frames=frames)
    return report
