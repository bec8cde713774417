"""LIBERO's domain as one `Domain`: the schema Σ (`schema.libero`), its HTN methods
(`schema.libero_methods`) and the scripted options' policies, named so that only running the
options imports them."""

from __future__ import annotations

from aas_plan.schema.domain import Domain
from aas_plan.schema.libero import LIBERO_SCHEMA
from aas_plan.schema.libero_methods import LIBERO_HTN

LIBERO_DOMAIN = Domain(schema=LIBERO_SCHEMA, htn=LIBERO_HTN, policies="aas_plan.options.policies:POLICIES")
