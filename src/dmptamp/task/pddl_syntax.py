"""The checked pieces of PDDL: names, typed lists, atoms and conjunctions of literals, each failure a
PDDLError at a file and line (`Reader`); the fragment read is the one `task.pddl` describes."""

from __future__ import annotations

import re

from dmptamp.errors import PDDLError
from dmptamp.task.sexpr import UNSUPPORTED_FORMULAS, SExpr, SList, Token, plain

# An atom: the predicate's name followed by its arguments (objects, or variables in a schema),
# e.g. ("on", "cell11", "cube3").
Atom = tuple[str, ...]
# A literal of a conjunction: (positive, atom, line); (= t1 t2) is the atom ("=", t1, t2).
Literal = tuple[bool, Atom, int]

ROOT_TYPE = "object"
SUPPORTED_REQUIREMENTS = (":strips", ":typing", ":equality", ":negative-preconditions")
EQUALITY = "="  # the built-in predicate of :equality; a literal (= t1 t2) is kept as the atom ("=", t1, t2)
_NAME = re.compile(r"[a-z][a-z0-9_-]*\Z")
_VARIABLE = re.compile(r"\?[a-z][a-z0-9_-]*\Z")


def literal_text(positive: bool, atom: Atom) -> str:
    """A literal as PDDL text: (on a b), (not (on a b)), (= a b) or (not (= a b))."""
    text = f"({' '.join(atom)})"
    return text if positive else f"(not {text})"


