"""Answers kept by the problem's PDDL: a problem planned or checked again (another file of one
task, a LIBERO-PRO language variant, the HTN plan equal to the optimal one) is not worked again."""

from __future__ import annotations

from collections import OrderedDict
from collections.abc import Callable, Hashable
from typing import Generic, TypeVar

from aas_plan.domain.facts import Problem
from aas_plan.domain.pddl import domain_text, problem_text
from aas_plan.schema.model import Schema

K = TypeVar("K", bound=Hashable)
V = TypeVar("V")


class Memo(Generic[K, V]):
    """The latest ``size`` answers of a pure computation, by key (least recently used out). An
    answer whose computation raised is not kept."""

    def __init__(self, size: int) -> None:
        self.size = size
        self._answers: OrderedDict[K, V] = OrderedDict()

    def get(self, key: K, compute: Callable[[], V]) -> V:
        if key not in self._answers:
            self._answers[key] = compute()
            if len(self._answers) > self.size:
                self._answers.popitem(last=False)
        self._answers.move_to_end(key)
        return self._answers[key]

    def __len__(self) -> int:
        return len(self._answers)


def pddl_key(schema: Schema, problem: Problem) -> tuple[str, str]:
    """The domain's PDDL and the problem's without its first line (the problem's name, which
    names the file, not what is planned)."""
    return domain_text(schema), problem_text(problem, schema.name).split("\n", 1)[1]
