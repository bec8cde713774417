"""Instructions for plan steps, from each operator's template and readable object names.

A template names parameters in braces (``put the {o} in the {c}``); a part in brackets is
optional and is left out when a parameter in it is a plain workspace area, so ``pick up the
{o}[ from the {l}]`` reads "pick up the black bowl" off the table but "pick up the black bowl
from the top drawer of the cabinet" out of a drawer.
"""

from __future__ import annotations

import re
from collections.abc import Collection, Mapping, Sequence

from aas_plan.schema.model import Operator

_OPTIONAL = re.compile(r"\[([^\[\]]*)\]")
_FIELD = re.compile(r"\{(\w+)\}")


def render(
    op: Operator,
    args: Sequence[str],
    readable: Mapping[str, str],
    plain: Collection[str] = (),
) -> str:
    """``put the black bowl in the bottom drawer of the cabinet`` for ``place_in(bowl, …)``."""
    bound = dict(zip((p.name.lstrip("?") for p in op.params), args, strict=False))

    def optional(match: re.Match[str]) -> str:
        part = match.group(1)
        return "" if any(bound.get(f) in plain for f in _FIELD.findall(part)) else part

    text = _OPTIONAL.sub(optional, op.template)
    return _FIELD.sub(lambda m: readable.get(bound[m.group(1)], bound[m.group(1)].replace("_", " ")), text)
