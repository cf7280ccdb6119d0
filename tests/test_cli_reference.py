"""The command reference in docs/usage.md against the command line's own parsers.

Every long option a command's parser takes is named in that command's section of the reference, and
every option a section's heading names is one the parser takes: `--help` and the reference cannot
drift apart. `demo [run options]` is documented by `run`'s section for the options it shares.
"""

from __future__ import annotations

import argparse
import re
from pathlib import Path

import pytest

from dmptamp.cli import build_parser

USAGE = Path(__file__).resolve().parents[1] / "docs" / "usage.md"
OPTION = re.compile(r"--[a-z][a-z0-9-]*")


def _subparsers(parser: argparse.ArgumentParser) -> dict[str, argparse.ArgumentParser]:
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            return dict(action.choices)
    return {}


def _commands() -> dict[str, argparse.ArgumentParser]:
    """Every leaf command, named as the reference names it ('run', 'bench planning')."""
    leaves: dict[str, argparse.ArgumentParser] = {}
    for name, parser in _subparsers(build_parser()).items():
        inner = _subparsers(parser)
        leaves.update({f"{name} {sub}": p for sub, p in inner.items()} if inner else {name: parser})
    return leaves


def _options(parser: argparse.ArgumentParser) -> set[str]:
    return {s for a in parser._actions for s in a.option_strings if s.startswith("--") and s != "--help"}


def _sections() -> dict[str, tuple[str, str]]:
    """Command name → (its headings, its whole section): the text from its headings to the next one."""
    text = USAGE.read_text(encoding="utf-8")
    heading = re.compile(r"(?m)^### `dmptamp ([^`]*)`$")
    names = set(_commands())
    sections: dict[str, tuple[str, str]] = {}
    found = list(heading.finditer(text))
    for i, match in enumerate(found):
        words = match.group(1).split()
        name = " ".join(words[:2]) if " ".join(words[:2]) in names else words[0]
        end = found[i + 1].start() if i + 1 < len(found) else len(text)
        body = text[match.start():end]
        body = body[:m.start()] if (m := re.search(r"(?m)^## ", body)) else body
        head, whole = sections.get(name, ("", ""))
        sections[name] = (head + match.group(1) + "\n", whole + body)
    return sections


def test_every_command_has_a_section_and_every_section_a_command() -> None:
    assert set(_sections()) == set(_commands())


@pytest.mark.parametrize("name", sorted(_commands()))
def test_every_option_of_a_command_is_in_its_section_of_the_reference(name: str) -> None:
    sections = _sections()
    text = sections[name][1] + (sections["run"][1] if "[run options]" in sections[name][0] else "")
    documented = set(OPTION.findall(text))
    assert _options(_commands()[name]) - documented == set()


@pytest.mark.parametrize("name", sorted(_commands()))
def test_every_option_a_heading_names_is_one_the_command_takes(name: str) -> None:
    named = set(OPTION.findall(_sections()[name][0]))
    assert named - _options(_commands()[name]) == set()


def test_the_check_sees_an_option_the_reference_leaves_out() -> None:
    """The check fails where it should: an option added to a parser and not to the reference."""
    parser = _commands()["report"]
    parser.add_argument("--not-in-the-reference")
    assert "--not-in-the-reference" in _options(parser) - set(OPTION.findall(_sections()["report"][1]))


def test_help_loads_neither_the_simulator_nor_the_baselines_solvers():
    """`dmptamp --help` (and every command's) stays fast: MuJoCo, Z3, OMPL, Ray and Gymnasium load when a
    command runs, not when the parser is built."""
    import subprocess
    import sys

    done = subprocess.run([sys.executable, "-X", "importtime", "-m", "dmptamp.cli", "--help"], capture_output=True,
                          text=True, timeout=60)
    assert done.returncode == 0, done.stderr[-2000:]
    loaded = {line.split("|")[-1].strip() for line in done.stderr.splitlines() if line.startswith("import time:")}
    assert not loaded & {"mujoco", "z3", "ompl", "ray", "gymnasium"}, sorted(loaded & {"mujoco", "z3", "ompl", "ray"})


def test_a_command_s_own_parser_is_the_one_of_the_whole_command_line():
    """`main` builds the parser of the command it is given alone (`build_parser(name)`): the same options,
    defaults and help as in the parser of every command; a name that is no command gets them all."""
    whole = _subparsers(build_parser())
    for name, parser in whole.items():
        alone = _subparsers(build_parser(name))
        assert list(alone) == [name]
        assert alone[name].format_help() == parser.format_help(), name
        assert _defaults(alone[name]) == _defaults(parser), name
    for other in ("common", "stacks", "nonsense", "--version"):
        assert list(_subparsers(build_parser(other))) == list(whole)


def _defaults(parser: argparse.ArgumentParser) -> dict[str, object]:
    """The values a command is run with when no option is given (its function by name: a lambda is made anew)."""
    values = {**{a.dest: a.default for a in parser._actions}, **parser._defaults}
    for inner in _subparsers(parser).values():
        values.update(_defaults(inner))
    return {k: f"{v.__module__}.{v.__qualname__}" if callable(v) else v for k, v in values.items()}


def test_a_short_command_loads_no_other_command():
    """`dmptamp plan` imports the plan command alone: not `run`'s, `demo`'s or `bench`'s modules."""
    import subprocess
    import sys

    code = ("import sys; from dmptamp.cli import main; code = main(['plan', '--random', '--seed', '1']); "
            "print(code, sorted(m for m in sys.modules if m.startswith('dmptamp.cli.') and m != 'dmptamp.cli.plan'))")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert done.returncode == 0, done.stderr[-2000:]
    assert done.stdout.strip().splitlines()[-1] == "0 ['dmptamp.cli.common']"
