"""Places holding stacks of blocks: the world of towers, beyond the thesis' one cube per cell (ch. 4).

A scene is a set of named places on the table, each holding a stack of blocks, bottom to top.  A grid
is one way to make places (`grid_places`: the thesis' cells, their names and centres unchanged); a
list of free places (x, y in m, and a yaw in degrees) is another.  Every block has its own size
L × W × H (m: along its X, along its Y, up), as ``--vary-sizes`` gives the cubes of §3.5.

A support is a place or a block.  A goal is a set of `On` facts — "x on y", "x on place p", "x on
the table" (``On(x, TABLE)``: on any place, as the competitions' ``ontable``) — and says nothing of
the blocks it leaves out (a partial goal); a whole arrangement is the goal that names every block's
support.  A block stands centred on its support: its bottom at the support's top (the
table, Z = 0, for a place), so a stack's blocks are at the heights their sizes add up to.
"""

from __future__ import annotations

import math
import re
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field

import numpy as np

from dmptamp.arrays import FloatArray
from dmptamp.errors import InputError
from dmptamp.world.grid import MAX_BLOCK, MAX_PITCH, MIN_BLOCK, TABLE, CubeSize, GridSpec

NAME = re.compile(r"[a-z][a-z0-9_-]*\Z")   # names of places and blocks are PDDL names
MAX_PLACES = 100     # as many as the grid's cells (`grid.MAX_CELLS`)
MAX_BLOCKS = 30      # blocks a task may hold: a 30-block tower is 1.2 m of 0.04 m cubes
MAX_REACH = 10 * MAX_PITCH   # m: places farther from the origin are no task of a hand on this table

Stacks = dict[str, tuple[str, ...]]   # place → its blocks, bottom to top (every place, empty or not)


def _named(name: object, what: str) -> str:
    if not isinstance(name, str) or not NAME.match(name):
        raise InputError(f"{what} name {name!r}: use lower-case letters, digits, '-' and '_', starting with "
                         "a letter (e.g. p1, red)")
    if name == TABLE:
        raise InputError(f"'{TABLE}' is not {what} name: a goal (on BLOCK {TABLE}) means on any place")
    return name


@dataclass(frozen=True)
class Place:
    """A named spot on the table (its centre x, y in m; `yaw` in degrees, the blocks' turn there)."""

    name: str
    x: float
    y: float
    yaw: float = 0.0

    def __post_init__(self) -> None:
        _named(self.name, "a place's")
        if not all(isinstance(v, (int, float)) and math.isfinite(v) for v in (self.x, self.y, self.yaw)):
            raise InputError(f"place {self.name}: x, y and yaw must be finite numbers")
        if max(abs(self.x), abs(self.y)) > MAX_REACH:
            raise InputError(f"place {self.name} at ({self.x:g}, {self.y:g}) m lies more than {MAX_REACH:g} m "
                             "from the origin")


@dataclass(frozen=True)
class BlockSize:
    """A block's extents in m: L along its X, W along its Y, H up (the thesis' cubes: 0.04 each)."""

    L: float = 0.04
    W: float = 0.04
    H: float = 0.04

    def __post_init__(self) -> None:
        if not all(MIN_BLOCK <= v <= MAX_BLOCK for v in (self.L, self.W, self.H)):   # NaN and inf fail too
            raise InputError(f"block sizes must lie in [{MIN_BLOCK:g}, {MAX_BLOCK:g}] m, got L={self.L}, "
                             f"W={self.W}, H={self.H}")


@dataclass(frozen=True, order=True)
class On:
    """The fact "`block` stands on `support`" (a place or another block)."""

    block: str
    support: str

    def __str__(self) -> str:
        return f"(on {self.block} {self.support})"


def grid_places(grid: GridSpec) -> tuple[Place, ...]:
    """The grid's cells as places: the same names (cell11 …) and centres (`GridSpec.nominal_xy`)."""
    return tuple(Place(cell, *grid.nominal_xy(cell)) for cell in grid.cells)


