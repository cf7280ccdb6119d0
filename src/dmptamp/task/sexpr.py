"""PDDL text → s-expressions: tokens and parenthesised lists that remember their lines, with a file:line
error for every unbalanced or misplaced parenthesis."""

from __future__ import annotations

import re
from typing import TypeAlias

from dmptamp.errors import PDDLError

_TOKEN = re.compile(r"[()]|[^\s()]+")
UNSUPPORTED_FORMULAS = ("or", "imply", "exists", "forall", "when", "increase", "decrease", "assign")
MAX_DEPTH = 200  # the readers recurse; a deeper file is refused before they see it


class Token(str):
    """A lower-cased word of the input that remembers its line."""

    line: int

    def __new__(cls, text: str, line: int) -> Token:
        token = super().__new__(cls, text)
        token.line = line
        return token

    def __reduce__(self) -> tuple[type[Token], tuple[str, int]]:   # with its line: a task read from a file
        return Token, (str(self), self.line)                            # travels to worker processes


class SList(list["SExpr"]):
    """A parenthesised list of the input (tokens and lists) that remembers the line of its '('."""

    def __init__(self, line: int) -> None:
        super().__init__()
        self.line = line


SExpr = Token | SList
Plain: TypeAlias = "str | list[Plain]"   # an expression as nested lists of plain strings


class _Builder:
    """The lists of one file as its tokens arrive: the open ones on a stack, and the top one once closed."""

    def __init__(self, path: str) -> None:
        self.path = path
        self.stack: list[SList] = []
        self.top: SList | None = None

    def fail(self, lineno: int, message: str) -> PDDLError:
        return PDDLError(f"{self.path}:{lineno}: {message}")

    def feed(self, word: str, lineno: int) -> None:
        if self.top is not None:
            raise self.fail(lineno, f"unexpected '{word}' after the end of the definition")
        if word == "(":
            self.open(lineno)
        elif word == ")":
            if not self.stack:
                raise self.fail(lineno, "unmatched ')'")
            closed = self.stack.pop()
            if not self.stack:
                self.top = closed
        elif not self.stack:
            raise self.fail(lineno, f"expected '(' to start the definition, got '{word}'")
        else:
            self.stack[-1].append(Token(word.lower(), lineno))

    def open(self, lineno: int) -> None:
        if len(self.stack) >= MAX_DEPTH:
            raise self.fail(lineno, f"expressions nested more than {MAX_DEPTH} deep; "
                                    "no grid task needs that, check the parentheses")
        opened = SList(lineno)
        if self.stack:
            self.stack[-1].append(opened)
        self.stack.append(opened)


def read_sexpr(text: str, path: str) -> SList:
    """Parse the one top-level parenthesised expression of a PDDL file; ';' starts a comment."""
    builder = _Builder(path)
    for lineno, line in enumerate(text.splitlines(), start=1):
        for match in _TOKEN.finditer(line.split(";", 1)[0]):
            builder.feed(match.group(), lineno)
    if builder.stack:
        unclosed = _missing_paren(builder.stack[0]) or builder.stack[-1]
        raise PDDLError(f"{path}:{unclosed.line}: '(' is never closed; add the missing ')'")
    if builder.top is None:
        raise PDDLError(f"{path}: empty file, expected (define ...)")
    return builder.top


_CONNECTIVES = ("define", "and", "not", *UNSUPPORTED_FORMULAS)


def _missing_paren(expr: SList) -> SList | None:
    """Where a ')' is missing, when the file ends unbalanced.

    The '(' left open at the end is usually the outermost one, far from the mistake: a list
    missing its ')' swallows what follows it.  In PDDL two things cannot swallow anything: an atom
    or a parameter list (a list starting with a name or variable that is not a connective) holds
    no lists, and only `define` holds sections like `(:init …)`.  The first list breaking either
    rule is the one that is not closed.
    """
    for item in expr:
        if isinstance(item, SList):
            head = expr[0] if expr else None
            atom_like = isinstance(head, Token) and not head.startswith(":") and head not in _CONNECTIVES
            section = bool(item) and isinstance(item[0], Token) and item[0].startswith(":")
            if atom_like or (section and head != "define"):
                return expr
            inner = _missing_paren(item)
            if inner is not None:
                return inner
    return None


def plain(expr: SExpr) -> Plain:
    """The expression as plain nested lists of plain strings (what Fast Downward's parser takes)."""
    if isinstance(expr, SList):
        return [plain(item) for item in expr]
    return str(expr)
