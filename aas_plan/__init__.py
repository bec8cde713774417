"""aas_plan: Atomic Action Slicing for LIBERO — typed, planner-aligned atomic actions.

The pipeline reads left to right: `load_bddl` (a LIBERO task as a typed `Scene`) → planning
→ segmentation → verification on replayed MuJoCo states.
"""

from aas_plan.bddl import BDDLError, BDDLWarning, Scene, load_bddl, parse_bddl, save_bddl

__version__ = "0.1.0"

__all__ = ["BDDLError", "BDDLWarning", "Scene", "load_bddl", "parse_bddl", "save_bddl"]
