"""The typed atomic-action schema Σ (one source of truth) and LIBERO's category catalog."""

from aas_plan.schema.catalog import Catalog, Category, RegionRole, load_catalog
from aas_plan.schema.language import render
from aas_plan.schema.libero import LIBERO_SCHEMA
from aas_plan.schema.model import Duration, Lit, Operator, Param, Predicate, Schema

__all__ = [
    "LIBERO_SCHEMA",
    "Catalog",
    "Category",
    "Duration",
    "Lit",
    "Operator",
    "Param",
    "Predicate",
    "RegionRole",
    "Schema",
    "load_catalog",
    "render",
]
