"""The `dmptamp` command line: a thin layer that parses arguments, calls the library and prints.

Every module in this package that defines ``register(subparsers)`` adds one sub-command; the
function it registers (``set_defaults(func=...)``) receives the parsed arguments and returns an
exit code.  Errors of type `DmptampError` become one line on stderr and their exit code.  `main` imports
the module of the command it is given alone (`dmptamp plan` starts in about two thirds of the time the
whole command line's parser takes to build); `--help` and a name that is no command build them all.
"""

from __future__ import annotations

import argparse
import errno
import importlib
import io
import os
import pkgutil
import sys
from typing import NoReturn, TextIO

from dmptamp import __version__
from dmptamp.errors import DmptampError, InputError
from dmptamp.io import check_distinct
from dmptamp.threads import single_blas_thread


class _Parser(argparse.ArgumentParser):
    """argparse exits with 2 on bad options already; keep its message to one line."""

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"{self.prog}: error: {message} (see '{self.prog} --help')\n")


DESCRIPTION = """\
Task and motion planning for rearranging cubes on a grid and blocks in towers: Fast Downward plans the
actions, a policy trained by PI^BB and Levenberg-Marquardt turns each into obstacle-avoiding DMP hand paths,
and MuJoCo executes them with a floating gripper, a Franka Panda, five more arms or your own MJCF arm,
replanning when the world differs."""

EPILOG = """\
start here:
  dmptamp demo                          train a policy (seconds), run the 20 tasks of thesis §3.4, write a report
  dmptamp run --task examples/swap.toml run your own task end to end in the simulator
  dmptamp plan --task FILE              plan it only (FILE: TOML, or a PDDL problem of the grid domain)

every --json takes a PATH, or '-' for stdout.  Exit codes: 0 success; 1 an action or run failed in the
world; 2 bad input (options, files, values); 3 no plan exists, or the planner ran out of time."""


def build_parser(command: str | None = None) -> argparse.ArgumentParser:
    """The parser of every sub-command, or of `command` alone: only its module is imported then (the others'
    imports, the simulator's among them, are most of a short command's start).  A `command` that names no
    sub-command gets every one, so that argparse lists them."""
    parser = _Parser(prog="dmptamp", description=DESCRIPTION, epilog=EPILOG,
                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--version", action="version", version=f"dmptamp {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    names = [m.name for m in sorted(pkgutil.iter_modules(__path__), key=lambda m: m.name) if not m.name.startswith("_")]
    for name in [command] if command in names else names:
        register = getattr(importlib.import_module(f"{__name__}.{name}"), "register", None)
        if register is not None:
            register(sub)
    if command is not None and command not in sub.choices:
        return build_parser()
    return parser


# The options that name files a command reads, and those it writes (`--json -` is stdout, no file).
INPUTS = ("task", "policy", "config", "domain", "problem", "spec", "demo")
OUTPUTS = ("json", "out", "video")


def check_distinct_paths(args: argparse.Namespace) -> None:
    """InputError when an output would overwrite an input or another output (`--json t.toml --task t.toml`), or
    is '-' where only --json means stdout (`--out -` wrote a file named '-')."""
    dashed = [name for name in OUTPUTS if name != "json" and "-" in _paths(getattr(args, name, None))]
    if dashed:
        raise InputError(f"--{dashed[0]} -: only --json writes to stdout ('-'); give a path")
    check_distinct([(kind, f"--{name.replace('_', '-')}", value) for kind, names in (("input", INPUTS),
                    ("output", OUTPUTS)) for name in names for value in _paths(getattr(args, name, None))
                    if value != "-"])


def _paths(value: object) -> list[str]:
    """The paths an option names: one, several (an option given more than once), or none."""
    if isinstance(value, str):
        return [value]
    return [v for v in value if isinstance(v, str)] if isinstance(value, list) else []


class _PipeSafe:
    """stdout that, once its reader has gone (`| head`), swallows the rest, so the command ends with its own
    exit code instead of a BrokenPipeError's; one that cannot be written (a full disk, `> /dev/full`; closed,
    `>&-`) is a one-line error, exit code 2."""

    def __init__(self, stream: TextIO | None) -> None:
        self.stream: TextIO = stream if stream is not None else _Closed()

    def write(self, text: str) -> int:
        try:
            return self.stream.write(text)
        except BrokenPipeError:
            self._gone()
            return len(text)
        except UnicodeEncodeError:
            raise
        except (OSError, ValueError) as exc:   # ValueError: a closed file
            raise self._unwritable(exc) from None

    def flush(self) -> None:
        try:
            self.stream.flush()
        except BrokenPipeError:
            self._gone()
        except (OSError, ValueError) as exc:
            raise self._unwritable(exc) from None

    def _unwritable(self, exc: OSError | ValueError) -> DmptampError:
        self._gone()   # the rest, and the interpreter's last flush, go nowhere: the error is said once
        why = exc.strerror if isinstance(exc, OSError) and exc.strerror else str(exc)
        return DmptampError(f"cannot write to standard output ({why}); redirect it to a file with room, or to "
                            "/dev/null")

    def _gone(self) -> None:
        self.stream = open(os.devnull, "w")   # stdout for the rest of the process

    def __getattr__(self, name: str) -> object:
        return getattr(self.stream, name)


class _Closed(io.StringIO):
    """What a closed stdout (`>&-`, sys.stdout None) is written to: every write fails as the stream's would."""

    def write(self, text: str) -> int:
        raise OSError(errno.EBADF, "it is closed")


def one_line(message: str) -> str:
    """An error message on one line: the line breaks and carriage returns of what it quotes (a path) escaped."""
    return message.replace("\r", "\\r").replace("\n", "\\n")


def main(argv: list[str] | None = None) -> int:
    single_blas_thread()
    argv = sys.argv[1:] if argv is None else argv
    parser = build_parser(argv[0] if argv and not argv[0].startswith("-") else None)
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    if not isinstance(sys.stdout, _PipeSafe):
        sys.stdout = _PipeSafe(sys.stdout)
    try:
        check_distinct_paths(args)
        code = int(args.func(args) or 0)
        sys.stdout.flush()   # here, not at the interpreter's exit: a full disk is then this command's error
        return code
    except DmptampError as exc:
        print(f"dmptamp: error: {one_line(str(exc))}", file=sys.stderr)
        return exc.exit_code
    except MemoryError:
        print("dmptamp: error: out of memory; ask for a smaller task, grid or configuration", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("dmptamp: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # the reader of stdout went away (e.g. `| head`): not an error of ours
        sys.stdout = open(os.devnull, "w")
        return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
