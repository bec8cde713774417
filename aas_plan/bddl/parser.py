"""Parse LIBERO BDDL text into a `Scene`: lark LALR grammar, transformer applied while parsing.

Syntax errors come from lark and are translated into `BDDLError`s that say what was expected;
semantic errors (names, arity, ranges …) come from `aas_plan.bddl.check`.
"""

from __future__ import annotations

import ast
import math
import os
import re
import warnings
from collections.abc import Callable, Iterable
from functools import lru_cache
from pathlib import Path
from typing import Any

from lark import Lark, Token, Transformer, UnexpectedCharacters, UnexpectedInput, UnexpectedToken
from lark.exceptions import UnexpectedEOF

from aas_plan.bddl.check import scene_issues
from aas_plan.bddl.errors import BDDLError, BDDLWarning
from aas_plan.bddl.model import Scene
from aas_plan.bddl.nodes import (
    DEFAULT_RGBA,
    DEFAULT_YAW,
    And,
    Atom,
    FrozenDict,
    Not,
    Or,
    Region,
    Span,
    formula_depth,
)

GRAMMAR = Path(__file__).with_name("bddl.lark")

#: Goals nested deeper than this are refused (LIBERO's are two levels deep).
MAX_GOAL_DEPTH = 32

_ASCII_LOWER = str.maketrans("ABCDEFGHIJKLMNOPQRSTUVWXYZ", "abcdefghijklmnopqrstuvwxyz")
_NUMBER = re.compile(r"[-+]?(\d+\.?\d*|\.\d+)(e[-+]?\d+)?")

_SECTION_KEYWORDS = {
    "PROBLEM": "problem",
    "DOMAIN": ":domain",
    "REQUIREMENTS": ":requirements",
    "LANGUAGE": ":language",
    "REGIONS": ":regions",
    "FIXTURES": ":fixtures",
    "OBJECTS": ":objects",
    "OBJ_OF_INTEREST": ":obj_of_interest",
    "INIT": ":init",
    "GOAL": ":goal",
}
_REGION_KEYS = {"TARGET": ":target", "RANGES": ":ranges", "YAW_ROTATION": ":yaw_rotation", "RGBA": ":rgba"}
_TERMINAL_TEXT = {
    **{k: repr(v) for k, v in {**_SECTION_KEYWORDS, **_REGION_KEYS}.items()},
    "DEFINE": "'define'",
    "AND": "'and'",
    "OR": "'or'",
    "NOT": "'not'",
    "LPAR": "'('",
    "RPAR": "')'",
    "DASH": "'-'",
    "NAME": "a name",
    "WORD": "a word or number",
    "$END": "the end of the file",
    "<END-OF-FILE>": "the end of the file",
}
_END = {"$END", "<END-OF-FILE>"}


class _Located(Exception):
    """A semantic error found while parsing; `parse_bddl` adds the file and excerpt."""

    def __init__(self, message: str, span: Span | None, expected: Iterable[str] = ()) -> None:
        super().__init__(message)
        self.message, self.span, self.expected = message, span, tuple(expected)


def _span(token: Token) -> Span:
    return Span(token.line or 1, token.column or 1, token.end_line or 1, token.end_column or 1)


def _number(token: Token) -> float:
    if not _NUMBER.fullmatch(token):
        raise _Located(f"expected a number, got {str(token)!r}", _span(token), ("a number",))
    return float(token)


_SAFE_NODES = (
    ast.Expression,
    ast.BinOp,
    ast.UnaryOp,
    ast.Constant,
    ast.Name,
    ast.Load,
    ast.Add,
    ast.Sub,
    ast.Mult,
    ast.Div,
    ast.UAdd,
    ast.USub,
)


def _angle(token: Token) -> float:
    """A yaw value: a number or arithmetic on numbers and ``pi`` (LIBERO ``eval``s these)."""
    if _NUMBER.fullmatch(token):
        return float(token)
    try:
        tree = ast.parse(str(token), mode="eval")
        ok = all(
            isinstance(n, _SAFE_NODES) and (not isinstance(n, ast.Name) or n.id == "pi")
            for n in ast.walk(tree)
        ) and all(not isinstance(n, ast.Constant) or type(n.value) in (int, float) for n in ast.walk(tree))
        value = eval(compile(tree, "<yaw>", "eval"), {"__builtins__": {}}, {"pi": math.pi}) if ok else None
    except (SyntaxError, ValueError, ZeroDivisionError, OverflowError, RecursionError, MemoryError):
        value = None
    if not isinstance(value, int | float) or not math.isfinite(value):
        raise _Located(
            f"expected an angle (a number or an expression of numbers and pi), got {str(token)!r}",
            _span(token),
            ("a number", "an expression with pi"),
        )
    return float(value)


