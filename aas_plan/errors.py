"""The one base of aas_plan's own errors: every error it raises about its input (a BDDL file, a
demo file, a segmentation, a planner or backend name) is an `AASError`, so a caller catches one
type, and the command line maps each kind to its exit code in one place."""


class AASError(Exception):
    """Something aas_plan was given cannot be used; the message names the file (and line) where
    there is one, and what was expected."""
