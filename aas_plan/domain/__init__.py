"""A scene as a planning problem: PDDL text and unified-planning objects, from the schema."""

from __future__ import annotations

from typing import Any

from aas_plan.bddl.model import Scene
from aas_plan.domain.facts import Problem, SceneError, scene_problem
from aas_plan.domain.pddl import domain_text, problem_text
from aas_plan.domain.up import up_problem
from aas_plan.schema.domain import Domain
from aas_plan.schema.libero_domain import LIBERO_DOMAIN


def to_pddl(scene: Scene, domain: Domain = LIBERO_DOMAIN) -> tuple[str, str]:
    """``(domain_text, problem_text)``: typed STRIPS PDDL that pyperplan and UP read."""
    return domain_text(domain.schema), problem_text(scene_problem(scene, domain=domain), domain.name)


def to_up(scene: Scene, domain: Domain = LIBERO_DOMAIN) -> Any:
    """The scene as a ``unified_planning.model.Problem`` (the same one UP reads from `to_pddl`)."""
    return up_problem(domain.schema, scene_problem(scene, domain=domain))


__all__ = ["Problem", "SceneError", "domain_text", "problem_text", "scene_problem", "to_pddl", "to_up"]