def _tuple_of(
    numbers: tuple[Token, list[Token]], size: int, what: str, convert: Callable[[Token], float] = _number
) -> tuple[float, ...]:
    lpar, words = numbers
    if len(words) != size:
        raise _Located(f"{what} needs {size} numbers, got {len(words)}", _span(lpar), (f"{size} numbers",))
    return tuple(convert(w) for w in words)


class _ToScene(Transformer[Token, Any]):
    """Builds model nodes as LALR reduces rules. Stateless: one instance serves every parse."""

    def start(self, items: list[Any]) -> Scene:
        define, sections = items[0], items[1:]
        seen: dict[str, Token] = {}
        fields: dict[str, Any] = {}
        for keyword, payload in sections:
            if keyword.type in seen:
                first = seen[keyword.type]
                raise _Located(
                    f"duplicate section {_SECTION_KEYWORDS[keyword.type]!r} "
                    f"(first given at line {first.line})",
                    _span(keyword),
                )
            seen[keyword.type] = keyword
            fields.update(payload)
        if "PROBLEM" not in seen:
            raise _Located("missing (problem NAME)", _span(define), ("(problem NAME)",))
        if "GOAL" not in seen:
            raise _Located("missing (:goal …) section", _span(define), ("(:goal …)",))
        self._check_declarations(fields)
        private = {k: fields.pop(k) for k in list(fields) if k.startswith("_")}
        scene = Scene.model_construct(span=_span(define), **fields)
        scene._name_spans = private.get("_name_spans", {})
        scene._interest_spans = private.get("_interest_spans", ())
        scene._domain_span = private.get("_domain_span")
        return scene

    @staticmethod
    def _check_declarations(fields: dict[str, Any]) -> None:
        spans: dict[str, Span] = {}
        decls: dict[str, dict[str, str]] = {}
        for section in ("fixtures", "objects"):
            table: dict[str, str] = {}
            for name, category in fields.pop(f"_{section}", ()):
                if name in spans:
                    first = spans[name]
                    other = "fixture" if name in decls.get("fixtures", {}) else "object"
                    raise _Located(
                        f"duplicate name {str(name)!r}: already declared as {other} at line {first.line}",
                        _span(name),
                    )
                spans[name] = _span(name)
                table[str(name)] = str(category)
            decls[section] = table
            fields[section] = FrozenDict(table)
        fields["_name_spans"] = spans

    # -- sections: each returns (keyword token, {field: value}) -------------------------

    def problem(self, items: list[Token]) -> tuple[Token, dict[str, Any]]:
        return items[0], {"problem": str(items[1])}

    def domain(self, items: list[Token]) -> tuple[Token, dict[str, Any]]:
        return items[0], {"domain": str(items[1]), "_domain_span": _span(items[1])}

    def requirements(self, items: list[Token]) -> tuple[Token, dict[str, Any]]:
        return items[0], {"requirements": tuple(str(w) for w in items[1:])}

    def language(self, items: list[Token]) -> tuple[Token, dict[str, Any]]:
        return items[0], {"language": " ".join(w.lower() for w in items[1:])}

    def regions(self, items: list[Any]) -> tuple[Token, dict[str, Any]]:
        table: dict[str, Region] = {}
        for region in items[1:]:
            if region.key in table:
                first = table[region.key].span
                raise _Located(
                    f"duplicate region {region.key!r}"
                    + (f" (first defined at line {first.line})" if first else ""),
                    region.span,
                )
            table[region.key] = region
        return items[0], {"regions": FrozenDict(table)}

    def region(self, items: list[Any]) -> Region:
        name, keys = items[0], items[1:]
        fields: dict[str, Any] = {}
        for keyword, key, value, spans in keys:
            if key in fields:
                raise _Located(f"duplicate {keyword!s} in region {str(name)!r}", _span(keyword))
            fields[key] = value
            if spans is not None:
                fields[spans[0]] = spans[1]
        if "target" not in fields:
            raise _Located(f"region {str(name)!r} has no (:target NAME)", _span(name), ("(:target NAME)",))
        fields.setdefault("yaw_rotation", DEFAULT_YAW)
        fields.setdefault("rgba", DEFAULT_RGBA)
        fields.setdefault("ranges", ())
        fields.setdefault("range_spans", ())
        return Region.model_construct(name=str(name), span=_span(name), **fields)

    def target(self, items: list[Token]) -> tuple[Token, str, str, tuple[str, Span]]:
        return items[0], "target", str(items[1]), ("target_span", _span(items[1]))

    def ranges(self, items: list[Any]) -> tuple[Token, str, Any, tuple[str, Any]]:
        values, spans = [], []
        for numbers in items[1:]:
            box = _tuple_of(numbers, 4, "a range (x_min y_min x_max y_max)")
            values.append(box)
            spans.append(_span(numbers[0]))
        return items[0], "ranges", tuple(values), ("range_spans", tuple(spans))

    def yaw_rotation(self, items: list[Any]) -> tuple[Token, str, Any, None]:
        if len(items) != 2:
            span = _span(items[2][0]) if len(items) > 2 else _span(items[0])
            raise _Located("':yaw_rotation' takes exactly one (min max) pair", span, ("((min max))",))
        return items[0], "yaw_rotation", _tuple_of(items[1], 2, "a yaw rotation (min max)", _angle), None

    def rgba(self, items: list[Any]) -> tuple[Token, str, Any, None]:
        return items[0], "rgba", _tuple_of(items[1], 4, "an rgba colour (r g b a)"), None

    def numbers(self, items: list[Token]) -> tuple[Token, list[Token]]:
        return items[0], items[1:]

    def fixtures(self, items: list[Any]) -> tuple[Token, dict[str, Any]]:
        return items[0], {"_fixtures": [pair for group in items[1:] for pair in group]}

    def objects(self, items: list[Any]) -> tuple[Token, dict[str, Any]]:
        return items[0], {"_objects": [pair for group in items[1:] for pair in group]}

    def typed(self, items: list[Token]) -> list[tuple[Token, Token]]:
        category = items[-1]
        return [(name, category) for name in items[:-2]]

    def obj_of_interest(self, items: list[Token]) -> tuple[Token, dict[str, Any]]:
        names = items[1:]
        return items[0], {
            "obj_of_interest": tuple(str(n) for n in names),
            "_interest_spans": tuple(_span(n) for n in names),
        }

    def init(self, items: list[Any]) -> tuple[Token, dict[str, Any]]:
        return items[0], {"init": tuple(items[1:])}

    def goal(self, items: list[Any]) -> tuple[Token, dict[str, Any]]:
        formula = items[1]
        if formula_depth(formula) > MAX_GOAL_DEPTH:
            raise _Located(f"goal nested deeper than {MAX_GOAL_DEPTH} levels", _span(items[0]))
        return items[0], {"goal": formula}

    # -- formulas ------------------------------------------------------------------------

    def atom(self, items: list[Token]) -> Atom:
        head = items[0]
        return Atom.model_construct(
            predicate=str(head),
            args=tuple(str(a) for a in items[1:]),
            span=_span(head),
            arg_spans=tuple(_span(a) for a in items[1:]),
        )

    def and_(self, items: list[Any]) -> And:
        return And.model_construct(children=tuple(items[1:]), span=_span(items[0]))

    def or_(self, items: list[Any]) -> Or:
        return Or.model_construct(children=tuple(items[1:]), span=_span(items[0]))

    def not_(self, items: list[Any]) -> Not:
        return Not.model_construct(child=items[1], span=_span(items[0]))


