"""The mutants of `make mutants` stay applicable: each search text occurs exactly once in its file, and each
test it names exists.  (Whether the tests kill it is `make mutants`' job, minutes long; a stale entry is
found here in milliseconds, so that a refactor that moves a claim's code fails `make test`.)"""

from __future__ import annotations

import ast
import tomllib
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
MUTANTS = tomllib.loads((ROOT / "scripts" / "mutants.toml").read_text(encoding="utf-8"))["mutant"]


def _functions(path: Path) -> set[str]:
    return {n.name for n in ast.walk(ast.parse(path.read_text(encoding="utf-8"))) if isinstance(n, ast.FunctionDef)}


@pytest.mark.parametrize("mutant", MUTANTS, ids=[m["name"] for m in MUTANTS])
def test_every_mutant_applies_once_and_names_tests_that_exist(mutant):
    text = (ROOT / mutant["file"]).read_text(encoding="utf-8")
    assert text.count(mutant["search"]) == 1, f"{mutant['name']}: its search text is stale"
    for test in mutant["tests"]:   # a test file, or one test of it
        file, _, name = test.partition("::")
        assert (ROOT / file).is_file(), f"{mutant['name']}: no test file {file}"
        function = name.split("[")[0].rpartition("::")[2]   # a test, or a class's: "TestOne::test_two"
        assert not name or function in _functions(ROOT / file), f"{mutant['name']}: no test {test}"


def test_the_development_guide_counts_the_mutants():
    assert f"Each of the {len(MUTANTS)} mutants in" in (ROOT / "docs" / "development.md").read_text(encoding="utf-8")