class Reader:
    """Shared checks of one file; every failure is a PDDLError pointing at a line of `path`."""

    def __init__(self, path: str) -> None:
        self.path = path

    def fail(self, where: SExpr, message: str) -> PDDLError:
        return PDDLError(f"{self.path}:{where.line}: {message}")

    def word(self, expr: SExpr, what: str) -> Token:
        if not isinstance(expr, Token):
            raise self.fail(expr, f"expected {what}, got a list")
        if not _NAME.match(expr):
            raise self.fail(expr, f"'{expr}' is not a valid {what} "
                                  "(letters, digits, '-' and '_', starting with a letter)")
        return expr

    def list_(self, expr: SExpr | None, what: str, parent: SList) -> SList:
        if expr is None:
            raise self.fail(parent, f"missing {what}")
        if not isinstance(expr, SList):
            raise self.fail(expr, f"expected {what} in parentheses, got '{expr}'")
        return expr

    def header(self, top: SList, kind: str) -> Token:
        """`(define (KIND NAME) ...)`; returns NAME."""
        if not top or top[0] != "define":
            raise self.fail(top, f"expected (define ({kind} NAME) ...)")
        head = self.list_(top[1] if len(top) > 1 else None, f"({kind} NAME)", top)
        if len(head) != 2 or head[0] != kind:
            raise self.fail(head, f"expected ({kind} NAME)")
        return self.word(head[1], f"{kind} name")

    def sections(self, top: SList) -> list[tuple[Token, SList]]:
        """The `(:keyword ...)` sections after the header; only `:action` may come more than once."""
        result: list[tuple[Token, SList]] = []
        for item in top[2:]:
            section = self.list_(item, "a section like (:init ...)", top)
            if not section or not isinstance(section[0], Token) or not section[0].startswith(":"):
                raise self.fail(section, "expected a section starting with a keyword, like (:init ...)")
            if section[0] != ":action" and section[0] in (keyword for keyword, _ in result):
                raise self.fail(section, f"'{section[0]}' appears twice; merge the two sections")
            result.append((section[0], section))
        return result

    def requirements(self, section: SList) -> frozenset[str]:
        """The keywords of `(:requirements …)`, each one of SUPPORTED_REQUIREMENTS."""
        for item in section[1:]:
            if not isinstance(item, Token) or item not in SUPPORTED_REQUIREMENTS:
                *first, last = SUPPORTED_REQUIREMENTS
                raise self.fail(item, f"requirement '{plain(item)}' is not supported; dmptamp reads STRIPS domains "
                                      f"with {', '.join(first)} and {last}")
        return frozenset(map(str, section[1:]))

    def typed_list(self, items: list[SExpr], kind: str, variables: bool = False) -> list[tuple[Token, Token]]:
        """`a b - t c - u d` → [(a, t), (b, t), (c, u), (d, object)]; `kind` names one item ("object")."""
        what = f"{kind}s"
        result: list[tuple[Token, Token]] = []
        pending: list[Token] = []
        i = 0
        while i < len(items):
            item = items[i]
            if item == "-":
                if i + 1 == len(items):
                    raise self.fail(item, f"'-' must be followed by a type in the list of {what}")
                type_ = items[i + 1]
                if isinstance(type_, SList):
                    raise self.fail(type_, "'(either ...)' types are not supported; declare a common supertype")
                if not pending:
                    raise self.fail(item, f"'- {type_}' has no {what} before it")
                result += [(name, self.word(type_, "type name")) for name in pending]
                pending = []
                i += 2
                continue
            if not isinstance(item, Token):
                raise self.fail(item, f"expected a name in the list of {what}, got a list")
            if variables and not _VARIABLE.match(item):
                raise self.fail(item, f"expected a variable like ?x in the list of {what}, got '{item}'")
            if not variables:
                self.word(item, f"{kind} name")
            pending.append(item)
            i += 1
        return result + [(name, Token(ROOT_TYPE, name.line)) for name in pending]

    def atom(self, expr: SExpr, predicates: dict[str, tuple[str, ...]], terms: set[str]) -> Atom:
        """`(pred t1 … tn)` with a declared predicate of arity n and every term in `terms`."""
        if not isinstance(expr, SList) or not expr:
            raise self.fail(expr, f"expected an atom like (on cell11 cube1), got '{plain(expr)}'")
        head = expr[0]
        if not isinstance(head, Token):
            raise self.fail(expr, "expected a predicate name after '('")
        if head in UNSUPPORTED_FORMULAS:
            raise self.fail(head, f"'{head}' is not supported; dmptamp reads STRIPS: conjunctions of atoms")
        if head in ("and", "not"):
            raise self.fail(expr, f"expected an atom, got '({head} …)'; (not …) takes one atom, "
                                  "and (and …) only joins literals at the top")
        if head == EQUALITY:
            arity = 2
        elif head not in predicates:
            raise self.fail(head, f"unknown predicate '{head}' (declared: {', '.join(sorted(predicates)) or 'none'})")
        else:
            arity = len(predicates[head])
        args = expr[1:]
        if len(args) != arity:
            raise self.fail(expr, f"'{head}' takes {arity} argument(s), got {len(args)}")
        for arg in args:
            if not isinstance(arg, Token):
                raise self.fail(arg, f"expected a name as argument of '{head}', got a list")
            if arg not in terms:
                kind = "variable" if arg.startswith("?") else "object"
                hint = "declare it in :parameters" if kind == "variable" else "declare it in :objects or :constants"
                raise self.fail(arg, f"unknown {kind} '{arg}' in ({head} …); {hint}")
        return (str(head), *map(str, args))

    def conjunction(self, expr: SExpr, predicates: dict[str, tuple[str, ...]], terms: set[str], where: str,
                    requirements: frozenset[str]) -> list[Literal]:
        """Flatten `()`, a literal or `(and …)` into (positive, atom, line) triples.

        `where` is "effect" (atoms and (not atom): the add and delete lists), "precondition" or
        "goal" (atoms; (not atom) with :negative-preconditions; (= t1 t2) and (not (= t1 t2)) with
        :equality, both among the `requirements` declared).
        """
        if isinstance(expr, SList) and not expr:
            return []
        if isinstance(expr, SList) and expr[0] == "and":
            return [lit for part in expr[1:] for lit in self.conjunction(part, predicates, terms, where, requirements)]
        inner, positive = expr, True
        if isinstance(expr, SList) and expr[0] == "not":
            if len(expr) != 2:
                raise self.fail(expr, "(not …) takes exactly one atom")
            inner, positive = expr[1], False
        atom = self.atom(inner, predicates, terms)
        self.check_literal(expr, atom, positive, where, requirements)
        return [(positive, atom, expr.line)]

    def check_literal(self, expr: SExpr, atom: Atom, positive: bool, where: str, requirements: frozenset[str]) -> None:
        """Refuse a literal that `where` does not allow, or that needs a requirement not declared."""
        declare = "the domain" if where == "precondition" else "the domain or the problem"
        if atom[0] == EQUALITY:
            if where == "effect":
                raise self.fail(expr, "(= …) cannot be an effect; equality is tested in a precondition or goal")
            if ":equality" not in requirements:
                raise self.fail(expr, f"equality (= …) needs (:requirements :equality); add it to {declare}")
        elif not positive and where != "effect" and ":negative-preconditions" not in requirements:
            raise self.fail(expr, f"negative {where}s need (:requirements :negative-preconditions); "
                                  f"add it to {declare}")


def atoms_of(literals: list[Literal], positive: bool) -> dict[Atom, int]:
    """The atoms of the literals of one sign, equalities left out, each with its line (in their order)."""
    return {atom: line for sign, atom, line in literals if sign == positive and atom[0] != EQUALITY}


def pairs_of(literals: list[Literal], positive: bool) -> tuple[tuple[str, str], ...]:
    """The two terms of each (= t1 t2) (positive) or (not (= t1 t2)) among the literals."""
    return tuple((atom[1], atom[2]) for sign, atom, _ in literals if sign == positive and atom[0] == EQUALITY)


def check_type(reader: Reader, types: dict[str, str], type_: Token) -> None:
    if type_ != ROOT_TYPE and type_ not in types:
        raise reader.fail(type_, f"unknown type '{type_}' (declared: {', '.join(sorted(types)) or 'none'})")
