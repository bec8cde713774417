"""The atomic dataset: validated, verified segments of demonstrations, exported one segment per
demo (LIBERO/robomimic HDF5), as a JSONL manifest, and as per-segment frame folders."""

from aas_plan.datasets.export import ExportSummary, export
from aas_plan.datasets.slicing import AtomicSegment, SliceResult, demo_scene, slice_file

__all__ = ["AtomicSegment", "ExportSummary", "SliceResult", "demo_scene", "export", "slice_file"]
