"""A quick reader for well-formed BDDL: one regex pass into nested lists, then `build`.

The grammar (``bddl.lark``) is the definition of the dialect; lark's LALR reads any file and
says what is wrong with a bad one, at about 3 µs a token. This reader takes the common case (a
file the grammar accepts, in printable ASCII) at a fraction of that, and answers ``None`` the
moment anything is not as the grammar's rules would read it (a character outside printable
ASCII, a list of an unexpected shape, a word that is not a NAME where one is needed, or an error
from `build`). ``parse_bddl`` then hands the text to lark, so every error message still comes
from the grammar. Tests check, on every LIBERO file and on thousands of corrupted ones, that a
scene read here equals lark's in every field and span.
"""

from __future__ import annotations

import gc
import re
from collections.abc import Callable
from typing import Any, TypeGuard

from aas_plan.bddl import build
from aas_plan.bddl.model import Scene
from aas_plan.bddl.nodes import NAME_PATTERN, Atom, Formula, Region

#: One token per match, after blanks: a newline, a comment, '(', ')' or a word.
_TOKEN = re.compile(r"[ \t\f\r]*(?:(\n)|;[^\n]*|(\()|(\))|([^\s();]+))")
#: Blanks that lark's grammar does not skip (its blanks are space, tab, newline, CR and FF):
#: this reader would, so a text with any of them is left to lark to report.
_UNREAD = re.compile(r"[^\S \t\n\r\f]")
_NAME = re.compile(NAME_PATTERN)


class _Decline(Exception):
    """The text is not in the shape this reader takes; lark reads it instead."""


#: A list: the word for its '(' (text "("), then its items (words are tuples, lists are lists).
Items = list[Any]


def _nest(text: str) -> Items:
    """The text's top-level items; each word as ``(text, line, column)``."""
    top: Items = [("(", 1, 1)]
    stack: list[Items] = []
    current = top
    line, line_start = 1, 0
    for match in _TOKEN.finditer(text):
        kind = match.lastindex
        if kind == 4:
            start = match.start(4)
            current.append((match.group(4), line, start - line_start + 1))
        elif kind == 2:
            start = match.start(2)
            inner: Items = [("(", line, start - line_start + 1)]
            current.append(inner)
            stack.append(current)
            current = inner
        elif kind == 3:
            if not stack:
                raise _Decline
            current = stack.pop()
        elif kind == 1:
            line, line_start = line + 1, match.end(1)
    if stack:
        raise _Decline
    return top


def _is_word(item: Any) -> TypeGuard[build.Word]:
    return type(item) is tuple


def _words(items: Items) -> list[build.Word]:
    if not all(type(i) is tuple for i in items):
        raise _Decline
    return items


def _name(item: Any) -> build.Word:
    if type(item) is not tuple or not _NAME.fullmatch(item[0]):
        raise _Decline
    result: build.Word = item
    return result


def _names(items: Items) -> list[build.Word]:
    for item in items:
        if type(item) is not tuple or not _NAME.fullmatch(item[0]):
            raise _Decline
    return items


def _list(item: Any, size: int | None = None) -> Items:
    """A list (with ``size`` items after its '(' when given)."""
    if type(item) is not list or (size is not None and len(item) != size + 1):
        raise _Decline
    result: Items = item
    return result


def _one_name(items: Items) -> build.Word:
    if len(items) != 2:
        raise _Decline
    return _name(items[1])


def _numbers(item: Any) -> build.Numbers:
    box = _list(item)
    return box[0], _words(box[1:])


def _number_lists(items: Items) -> list[build.Numbers]:
    """``( ( numbers ) … )``: the one list after a ranges or yaw keyword."""
    if len(items) != 2:
        raise _Decline
    return [_numbers(n) for n in _list(items[1])[1:]]