@lru_cache(maxsize=1)
def _parser() -> Lark:
    return Lark(
        GRAMMAR.read_text(encoding="utf-8"),
        parser="lalr",
        lexer="contextual",
        transformer=_ToScene(),
        cache=False,
    )


# -- lark errors → BDDLError ---------------------------------------------------------------


def _describe(expected: Iterable[str]) -> list[str]:
    return sorted({_TERMINAL_TEXT.get(t, t) for t in expected})


def _word_at(text: str, pos: int) -> str:
    match = re.compile(r"[^\s()]+").match(text, pos)
    return match.group(0) if match else text[pos : pos + 1]


def _syntax_message(found: str, expected: set[str], raw: str = "") -> str:
    if expected and expected <= set(_SECTION_KEYWORDS) and raw.startswith(":"):
        return f"unknown section {raw!r}"
    if expected and expected <= set(_REGION_KEYS) and raw.startswith(":"):
        return f"unknown region key {raw!r}"
    if expected and expected <= _END:
        return f"unexpected {found} after the end of (define …): unbalanced parentheses"
    if found == "the end of the file":
        return "unexpected end of file (unbalanced parentheses?); expected " + " or ".join(
            _describe(expected)
        )
    if "DASH" in expected and found == "')'":
        return "names need a type: expected '-' and a type before ')'"
    return f"unexpected {found}; expected " + " or ".join(_describe(expected))


