"""The documentation site: every Python example of docs/ runs as it stands, and the command reference that
the site generates from the parsers names every command and option (`scripts/docs_hooks.py`).  The strict
build itself (a broken link or reference fails it) is `make docs`, which `make test` runs first."""

from __future__ import annotations

import re
import runpy
from pathlib import Path

import pytest

from dmptamp.cli import build_parser
from test_api import python
from test_cli_reference import _commands, _options

ROOT = Path(__file__).resolve().parents[1]
RAY = re.compile(r"--ray\b|\bray start\b|\bray=")


def one_ray_at_a_time(found: list[tuple[str, str]]) -> list[object]:
    """The examples as test parameters, those that start Ray marked `ray` (run one at a time: see pyproject)."""
    return [pytest.param(*b, marks=pytest.mark.ray) if RAY.search(b[1]) else b for b in found]


def examples() -> list[tuple[str, str]]:
    """(page, block) of every ```python block in docs/*.md but gymnasium.md's (`test_api` runs that one)."""
    found = []
    for page in sorted((ROOT / "docs").glob("*.md")):
        if page.name != "gymnasium.md":
            text = page.read_text(encoding="utf-8")
            found += [(page.name, block) for block in re.findall(r"```python\n(.*?)```", text, flags=re.S)]
    return found


def test_the_docs_have_their_examples():
    pages = ["demonstration.md", "own-arm.md", "reacting.md", "towers.md", "usage.md"]
    assert [page for page, _ in examples()] == pages


@pytest.fixture(scope="module")
def cache(tmp_path_factory, reduced_policy) -> Path:
    folder = tmp_path_factory.mktemp("policy-cache")
    reduced_policy.save(folder / "policy.npz")
    return folder


@pytest.mark.slow
@pytest.mark.parametrize("page, block", one_ray_at_a_time(examples()))
def test_every_python_example_of_the_docs_runs(page, block, cache):
    done = python(block, cache)
    assert done.returncode == 0, f"{page}:\n{done.stderr}"


def test_the_generated_command_reference_names_every_command_and_option():
    text = runpy.run_path(str(ROOT / "scripts" / "docs_hooks.py"))["cli_reference"]()
    for name, parser in _commands().items():
        section = text.split(f"## `dmptamp {name}`\n", 1)[1].split("\n## ", 1)[0]
        assert set(re.findall(r"--[a-z][a-z0-9-]*", section)) >= _options(parser), name
    assert build_parser().prog == "dmptamp"


def test_every_public_name_and_its_public_members_have_a_docstring():
    """The API reference is generated from the docstrings: none of `dmptamp.__all__` (and of their public
    methods and properties) may be without one."""
    import inspect

    import dmptamp

    missing = []
    for name in dmptamp.__all__:
        obj = getattr(dmptamp, name)
        missing += [] if inspect.getdoc(obj) else [name]
        for member, value in (vars(obj).items() if inspect.isclass(obj) else ()):
            function = value.fget if isinstance(value, property) else getattr(value, "__func__", value)
            if not member.startswith("_") and callable(function) and not (function.__doc__ or "").strip():
                missing.append(f"{name}.{member}")
    assert missing == []


def test_the_api_reference_shows_every_public_name():
    """docs/api.md has a `::: module.name` directive for each name of `dmptamp.__all__` (or of its module)."""
    import inspect

    import dmptamp

    shown = set(re.findall(r"^::: (\S+)", (ROOT / "docs" / "api.md").read_text(encoding="utf-8"), flags=re.M))
    missing = []
    for name in dmptamp.__all__:
        obj = getattr(dmptamp, name)
        where = obj.__name__ if inspect.ismodule(obj) else f"{obj.__module__}.{obj.__qualname__}"
        if where not in shown and getattr(inspect.getmodule(obj), "__name__", None) not in shown:
            missing.append(name)
    assert missing == []


def blocks(language: str) -> list[tuple[str, str]]:
    """(page, block) of every ```LANGUAGE block in docs/*.md and the README."""
    pages = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
    return [(page.name, block) for page in pages
            for block in re.findall(rf"```{language}\n(.*?)```", page.read_text(encoding="utf-8"), flags=re.S)]


QUICK_START = "make demo"   # the README's Quick start: `make test` is what CI runs, `make demo` its own tests


@pytest.mark.parametrize("page, block", blocks("toml"))
def test_every_toml_example_is_a_file_dmptamp_reads(page, block, tmp_path):
    import tomllib

    from dmptamp.experiments.sweep import sweep_from
    from dmptamp.task.files import read_any_task

    if "[sweep]" in block:
        assert sweep_from(tomllib.loads(block)).cells
    else:
        for problem in (ROOT / "examples" / "blocksworld").glob("*.pddl"):   # what problem = "…" may name
            (tmp_path / problem.name).write_bytes(problem.read_bytes())
        (tmp_path / "task.toml").write_text(block)
        assert read_any_task(tmp_path / "task.toml") is not None


@pytest.mark.slow
@pytest.mark.parametrize("page, block", one_ray_at_a_time([b for b in blocks("sh") if QUICK_START not in b[1]]))
def test_every_shell_example_runs(page, block, tmp_path, cache):
    """In a folder of its own that sees the project's examples, test data and environment."""
    import os
    import subprocess

    for name in ("examples", "tests", ".venv"):
        (tmp_path / name).symlink_to(ROOT / name)
    env = {**os.environ, "PATH": f"{ROOT / '.venv' / 'bin'}:{os.environ['PATH']}", "DMPTAMP_CACHE": str(cache)}
    done = subprocess.run(["bash", "-e", "-c", block], cwd=tmp_path, env=env, capture_output=True, text=True,
                          timeout=600)
    assert done.returncode == 0, f"{page}:\n{block}\n{done.stderr[-2000:]}"


def test_every_code_block_of_the_docs_is_run_here():
    pages = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
    languages = {lang for page in pages for lang in re.findall(r"(?m)^```(\w*)\n", page.read_text(encoding="utf-8"))}
    assert languages <= {"python", "toml", "sh", ""}   # "": idtmp.md's pseudo-code of the planner's loop
