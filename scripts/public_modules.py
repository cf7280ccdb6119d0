"""The source files that define the public API (every name of `dmptamp.__all__`), one per line: `make lint`
checks their docstrings with ruff's D rules (Google style, pyproject.toml's [tool.ruff.lint.pydocstyle])."""

from __future__ import annotations

import inspect
from pathlib import Path

import dmptamp


def public_files() -> list[str]:
    root = Path(dmptamp.__file__).parents[2]
    files = set()
    for name in dmptamp.__all__:
        value = getattr(dmptamp, name)
        source = value.__file__ if inspect.ismodule(value) else inspect.getsourcefile(value)
        files.add(str(Path(str(source)).relative_to(root)))
    return sorted(files)


if __name__ == "__main__":
    print("\n".join(public_files()))
