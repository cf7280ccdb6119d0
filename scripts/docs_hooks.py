"""MkDocs hooks of the documentation site (`mkdocs.yml`, `make docs`).

One source for each page: the site's home is the README, the command reference is generated from the
command line's own parsers (so that it cannot drift from `--help`), and the pages of docs/ are read as
they stand on GitHub — their links out of docs/ (the README, the examples) are pointed at the site's own
copies here.
"""

from __future__ import annotations

import argparse
import re
from pathlib import Path

from mkdocs.config.defaults import MkDocsConfig
from mkdocs.structure.files import File, Files
from mkdocs.structure.pages import Page

ROOT = Path(__file__).resolve().parents[1]
MARKER = "<!-- the command reference is generated here -->"


def _subparsers(parser: argparse.ArgumentParser) -> dict[str, argparse.ArgumentParser]:
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            return dict(action.choices)
    return {}


def _escape(text: str) -> str:
    return text.replace("|", "\\|").replace("<", "&lt;").replace(">", "&gt;").replace("\n", " ")


def _local(text: str) -> str:
    """The build machine's home (in defaults such as the policy cache's path) written as ~."""
    return text.replace(str(Path.home()), "~")


def _command(name: str, parser: argparse.ArgumentParser) -> list[str]:
    usage = _local(" ".join(parser.format_usage().split()).removeprefix("usage: "))
    description = " ".join((parser.description or "").split())
    lines = [f"## `dmptamp {name}`", "", _escape(_local(description)), "", f"```text\n{usage}\n```", "",
             "| option | meaning |", "|---|---|"]
    formatter = parser._get_formatter()
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction) or action.help == argparse.SUPPRESS:
            continue
        invocation = formatter._format_action_invocation(action)   # what --help shows: choices, [optional] values
        lines.append(f"| `{_escape(invocation)}` | {_escape(_local(action.help or ''))} |")
    return [*lines, ""]


def cli_reference() -> str:
    """Every command of `dmptamp`, its usage line and its options, from the parsers themselves."""
    from dmptamp.cli import build_parser

    out = []
    for name, parser in sorted(_subparsers(build_parser()).items()):
        inner = _subparsers(parser)
        for sub, leaf in (sorted(inner.items()) if inner else [("", parser)]):
            out += _command(f"{name} {sub}".strip(), leaf)
    return "\n".join(out)


def _home() -> str:
    """The README with its links into docs/ made relative to the site."""
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    return re.sub(r"\]\(docs/", "](", text)


def on_files(files: Files, config: MkDocsConfig) -> Files:
    files.append(File.generated(config, "index.md", content=_home()))
    for path in sorted((ROOT / "examples").rglob("*")):
        if path.is_file():
            files.append(File(str(path.relative_to(ROOT)), str(ROOT), config.site_dir, config.use_directory_urls))
    return files


def on_page_markdown(markdown: str, page: Page, config: MkDocsConfig, files: Files) -> str:
    markdown = markdown.replace("](../README.md)", "](index.md)").replace("](../examples/", "](examples/")
    if MARKER in markdown:
        markdown = markdown.replace(MARKER, cli_reference())
    return markdown