def _end_position(text: str) -> tuple[int, int]:
    lines = text.split("\n")
    return len(lines), len(lines[-1]) + 1


def _shown(found: str) -> str:
    """How to name an offending word: itself, or its first character that is not plain ASCII."""
    odd = next((c for c in found if not (c.isascii() and c.isprintable())), None)
    return f"character {odd!r}" if odd is not None else repr(found)


def _syntax_error(err: UnexpectedInput, text: str, file: str | None) -> BDDLError:
    if isinstance(err, UnexpectedCharacters):
        found = _word_at(text, err.pos_in_stream or 0)
        shown = _shown(found)
        return BDDLError(
            _syntax_message(shown, set(err.allowed or ()), found),
            file=file,
            line=err.line,
            column=err.column,
            expected=_describe(err.allowed or ()),
            text=text,
        )
    if isinstance(err, UnexpectedToken) and err.token.type != "$END":
        token = err.token
        found = _shown(str(token))
        return BDDLError(
            _syntax_message(found, set(err.expected), str(token)),
            file=file,
            line=token.line,
            column=token.column,
            expected=_describe(err.expected),
            text=text,
        )
    expected = set(getattr(err, "expected", ()) or ())
    line, column = _end_position(text)
    return BDDLError(
        _syntax_message("the end of the file", expected),
        file=file,
        line=line,
        column=column,
        expected=_describe(expected),
        text=text,
    )


# -- public entry points -------------------------------------------------------------------


def parse_bddl(text: str, source: str | os.PathLike[str] | None = None, *, strict: bool = False) -> Scene:
    """Parse BDDL text into a `Scene`, raising `BDDLError` (with position) for any fault.

    Faults that LIBERO itself runs (a region with an undeclared target, an inverted range)
    are `BDDLWarning`s, or errors with ``strict=True``. ``source`` names the file in messages.
    """
    file = os.fspath(source) if source is not None else None
    lexed = text.translate(_ASCII_LOWER)
    try:
        scene = _parser().parse(lexed)
    except _Located as err:
        raise BDDLError.at(err.span, err.message, file=file, text=text, expected=err.expected) from None
    except (UnexpectedInput, UnexpectedEOF) as err:
        raise _syntax_error(err, text, file) from None
    assert isinstance(scene, Scene)
    for issue in scene_issues(scene):
        lenient = issue.doubtful and not strict
        located = BDDLError.at(
            issue.span,
            issue.message,
            file=file,
            text=text,
            expected=issue.expected,
            severity="warning" if lenient else "error",
        )
        if not lenient:
            raise located
        warnings.warn(BDDLWarning(located), stacklevel=2)
    if file is not None:
        scene = scene.model_copy(update={"source": file})
    return scene


def load_bddl(path: str | os.PathLike[str], *, strict: bool = False) -> Scene:
    """Read and parse a BDDL file; any fault (unreadable, not UTF-8, malformed) is a `BDDLError`."""
    file = os.fspath(path)
    try:
        data = Path(file).read_bytes()
    except OSError as err:
        raise BDDLError(f"cannot read file: {err.strerror or err}", file=file) from None
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as err:
        line = data.count(b"\n", 0, err.start) + 1
        column = err.start - (data.rfind(b"\n", 0, err.start) + 1) + 1
        shown = data.decode("utf-8", errors="replace")
        raise BDDLError(
            f"not UTF-8 text: invalid byte 0x{data[err.start]:02x}",
            file=file,
            line=line,
            column=column,
            expected=("UTF-8 text",),
            text=shown,
        ) from None
    return parse_bddl(text, file, strict=strict)
