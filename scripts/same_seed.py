"""Compare two `scripts/same_seed.sh` directories: every JSON equal except wall-clock keys (`*_s`,
`*_seconds`, `seconds`) and keys only the second one has.  Prints one line per difference; exit 1 if any."""

from __future__ import annotations

import json
import sys
from pathlib import Path

CLOCK = ("seconds", "motion_s_median_per_action")   # the second: the old name of motion_median_per_action_s


def clock(key: str) -> bool:
    return key.endswith(("_s", "_seconds")) or key in CLOCK


def differences(a: object, b: object, where: str) -> list[str]:
    if isinstance(a, dict) and isinstance(b, dict):
        found = [f"{where}.{k}: missing after" for k in a if k not in b]
        return found + [d for k in a if k in b and not clock(k) for d in differences(a[k], b[k], f"{where}.{k}")]
    if isinstance(a, list) and isinstance(b, list):
        if len(a) != len(b):
            return [f"{where}: {len(a)} items before, {len(b)} after"]
        return [d for i, (x, y) in enumerate(zip(a, b, strict=True)) for d in differences(x, y, f"{where}[{i}]")]
    return [] if a == b else [f"{where}: {a!r} before, {b!r} after"]


def main(before: Path, after: Path) -> int:
    found = []
    for path in sorted(before.glob("*.json")):
        other = after / path.name
        if not other.exists():
            found.append(f"{path.name}: missing after")
            continue
        found += differences(json.loads(path.read_text()), json.loads(other.read_text()), path.stem)
    print("\n".join(found) if found else f"same: {len(list(before.glob('*.json')))} JSON files")
    return 1 if found else 0


if __name__ == "__main__":
    sys.exit(main(Path(sys.argv[1]), Path(sys.argv[2])))