def _region_key(item: Any) -> build.RegionKey:
    key = _list(item)
    if len(key) < 2 or not _is_word(key[1]):
        raise _Decline
    keyword = key[1]
    rest = key[1:]
    if keyword[0] == ":target":
        return build.target(keyword, _one_name(rest))
    if keyword[0] == ":ranges":
        return build.ranges(keyword, _number_lists(rest))
    if keyword[0] == ":yaw_rotation":
        return build.yaw_rotation(keyword, _number_lists(rest))
    if keyword[0] == ":rgba" and len(rest) == 2:
        return build.rgba(keyword, _numbers(rest[1]))
    raise _Decline


def _region(item: Any) -> Region:
    region = _list(item)
    if len(region) < 2:
        raise _Decline
    return build.region(_name(region[1]), [_region_key(k) for k in region[2:]])


def _typed(items: Items) -> list[tuple[build.Word, build.Word]]:
    """``NAME+ - NAME`` groups, as the grammar's ``typed*`` reads them."""
    pairs: list[tuple[build.Word, build.Word]] = []
    names: list[build.Word] = []
    at, end = 0, len(items)
    while at < end:
        item = items[at]
        if type(item) is not tuple:
            raise _Decline
        if item[0] == "-":
            if not names or at + 1 == end:
                raise _Decline
            category = _name(items[at + 1])
            pairs.extend((name, category) for name in names)
            names = []
            at += 2
            continue
        names.append(_name(item))
        at += 1
    if names:
        raise _Decline
    return pairs


def _atom(item: Any) -> Atom:
    atom = _list(item)
    if len(atom) < 2:
        raise _Decline
    return build.atom(_name(atom[1]), _names(atom[2:]))


def _formula(item: Any) -> Formula:
    formula = _list(item)
    if len(formula) < 2 or not _is_word(formula[1]):
        raise _Decline
    head = formula[1]
    if head[0] == "and":
        return build.and_(head, [_formula(c) for c in formula[2:]])
    if head[0] == "or":
        return build.or_(head, [_formula(c) for c in formula[2:]])
    if head[0] == "not":
        if len(formula) != 3:
            raise _Decline
        return build.not_(head, _formula(formula[2]))
    return build.atom(_name(head), _names(formula[2:]))


def _goal(keyword: build.Word, items: Items) -> build.Section:
    if len(items) != 1:
        raise _Decline
    return build.goal(keyword, _formula(items[0]))


_SECTIONS: dict[str, Callable[[build.Word, Items], build.Section]] = {
    "problem": lambda k, rest: build.problem(k, _one_name([k, *rest])),
    ":domain": lambda k, rest: build.domain(k, _one_name([k, *rest])),
    ":requirements": lambda k, rest: build.requirements(k, _words(rest)),
    ":language": lambda k, rest: build.language(k, _words(rest)),
    ":regions": lambda k, rest: build.regions(k, [_region(r) for r in rest]),
    ":fixtures": lambda k, rest: build.declarations(k, _typed(rest)),
    ":objects": lambda k, rest: build.declarations(k, _typed(rest)),
    ":obj_of_interest": lambda k, rest: build.obj_of_interest(k, _names(rest)),
    ":init": lambda k, rest: build.init(k, [_atom(a) for a in rest]),
    ":goal": _goal,
}


def _section(item: Any) -> build.Section:
    section = _list(item)
    if len(section) < 2 or not _is_word(section[1]):
        raise _Decline
    read = _SECTIONS.get(section[1][0])
    if read is None:
        raise _Decline
    return read(section[1], section[2:])


def read(text: str) -> Scene | None:
    """The scene of lowercased BDDL text, or None when lark should read it (see the module)."""
    if _UNREAD.search(text):
        return None
    # A read allocates a few thousand small lists, tuples and nodes that all survive and form
    # no cycles; the cyclic collector would sweep the whole heap for them several times a file.
    collecting = gc.isenabled()
    gc.disable()
    try:
        top = _nest(text)
        if len(top) != 2:
            raise _Decline
        define = _list(top[1])
        if len(define) < 2 or not _is_word(define[1]) or define[1][0] != "define":
            raise _Decline
        return build.scene(define[1], [_section(s) for s in define[2:]])
    except (_Decline, build.Located, RecursionError):
        return None
    finally:
        if collecting:
            gc.enable()
