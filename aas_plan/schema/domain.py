"""A `Domain`: everything a domain is, in one object that every stage takes — the schema Σ
(types; predicates with how the simulator decides each; operators with effects, termination β,
durations and language), its HTN methods, and the options' policies."""

from __future__ import annotations

import importlib
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass
from typing import Any

from aas_plan.schema.htn import HTNDomain
from aas_plan.schema.model import Schema

#: ``policy(world, *args)`` yields the actions of one option (`aas_plan.options.policies`).
Policy = Callable[..., Iterator[Any]]


@dataclass(frozen=True)
class Domain:
    """A schema with its HTN methods (``htn``; None: classical planning only) and its policies
    per operator. ``policies`` may be named as ``"package.module:NAME"`` and is imported only
    when options run, so that planning, verification and segmentation never import the
    controllers (and a domain module need not either)."""

    schema: Schema
    htn: HTNDomain | None = None
    policies: Mapping[str, Policy] | str | None = None

    def __post_init__(self) -> None:
        if self.htn is not None and self.htn.schema != self.schema:
            raise ValueError(
                f"the HTN methods {self.htn.name!r} are written over the {self.htn.schema.name!r} schema,"
                f" not this domain's {self.schema.name!r}"
            )

    @property
    def name(self) -> str:
        """The schema's name (the PDDL domain's)."""
        return self.schema.name

    def policy_table(self) -> Mapping[str, Policy]:
        """The policies by operator name (imported from where ``policies`` names them)."""
        if self.policies is None:
            raise LookupError(f"the {self.name} domain has no policies: it plans and checks, it cannot act")
        if not isinstance(self.policies, str):
            return self.policies
        module, _, attr = self.policies.partition(":")
        try:
            table = getattr(importlib.import_module(module), attr)
        except (ImportError, AttributeError) as err:
            raise LookupError(
                f"the {self.name} domain's policies {self.policies!r} do not load: {err}"
            ) from err
        if not isinstance(table, Mapping):
            raise LookupError(f"{self.policies!r} is not a mapping of operator names to policies")
        return table
