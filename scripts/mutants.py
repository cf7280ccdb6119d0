"""Curated mutation testing: every claim of the README that a test should hold, broken on purpose.

Each mutant of `scripts/mutants.toml` is one search/replace in one file.  It is applied to a temporary
copy of the repository (never to the work tree), and only the tests it names run, with ``-x -q`` and
PYTHONPATH pointing at the copy's ``src`` (the virtualenv's editable install points at the work tree;
PYTHONPATH comes first, which is checked).  A mutant is *killed* when its tests fail, and *survives*
when they pass.  Before any mutant, the named tests run once on the unmutated copy: they must pass,
or a kill would mean nothing.

    python scripts/mutants.py              # all mutants, two at a time (make mutants)
    python scripts/mutants.py NAME …       # only these
    python scripts/mutants.py --list       # names, files and claims

Exit status 0 only if every mutant was killed; 1 if one survived, its patch no longer applies (its
`search` text does not occur exactly once: a refactor made it stale), the patched file does not compile,
its tests cannot be collected, or the tests fail on the unmutated code.
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import tempfile
import time
import tomllib
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
MUTANTS = Path(__file__).resolve().with_name("mutants.toml")
IGNORED = shutil.ignore_patterns(".git", ".venv", "__pycache__", ".pytest_cache", ".hypothesis", ".mypy_cache",
                                 ".ruff_cache", "*.egg-info", "results", "*.pyc")
PYTEST = ["-x", "-q", "-p", "no:cacheprovider", "--no-header"]


@dataclass(frozen=True)
class Mutant:
    name: str
    file: str
    claim: str
    search: str
    replace: str
    tests: tuple[str, ...]


@dataclass(frozen=True)
class Outcome:
    mutant: Mutant
    result: str        # killed, SURVIVED, STALE, BROKEN, ERROR
    seconds: float
    detail: str = ""

    @property
    def ok(self) -> bool:
        return self.result == "killed"


def read_mutants(path: Path = MUTANTS) -> list[Mutant]:
    entries = tomllib.loads(path.read_text(encoding="utf-8"))["mutant"]
    mutants = [Mutant(e["name"], e["file"], e["claim"], e["search"], e["replace"], tuple(e["tests"])) for e in entries]
    names = [m.name for m in mutants]
    duplicates = sorted({n for n in names if names.count(n) > 1})
    if duplicates:
        raise SystemExit(f"mutants.toml: duplicate names {', '.join(duplicates)}")
    for m in mutants:
        if not m.tests or m.search == m.replace:
            raise SystemExit(f"mutants.toml: {m.name} needs tests and a replace that differs from its search")
    return mutants


def copy_repository(source: Path, into: Path) -> Path:
    """The work tree without its virtualenv, git data and caches (no __pycache__: nothing stale to import)."""
    target = into / "repo"
    shutil.copytree(source, target, ignore=IGNORED, symlinks=True)
    return target


def environment(copy: Path) -> dict[str, str]:
    env = dict(os.environ)
    env["PYTHONPATH"] = str(copy / "src") + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH") else "")
    env["PYTHONDONTWRITEBYTECODE"] = "1"   # a restored file is never shadowed by the mutant's bytecode
    return env


def imported_from(copy: Path) -> str:
    """Where `import dmptamp` comes from with the copy's environment: it must be the copy."""
    done = subprocess.run([sys.executable, "-c", "import dmptamp; print(dmptamp.__file__)"], cwd=copy,
                          env=environment(copy), capture_output=True, text=True, check=False)
    where = done.stdout.strip()
    if done.returncode != 0 or not Path(where).resolve().is_relative_to((copy / "src").resolve()):
        raise SystemExit(f"dmptamp is imported from {where or done.stderr.strip()}, not from the copy {copy / 'src'}")
    return where


def pytest(copy: Path, tests: tuple[str, ...], timeout: float) -> subprocess.CompletedProcess[str]:
    """The tests named in an argument file (pytest's `@FILE`), not on the command line: `ray stop`, which a
    Ray test runs, kills every process whose command line holds 'monitor.py' (test_sim_monitor.py does)."""
    with tempfile.NamedTemporaryFile("w", suffix=".args", dir=copy, delete=False) as named:
        named.write("\n".join(tests) + "\n")
    try:
        return subprocess.run([sys.executable, "-m", "pytest", *PYTEST, f"@{named.name}"], cwd=copy,
                              env=environment(copy), capture_output=True, text=True, timeout=timeout, check=False)
    finally:
        Path(named.name).unlink()


def last_line(done: subprocess.CompletedProcess[str]) -> str:
    """The first failure pytest summarises (FAILED/ERROR node - reason), else its last line."""
    lines = [line.strip() for line in (done.stdout + done.stderr).splitlines() if line.strip()]
    failed = [line for line in lines if line.startswith(("FAILED ", "ERROR "))]
    return (failed or lines or [f"exit {done.returncode}"])[0 if failed else -1][:160]