def row_places(n: int, pitch: tuple[float, float] = (0.10, 0.15)) -> tuple[Place, ...]:
    """`n` free places p1 … pn laid out row by row on the thesis' pitch (Table 3.2).

    They lie as near a square as `n` allows (columns = ⌈√n⌉): where a task of blocks on the table without places
    puts them.
    """
    cols = max(1, math.ceil(math.sqrt(n)))
    return tuple(Place(f"p{k + 1}", (k % cols) * pitch[0], (k // cols) * pitch[1]) for k in range(n))


@dataclass(frozen=True)
class Scene:
    """The places and the blocks (name → size) of a task."""

    places: tuple[Place, ...]
    blocks: Mapping[str, BlockSize]
    _xy: dict[str, FloatArray] = field(init=False, repr=False, compare=False)
    _yaw: dict[str, float] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        if not 1 <= len(self.places) <= MAX_PLACES:
            raise InputError(f"a scene has 1 to {MAX_PLACES} places, got {len(self.places)}")
        if not 1 <= len(self.blocks) <= MAX_BLOCKS:
            raise InputError(f"a scene has 1 to {MAX_BLOCKS} blocks, got {len(self.blocks)}")
        for name in self.blocks:
            _named(name, "a block's")
        names = [p.name for p in self.places] + list(self.blocks)
        twice = sorted({n for n in names if names.count(n) > 1})
        if twice:
            raise InputError(f"'{twice[0]}' names two things; every place and block needs its own name")
        object.__setattr__(self, "_xy", {p.name: np.array([p.x, p.y]) for p in self.places})
        object.__setattr__(self, "_yaw", {p.name: float(p.yaw) for p in self.places})
        self._check_room()

    def _check_room(self) -> None:
        """Refuse places nearer than their largest blocks' footprints (turned by the places' yaws): stacks touch."""
        widest = self.widest
        xy = np.array([[p.x, p.y] for p in self.places])
        if len(xy) > 1:
            reach = np.array([widest * _spread(p.yaw) for p in self.places])   # each footprint's bound's width
            gaps = (np.abs(xy[:, None, :] - xy[None, :, :]).max(axis=2) - (reach[:, None] + reach[None, :]) / 2
                    + np.eye(len(xy)) * 1e9)
            i, j = np.unravel_index(np.argmin(gaps), gaps.shape)
            if gaps[i, j] <= 0.0:
                apart = float(np.abs(xy[i] - xy[j]).max())
                raise InputError(f"places {self.places[i].name} and {self.places[j].name} are "
                                 f"{apart * 1000:.0f} mm apart; blocks of {widest * 1000:.0f} mm need more")

    @property
    def place_names(self) -> list[str]:
        """The places' names, in order."""
        return [p.name for p in self.places]

    @property
    def cell_xy(self) -> dict[str, tuple[float, float]]:
        """Each place's centre, as a grid `Layout` gives its cells' (the table and an arm's base use it)."""
        return {p.name: (p.x, p.y) for p in self.places}

    @property
    def widest(self) -> float:
        """The largest footprint side of the scene's blocks (m)."""
        return max(max(b.L, b.W) for b in self.blocks.values())

    def is_place(self, name: str) -> bool:
        """Whether `name` is a place (not a block).

        Args:
            name: a place's or a block's name.

        Returns:
            True for one of the scene's places.
        """
        return name in self._xy

    def xy(self, place: str) -> FloatArray:
        """The centre (x, y) of a place.

        Args:
            place: the place's name.

        Returns:
            Its centre (x, y) in m.

        Raises:
            InputError: `place` is not a place of the scene (exit code 2).
        """
        try:
            return self._xy[place]
        except KeyError:
            raise InputError(f"unknown place '{place}'; places are {', '.join(self.place_names)}") from None

    def yaw(self, place: str) -> float:
        """How a place's blocks stand turned about the vertical (degrees; InputError for no place)."""
        self.xy(place)
        return self._yaw[place]

    def check_stacks(self, stacks: Mapping[str, Iterable[str]], what: str) -> Stacks:
        """`stacks` as a whole `Stacks` (every place, empty ones too), checked: known places and blocks, each once.

        Args:
            stacks: place → its blocks, bottom to top; a place left out is empty.
            what: what the stacks are, for the messages (e.g. "initial arrangement").

        Returns:
            Every place of the scene → its blocks, bottom to top (an empty tuple for an empty place).

        Raises:
            InputError: an unknown place or block, a block on two places, or a block left out (exit code 2).
        """
        whole: Stacks = {p: () for p in self.place_names}
        seen: dict[str, str] = {}
        for place, blocks in stacks.items():
            self.xy(place)
            tower = tuple(blocks)
            for block in tower:
                if block not in self.blocks:
                    raise InputError(f"the {what} puts '{block}' on {place}, and no block has that name")
                if block in seen:
                    raise InputError(f"the {what} puts {block} on both {seen[block]} and {place}")
                seen[block] = place
            whole[place] = tower
        missing = sorted(set(self.blocks) - set(seen))
        if missing:
            raise InputError(f"the {what} leaves out {', '.join(missing)}; give every block a place")
        return whole


def supports(stacks: Mapping[str, tuple[str, ...]]) -> dict[str, str]:
    """What each block stands on: block → the place or the block below it."""
    below = {}
    for place, tower in stacks.items():
        for i, block in enumerate(tower):
            below[block] = tower[i - 1] if i else place
    return below


def facts(stacks: Mapping[str, tuple[str, ...]]) -> frozenset[On]:
    """The `On` facts that hold in `stacks` (with the support named, not `TABLE`)."""
    return frozenset(On(b, s) for b, s in supports(stacks).items())


def holds(fact: On, stacks: Mapping[str, tuple[str, ...]]) -> bool:
    """Whether `fact` holds: its block on its support, or on a place for `TABLE`."""
    below = supports(stacks).get(fact.block)
    return below in stacks if fact.support == TABLE else below == fact.support


def satisfies(stacks: Mapping[str, tuple[str, ...]], goal: Iterable[On]) -> bool:
    """Whether `stacks` (place → blocks, bottom to top) hold every fact of `goal`."""
    return all(holds(fact, stacks) for fact in goal)


def check_goal(scene: Scene, goal: Iterable[On]) -> tuple[On, ...]:
    """The goal's facts, sorted and checked; InputError where they cannot hold together.

    The check: known names, a block on one support, a support under one block, no block on itself and no cycle
    ("a on b", "b on a").
    """
    goal = tuple(sorted(set(goal)))
    below: dict[str, str] = {}
    above: dict[str, str] = {}
    for fact in goal:
        if fact.block not in scene.blocks:
            raise InputError(f"the goal {fact}: '{fact.block}' is not a block of the task")
        if fact.support not in scene.blocks and not scene.is_place(fact.support) and fact.support != TABLE:
            raise InputError(f"the goal {fact}: '{fact.support}' is neither a place nor a block of the task")
        if fact.block == fact.support:
            raise InputError(f"the goal {fact} puts a block on itself")
        if below.setdefault(fact.block, fact.support) != fact.support:
            raise InputError(f"the goal puts {fact.block} on both {below[fact.block]} and {fact.support}")
        if fact.support != TABLE and above.setdefault(fact.support, fact.block) != fact.block:
            raise InputError(f"the goal puts both {above[fact.support]} and {fact.block} on {fact.support}")
    for start in below:
        seen, b = {start}, below[start]
        while b in below and b != TABLE:
            if b in seen:
                raise InputError(f"the goal stacks {start} in a circle ({' on '.join([*sorted(seen), b])})")
            seen.add(b)
            b = below[b]
    return goal


@dataclass(frozen=True)
class StackTask:
    """Blocks to restack: the scene, the initial stacks (every block once) and a goal of `On` facts."""

    scene: Scene
    initial: Stacks
    goal: tuple[On, ...]
    name: str = "stacks"

    def __post_init__(self) -> None:
        object.__setattr__(self, "initial", self.scene.check_stacks(self.initial, "initial arrangement"))
        object.__setattr__(self, "goal", check_goal(self.scene, self.goal))
        if not self.goal:
            raise InputError("the goal names no fact; give at least one (on BLOCK SUPPORT)")

    @classmethod
    def whole(cls, scene: Scene, initial: Mapping[str, Iterable[str]], goal: Mapping[str, Iterable[str]],
              name: str = "stacks") -> StackTask:
        """A task whose goal is a whole arrangement (place → stack, every block placed).

        Args:
            scene: the places and the blocks.
            initial: the initial stacks, place → its blocks, bottom to top (every block once).
            goal: the goal stacks, likewise: every block's support there is a goal fact.
            name: the task's name.

        Returns:
            The task, its goal the `On` facts of `goal`.

        Raises:
            InputError: either arrangement names an unknown place or block, leaves a block out or places one
                twice (exit code 2).
        """
        final = scene.check_stacks(goal, "goal arrangement")
        return cls(scene, dict(initial), tuple(sorted(facts(final))), name)   # type: ignore[arg-type]

    @property
    def blocks(self) -> list[str]:
        """The blocks' names, in order."""
        return list(self.scene.blocks)

    def satisfied(self, stacks: Mapping[str, tuple[str, ...]]) -> bool:
        """Whether `stacks` hold every goal fact.

        Args:
            stacks: place → its blocks, bottom to top.

        Returns:
            True when every `On` fact of the goal holds (`TABLE`: on any place).
        """
        return satisfies(stacks, self.goal)


def _spread(yaw: float) -> float:
    """|cos| + |sin| of `yaw` degrees: how much wider a square turned by it is bounded (1 at multiples of 90°)."""
    quarter = yaw / 90.0
    if quarter == round(quarter):
        return 1.0
    return abs(math.cos(math.radians(yaw))) + abs(math.sin(math.radians(yaw)))


def as_cube(size: BlockSize) -> CubeSize:
    """A block as the hands' geometry takes it (`CubeSize`).

    Its width across the jaws (W, the jaws closing along Y) and its height.
    """
    return CubeSize(L=size.W, H=size.H)


def cube_scene(places: int, blocks: int) -> Scene:
    """The scene of random towers: `blocks` 0.04 m cubes b1 … bN on `places` places laid out by `row_places`."""
    return Scene(row_places(places), {f"b{i}": BlockSize() for i in range(1, blocks + 1)})


def random_stacks(scene: Scene, rng: np.random.Generator) -> Stacks:
    """The scene's blocks in a random order, cut into random stacks on the places.

    Each of the C(n + p − 1, p − 1) ways to cut n blocks into p ordered stacks is equally likely.
    """
    blocks = [str(b) for b in rng.permutation(list(scene.blocks))]
    n, p = len(blocks), len(scene.places)
    bars = sorted(int(k) for k in rng.choice(n + p - 1, size=p - 1, replace=False))   # stars and bars
    sizes = np.diff([-1, *bars, n + p - 1]) - 1
    stacks, start = {}, 0
    for place, size in zip(scene.place_names, sizes, strict=True):
        stacks[place] = tuple(blocks[start:start + int(size)])
        start += int(size)
    return stacks


def random_stack_task(scene: Scene, rng: np.random.Generator, name: str = "random-stacks") -> StackTask:
    """Random initial and goal arrangements of the scene's blocks (whole ones, different from each other)."""
    initial = random_stacks(scene, rng)
    goal = random_stacks(scene, rng)
    while goal == initial:
        goal = random_stacks(scene, rng)
    return StackTask.whole(scene, initial, goal, name)
