"""Gymnasium finds dmptamp's environments: registered the moment Gymnasium is loaded, not before.

``import dmptamp`` must not load Gymnasium (0.3 s, and a library user planning for a real arm never needs
it), yet ``import dmptamp; import gymnasium; gymnasium.make("dmptamp/Rearrange-v0")`` must work, in
either order.  Gymnasium 1.4 reads no entry points of other packages (its plugin loader went in 1.0), so:
if Gymnasium is loaded already, the environments are registered now (`dmptamp.envs`); otherwise a finder
waits on ``sys.meta_path`` for Gymnasium's own import, registers them as soon as that import has run, and
removes itself.  ``gymnasium.make("dmptamp:dmptamp/Rearrange-v0")`` (Gymnasium's "module:id" form) needs no
prior import at all.
"""

from __future__ import annotations

import importlib
import importlib.abc
import importlib.machinery
import importlib.util
import sys
from collections.abc import Sequence
from types import ModuleType

GYMNASIUM = "gymnasium"


def register_environments_with_gymnasium() -> None:
    """Register the environments now if Gymnasium is loaded, else as soon as it is (once)."""
    if GYMNASIUM in sys.modules:
        importlib.import_module("dmptamp.envs")
    elif not any(isinstance(finder, _AfterGymnasium) for finder in sys.meta_path):
        sys.meta_path.insert(0, _AfterGymnasium())


class _AfterGymnasium(importlib.abc.MetaPathFinder):
    """Finds nothing itself: wraps Gymnasium's loader so that `dmptamp.envs` registers once it has run."""

    def find_spec(self, fullname: str, path: Sequence[str] | None,
                  target: ModuleType | None = None) -> importlib.machinery.ModuleSpec | None:
        if fullname != GYMNASIUM:
            return None
        sys.meta_path.remove(self)
        spec = importlib.util.find_spec(fullname)
        if spec is None or spec.loader is None:
            return spec
        loader = spec.loader
        run_module = loader.exec_module

        def exec_module(module: ModuleType) -> None:
            run_module(module)
            importlib.import_module("dmptamp.envs")

        loader.exec_module = exec_module   # type: ignore[method-assign]  # this spec's loader only
        return spec
