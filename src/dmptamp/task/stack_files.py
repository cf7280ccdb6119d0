"""Reading a stacking task from TOML (`--task FILE`; ``examples/tower.toml`` is a complete example)::

    [[places]]               # free places: name, centre x, y in m, optionally a yaw in degrees
    name = "p1"
    x = 0.0
    y = 0.0
                             # …or [grid] rows, cols, pitch: the grid's cells as places (cell11 …)
    [[blocks]]               # every block: its name, optionally its size L, W, H in m (0.04 each)
    name = "red"
    size = [0.04, 0.04, 0.04]

    [initial]                # place = its stack, bottom to top; every block once
    p1 = ["red", "green", "blue"]

    [goal]                   # the facts the goal wants, the other blocks free
    on = [["blue", "p2"], ["green", "blue"], ["red", "green"]]   # [X, Y]: X stands on Y (a block or a place)
                             # …or a whole arrangement: place = its stack, as [initial]

A file may instead lay out the table of a problem of the competitions' blocks world::

    problem = "bw-10.pddl"   # the problem (relative to this file), its blocks and goal
    block = [0.04, 0.04, 0.04]   # optional: every block's size L, W, H in m
    [[places]]               # …or [grid]: where its blocks on the table stand, in the order of :objects
    name = "p1"
    …

A support named "table" in a goal fact means any place.  Every problem is an `InputError` naming
the file (exit code 2): unknown sections or keys, wrong types, unknown names, a block twice, a goal
that stacks blocks in a circle, places too close for their blocks.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

from dmptamp.errors import InputError
from dmptamp.world.grid import PITCH, GridSpec, check_grid_size
from dmptamp.world.stacks import BlockSize, On, Place, Scene, StackTask, grid_places

_SECTIONS = {"places", "grid", "blocks", "initial", "goal"}
_PLACE_KEYS, _BLOCK_KEYS, _GRID_KEYS = {"name", "x", "y", "yaw"}, {"name", "size"}, {"rows", "cols", "pitch"}


_LAYOUT_KEYS = {"problem", "block", "places", "grid"}


def is_stack_file(data: Mapping[str, object]) -> bool:
    """Whether a task file's TOML describes stacks: it has [[places]] or [[blocks]]."""
    return "places" in data or "blocks" in data


def problem_layout(data: Mapping[str, object]) -> tuple[str, tuple[Place, ...], BlockSize | None]:
    """A TOML file that lays out the table of a blocks-world problem (module docstring): the problem's path as
    written, its places, and its blocks' size (None: the problem's default)."""
    unknown = sorted(set(data) - _LAYOUT_KEYS)
    if unknown:
        raise InputError(f"unknown key '{unknown[0]}'; a file with problem = \"FILE.pddl\" takes "
                         f"{', '.join(sorted(_LAYOUT_KEYS))}")
    problem = data["problem"]
    if not isinstance(problem, str) or not problem:
        raise InputError(f"problem must be the path of a blocks-world problem, got {problem!r}")
    size = data.get("block")
    if size is not None and not (isinstance(size, list) and len(size) == 3):
        raise InputError(f"block must be [L, W, H] in m, got {size!r}")
    block = None if size is None else BlockSize(*(_number(v, "block") for v in size))
    return problem, _places(data), block


def stack_task_from_toml(data: Mapping[str, object], name: str) -> StackTask:
    """The stacking task of a parsed TOML file (the module docstring's format)."""
    unknown = sorted(set(data) - _SECTIONS)
    if unknown:
        raise InputError(f"unknown section [{unknown[0]}]; a stacking task has "
                         f"{', '.join(f'[{s}]' for s in sorted(_SECTIONS))}")
    for section in ("blocks", "initial", "goal"):
        if section not in data:
            raise InputError(f"the task has no [{section}] section")
    scene = Scene(_places(data), _blocks(data["blocks"]))
    initial = _stacks(data["initial"], "[initial]")
    goal = data["goal"]
    if not isinstance(goal, Mapping):
        raise InputError("[goal] must be a table: on = [[X, Y], …], or place = [its stack] for each place")
    if "on" in goal:
        if set(goal) != {"on"}:
            raise InputError("[goal] has either on = [[X, Y], …] or a whole arrangement, not both")
        return StackTask(scene, initial, _facts(goal["on"]), name)
    return StackTask.whole(scene, initial, _stacks(goal, "[goal]"), name)


