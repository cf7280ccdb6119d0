"""Run every ``benchmarks/bench_*.py`` module's ``main()`` in name order (or those named on the command line)."""

from __future__ import annotations

import importlib
import pkgutil
import sys
import time

import benchmarks
from dmptamp.threads import single_blas_thread


def main(argv: list[str]) -> int:
    single_blas_thread()
    names = sorted(m.name for m in pkgutil.iter_modules(benchmarks.__path__) if m.name.startswith("bench_"))
    if argv:
        unknown = [a for a in argv if f"bench_{a}" not in names and a not in names]
        if unknown:
            known = ", ".join(n[6:] for n in names)
            print(f"unknown benchmark(s): {', '.join(unknown)}; known: {known}", file=sys.stderr)
            return 2
        names = [n for n in names if n in argv or n[6:] in argv]
    for name in names:
        print(f"\n=== {name[6:]} " + "=" * max(0, 70 - len(name)))
        start = time.perf_counter()
        importlib.import_module(f"benchmarks.{name}").main()
        print(f"({name[6:]}: {time.perf_counter() - start:.1f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
