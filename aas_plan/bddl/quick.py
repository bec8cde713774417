"""A quick reader for well-formed BDDL: a regex scan of each line (each distinct line once) into
nested lists, then `build`.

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

#: One token per match within a line, after blanks: a comment, '(', ')' or a word.
_TOKEN = re.compile(r"[ \t\f\r]*(?:;[^\n]*|(\()|(\))|([^\s();]+))")
#: Blanks that lark's grammar does not skip (its blanks are space, tab, newline, CR and FF):
#: this reader would, so a text with any of them is left to lark to report (each line is
#: searched once, when it is first scanned).
_UNREAD = re.compile(r"[^\S \t\n\r\f]")
_NAME = re.compile(NAME_PATTERN)


class _Decline(Exception):
    """The text is not in the shape this reader takes; lark reads it instead."""


#: A list: the word for its '(' (text "("), then its items (words are tuples, lists are lists).
Items = list[Any]


#: A line's tokens, ``(text, column)``: a word, "(" or ")" (never a word: words hold neither).
Tokens = tuple[tuple[str, int], ...]
#: The tokens of lines read before. LIBERO's 724 files have 94 k lines but only 1,162 distinct
#: ones (the same region, fixture and atom lines in file after file), so most lines are looked up
#: rather than scanned. At most `_LINES_KEPT` lines are kept, then it starts again.
_LINES: dict[str, Tokens] = {}
_LINES_KEPT = 1 << 14


def _tokens(line: str) -> Tokens:
    """A line not in `_LINES` yet: its tokens (1-based columns), scanned and kept there."""
    if _UNREAD.search(line):
        raise _Decline
    tokens = tuple(
        (m.group(3) or m.group(1) or m.group(2), m.start(m.lastindex or 0) + 1)
        for m in _TOKEN.finditer(line)
        if m.lastindex
    )
    if len(_LINES) >= _LINES_KEPT:
        _LINES.clear()
    _LINES[line] = tokens
    return tokens


def _nest(text: str) -> Items:
    """The text's top-level items; each word as ``(text, line, column)``."""
    top: Items = [("(", 1, 1)]
    stack: list[Items] = []
    current = top
    lines = _LINES
    for number, line in enumerate(text.split("\n"), 1):
        tokens = lines.get(line)
        if tokens is None:
            tokens = _tokens(line)
        for word, column in tokens:
            if word == "(":
                inner: Items = [("(", number, column)]
                current.append(inner)
                stack.append(current)
                current = inner
            elif word == ")":
                if not stack:
                    raise _Decline
                current = stack.pop()
            else:
                current.append((word, number, column))
    if stack:
        raise _Decline
    return top


def _is_word(item: Any) -> TypeGuard[build.Word]:
    return type(item) is tuple


def _words(items: Items) -> list[build.Word]:
    if not all(type(i) is tuple for i in items):
        raise _Decline
    return items


#: Words already found to be NAMEs (a file names each of its objects many times).
_NAMES: set[str] = set()


def _is_name(item: Any) -> bool:
    if type(item) is not tuple:
        return False
    if item[0] in _NAMES:
        return True
    if not _NAME.fullmatch(item[0]):
        return False
    if len(_NAMES) >= _LINES_KEPT:
        _NAMES.clear()
    _NAMES.add(item[0])
    return True


def _name(item: Any) -> build.Word:
    if not _is_name(item):
        raise _Decline
    result: build.Word = item
    return result


def _names(items: Items) -> list[build.Word]:
    for item in items:
        if not _is_name(item):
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


def _number_lists(item: Any) -> list[build.Numbers]:
    """``( ( numbers ) … )``: the one list after a ranges or yaw keyword."""
    if type(item) is not list:
        raise _Decline
    out: list[build.Numbers] = []
    for box in item[1:]:
        if type(box) is not list:
            raise _Decline
        words = box[1:]
        for word in words:
            if type(word) is not tuple:
                raise _Decline
        out.append((box[0], words))
    return out


def _region_key(item: Any) -> build.RegionKey:
    """``( :KEY … )`` inside a region: one list after the keyword (a name, or numbers)."""
    if type(item) is not list or len(item) != 3 or type(item[1]) is not tuple:
        raise _Decline
    keyword, value = item[1], item[2]
    key = keyword[0]
    if key == ":target":
        return build.target(keyword, _name(value))
    if key == ":ranges":
        return build.ranges(keyword, _number_lists(value))
    if key == ":yaw_rotation":
        return build.yaw_rotation(keyword, _number_lists(value))
    if key == ":rgba":
        return build.rgba(keyword, _numbers(value))
    raise _Decline


def _region(item: Any) -> Region:
    if type(item) is not list or len(item) < 2:
        raise _Decline
    return build.region(_name(item[1]), [_region_key(k) for k in item[2:]])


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