def _places(data: Mapping[str, object]) -> tuple[Place, ...]:
    if ("places" in data) == ("grid" in data):
        raise InputError("give the places either as [[places]] or as a [grid], one of the two")
    if "grid" in data:
        grid = _table(data["grid"], "[grid]", _GRID_KEYS)
        rows, cols = _integer(grid.get("rows"), "[grid] rows"), _integer(grid.get("cols"), "[grid] cols")
        check_grid_size(rows, cols)
        pitch = grid.get("pitch", list(PITCH))
        if not (isinstance(pitch, list) and len(pitch) == 2):
            raise InputError(f"[grid] pitch must be [v_X, v_Y] in m, got {pitch!r}")
        return grid_places(GridSpec(rows, cols, _number(pitch[0], "[grid] pitch"), _number(pitch[1], "[grid] pitch")))
    entries = data["places"]
    if not isinstance(entries, list) or not entries:
        raise InputError("[[places]] must be a list of tables, each with name, x, y (and optionally yaw)")
    places = []
    for k, entry in enumerate(entries, start=1):
        entry = _table(entry, f"place {k}", _PLACE_KEYS)
        for key in ("name", "x", "y"):
            if key not in entry:
                raise InputError(f"place {k} has no {key}")
        name = entry["name"]
        if not isinstance(name, str):
            raise InputError(f"place {k}: its name must be a string, got {name!r}")
        places.append(Place(name, _number(entry["x"], f"place {k}: x"), _number(entry["y"], f"place {k}: y"),
                            _number(entry.get("yaw", 0.0), f"place {k}: yaw")))
    return tuple(places)


def _blocks(entries: object) -> dict[str, BlockSize]:
    if not isinstance(entries, list) or not entries:
        raise InputError("[[blocks]] must be a list of tables, each with a name (and optionally size = [L, W, H])")
    blocks = {}
    for k, entry in enumerate(entries, start=1):
        entry = _table(entry, f"block {k}", _BLOCK_KEYS)
        if "name" not in entry:
            raise InputError(f"block {k} has no name")
        size = entry.get("size", [0.04, 0.04, 0.04])
        if not (isinstance(size, list) and len(size) == 3):
            raise InputError(f"block {entry['name']}: size must be [L, W, H] in m, got {size!r}")
        name = entry["name"]
        if not isinstance(name, str):
            raise InputError(f"block {k}: its name must be a string, got {name!r}")
        if name in blocks:
            raise InputError(f"two blocks are named '{name}'")
        blocks[name] = BlockSize(*(_number(v, f"block {name}: size") for v in size))
    return blocks


def _stacks(section: object, what: str) -> dict[str, tuple[str, ...]]:
    if not isinstance(section, Mapping):
        raise InputError(f"{what} must be a table: place = [blocks, bottom to top]")
    stacks = {}
    for place, tower in section.items():
        if isinstance(tower, str):
            tower = [tower]
        if not isinstance(tower, list) or not all(isinstance(b, str) for b in tower):
            raise InputError(f"{what} {place} must be a list of block names, bottom to top, got {tower!r}")
        stacks[str(place)] = tuple(tower)
    return stacks


def _facts(entries: object) -> tuple[On, ...]:
    if not isinstance(entries, list) or not all(
            isinstance(e, list) and len(e) == 2 and all(isinstance(n, str) for n in e) for e in entries):
        raise InputError(f"[goal] on must be a list of [X, Y] pairs of names (X stands on Y), got {entries!r}")
    return tuple(On(x, y) for x, y in entries)


def _table(value: object, what: str, keys: set[str]) -> Mapping[str, object]:
    if not isinstance(value, Mapping):
        raise InputError(f"{what} must be a table of keys")
    extra = sorted(set(value) - keys)
    if extra:
        raise InputError(f"unknown key '{extra[0]}' in {what}; known: {', '.join(sorted(keys))}")
    return value


def _number(value: object, what: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise InputError(f"{what} must be a finite number, got {value!r}")
    return float(value)


def _integer(value: object, what: str) -> int:
    if isinstance(value, bool) or not isinstance(value, int):
        raise InputError(f"{what} must be a whole number, got {value!r}")
    return value
