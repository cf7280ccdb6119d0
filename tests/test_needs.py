"""No silent skips in CI: a test whose system dependency is missing skips on a developer's machine and
fails under CI=true (`tests/needs.py`); every skip in the suite goes through that helper, and `.ci/run`
sets CI=true."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

import needs

TESTS = Path(__file__).resolve().parent


def outcome(call) -> tuple[str, str]:
    """What `call` raised, by name and message, caught whatever it is: a skip raised here must not skip this
    test (pytest.raises would let a Skipped through, and the test would pass as skipped)."""
    try:
        call()
    except BaseException as exc:   # Failed and Skipped are BaseExceptions
        return type(exc).__name__, str(exc)
    return "returned", ""


@pytest.mark.parametrize("value", ["true", "1", "yes", "TRUE"])
def test_a_missing_dependency_fails_under_ci(monkeypatch, value):
    monkeypatch.setenv("CI", value)
    assert outcome(lambda: needs.missing("chromium", "not on PATH")) == (
        "Failed", f"missing chromium (not on PATH); scripts/system-deps.sh installs the system packages.  "
                  f"CI={value!r}: a missing dependency fails the test instead of skipping it")


@pytest.mark.parametrize("value", [None, "", "0", "false", "no"])
def test_a_missing_dependency_skips_on_a_developers_machine(monkeypatch, value):
    if value is None:
        monkeypatch.delenv("CI", raising=False)
    else:
        monkeypatch.setenv("CI", value)
    assert outcome(lambda: needs.missing("EGL", "no display")) == (
        "Skipped", "missing EGL (no display); scripts/system-deps.sh installs the system packages")


SKIPS = ("skip", "skipif", "importorskip", "xfail")


def skips_outside_the_helper(folder: Path) -> list[str]:
    """Every call of pytest.skip / importorskip / xfail, and every skip or skipif mark, in the test files
    other than needs.py."""
    found: list[tuple[str, int, str]] = []
    for path in sorted(folder.glob("*.py")):
        if path.name == "needs.py":
            continue
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            used = [node.func] if isinstance(node, ast.Call) else []
            if isinstance(node, (ast.FunctionDef, ast.ClassDef)):
                used += node.decorator_list
            found += [(path.name, u.lineno, u.attr) for u in used if isinstance(u, ast.Attribute) and u.attr in SKIPS]
    return [f"{name}:{line} {attr}" for name, line, attr in sorted(found)]


def test_every_skip_goes_through_the_helper(tmp_path):
    assert skips_outside_the_helper(TESTS) == []
    (tmp_path / "test_sneaky.py").write_text("import pytest\n\n\ndef test_x():\n    pytest.skip('no browser')\n\n\n"
                                             "@pytest.mark.skip\ndef test_y():\n    pass\n")
    assert skips_outside_the_helper(tmp_path) == ["test_sneaky.py:5 skip", "test_sneaky.py:8 skip"]


def test_ci_runs_the_tests_with_ci_set():
    script = (TESTS.parent / ".ci" / "run").read_text(encoding="utf-8").splitlines()
    assert "export CI=true" in script
    assert script.index("export CI=true") < next(i for i, line in enumerate(script) if line.startswith("make test"))
