"""Data files of aas_plan, installed as the package ``aas_plan.domains``: LIBERO's catalog of
object and fixture capabilities, and the PDDL/HDDL domains generated from the schema."""
