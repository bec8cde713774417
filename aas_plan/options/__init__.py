"""Executable options: a scripted OSC_POSE policy per operator of Σ (its poses sampled and
checked on the model), run with execution monitoring — each option's β (its effects) checked on
the sim predicates, the task planned again from observed facts where the plan no longer reaches
the goal — and demonstrations with known boundaries generated in real LIBERO scenes
(`generate`, which needs the ``libero`` extra), for one task or a resumable corpus of many
(`generate_corpus`)."""

from aas_plan.options.corpus import CorpusReport, generate_corpus, suite_tasks
from aas_plan.options.execute import Episode, OptionRun, execute
from aas_plan.options.generate import GenerationReport, Rollout, generate, rollouts
from aas_plan.options.geometry import Grasp, HeightMap, height_map, plan_grasp
from aas_plan.options.policies import POLICIES
from aas_plan.options.pushing import plan_push
from aas_plan.options.reach import Probe
from aas_plan.options.world import World

__all__ = [
    "POLICIES",
    "CorpusReport",
    "Episode",
    "GenerationReport",
    "Grasp",
    "HeightMap",
    "OptionRun",
    "Probe",
    "Rollout",
    "World",
    "execute",
    "generate",
    "generate_corpus",
    "height_map",
    "plan_grasp",
    "plan_push",
    "rollouts",
    "suite_tasks",
]