def run_mutant(m: Mutant, copy: Path, timeout: float) -> Outcome:
    start = time.perf_counter()
    path = copy / m.file
    try:
        original = path.read_text(encoding="utf-8")
    except OSError as exc:
        return Outcome(m, "STALE", 0.0, f"cannot read {m.file}: {exc.strerror}")
    found = original.count(m.search)
    if found != 1:
        return Outcome(m, "STALE", 0.0, f"the search text occurs {found} times in {m.file}, not once")
    mutated = original.replace(m.search, m.replace)
    try:
        compile(mutated, str(path), "exec")
    except SyntaxError as exc:
        return Outcome(m, "BROKEN", 0.0, f"the patched {m.file} does not compile: {exc}")
    path.write_text(mutated, encoding="utf-8")
    try:
        done = pytest(copy, m.tests, timeout)
    except subprocess.TimeoutExpired:
        return Outcome(m, "ERROR", time.perf_counter() - start, f"tests ran past {timeout:.0f} s")
    finally:
        path.write_text(original, encoding="utf-8")
    seconds = time.perf_counter() - start
    if done.returncode == 0:
        return Outcome(m, "SURVIVED", seconds, last_line(done))
    if done.returncode == 1:            # tests ran and failed
        return Outcome(m, "killed", seconds, last_line(done))
    return Outcome(m, "ERROR", seconds, f"pytest exit {done.returncode}: {last_line(done)}")


def baseline(mutants: list[Mutant], copy: Path, timeout: float) -> tuple[bool, float, str]:
    """Every named test on the unmutated copy: all must be found and pass.

    They run in one go, so their time limit is `timeout` per ten mutants (300 s for all 137 ran out on a
    loaded machine); running out is a failed baseline, said in one line.
    """
    tests = tuple(dict.fromkeys(t for m in mutants for t in m.tests))
    start = time.perf_counter()
    limit = timeout * max(1.0, len(mutants) / 10)
    try:
        done = pytest(copy, tests, limit)
    except subprocess.TimeoutExpired:
        return False, time.perf_counter() - start, f"the unmutated tests ran past {limit:.0f} s"
    return done.returncode == 0, time.perf_counter() - start, (done.stdout + done.stderr).strip()


def table(outcomes: list[Outcome]) -> str:
    rows = [("mutant", "file", "what it breaks", "tests run", "result", "s")]
    for o in outcomes:
        tests = ", ".join(t.removeprefix("tests/") for t in o.mutant.tests)
        rows.append((o.mutant.name, o.mutant.file.removeprefix("src/dmptamp/"), o.mutant.claim, tests,
                     o.result, f"{o.seconds:.1f}"))
    widths = [max(len(r[i]) for r in rows) for i in range(len(rows[0]))]

    def line(cells: tuple[str, ...]) -> str:
        return "| " + " | ".join(c.ljust(w) for c, w in zip(cells, widths, strict=True)) + " |"

    return "\n".join([line(rows[0]), "|" + "|".join("-" * (w + 2) for w in widths) + "|", *map(line, rows[1:])])


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("names", nargs="*", help="run only these mutants")
    parser.add_argument("--list", action="store_true", help="list the mutants and exit")
    parser.add_argument("--jobs", type=int, default=2, help="mutants run at a time, each in its own copy (default 2)")
    parser.add_argument("--timeout", type=float, default=300.0, help="seconds per test run (default 300)")
    parser.add_argument("--source", type=Path, default=ROOT, help="the repository to copy (default: this one)")
    parser.add_argument("--file", type=Path, default=MUTANTS, help="the mutants (default: scripts/mutants.toml)")
    args = parser.parse_args(argv)
    mutants = read_mutants(args.file)
    if args.list:
        for m in mutants:
            print(f"{m.name:<28} {m.file:<40} {m.claim}")
        return 0
    unknown = sorted(set(args.names) - {m.name for m in mutants})
    if unknown:
        print(f"unknown mutants: {', '.join(unknown)}", file=sys.stderr)
        return 2
    chosen = [m for m in mutants if not args.names or m.name in args.names]
    started = time.perf_counter()
    jobs = max(1, min(args.jobs, len(chosen)))
    with tempfile.TemporaryDirectory(prefix="dmptamp-mutants-") as tmp:
        copies = [copy_repository(args.source.resolve(), Path(tmp) / f"worker{k}") for k in range(jobs)]
        for copy in copies:
            print(f"dmptamp imported from {imported_from(copy)}", flush=True)
        ok, seconds, output = baseline(chosen, copies[0], args.timeout)
        print(f"baseline: the {len({t for m in chosen for t in m.tests})} named test selections on the unmutated "
              f"copy {'pass' if ok else 'FAIL'} ({seconds:.1f} s)", flush=True)
        if not ok:
            print(output, file=sys.stderr)
            print("the tests must pass on the unmutated code before a mutant can mean anything", file=sys.stderr)
            return 1
        free = list(copies)

        def work(m: Mutant) -> Outcome:
            copy = free.pop()
            try:
                outcome = run_mutant(m, copy, args.timeout)
            finally:
                free.append(copy)
            print(f"  {outcome.result:<8} {m.name:<28} {outcome.seconds:5.1f} s  {outcome.detail}", flush=True)
            return outcome

        with ThreadPoolExecutor(max_workers=jobs) as pool:
            outcomes = list(pool.map(work, chosen))
    killed = sum(o.ok for o in outcomes)
    print()
    print(table(outcomes))
    print(f"\n{killed}/{len(outcomes)} mutants killed in {time.perf_counter() - started:.0f} s "
          f"({jobs} at a time)")
    bad = [o for o in outcomes if not o.ok]
    for o in bad:
        print(f"{o.result}: {o.mutant.name} ({o.mutant.file}): {o.detail}", file=sys.stderr)
    return 0 if not bad else 1


if __name__ == "__main__":
    sys.exit(main())
