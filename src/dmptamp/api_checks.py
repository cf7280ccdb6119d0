"""The Python API's arguments checked before any work starts (`dmptamp.api`): each a one-line `InputError`."""

from __future__ import annotations

from pathlib import Path

from dmptamp.config import Config
from dmptamp.errors import InputError
from dmptamp.motion.policy import Policy
from dmptamp.task.strips import Action
from dmptamp.world.stacks import StackTask
from dmptamp.world.task import Task

RUN_OPTIONS = ("robot", "planner", "grasp", "faults", "fault_kinds", "dynamic", "dynamic_rate", "reactive", "detour")
TOWER_OPTIONS = ("robot", "planner", "faults", "fault_kinds")   # the run options `simulate` takes (towers: fewer)


def check_task(task: object, function: str, *, towers: bool = True) -> None:
    """A `Task` (or, with `towers`, a `StackTask`) for `function`: InputError, one line, otherwise."""
    if not isinstance(task, (Task, StackTask) if towers else Task):
        kinds = "a Task or a StackTask" if towers else "a grid Task"
        raise InputError(f"{function} takes {kinds} (dmptamp.read_task, Task.on_grid), got {type(task).__name__}")


def check_ground_plan(task: object, actions: object, policy: object) -> None:
    """`ground_plan`'s arguments: a grid task, its plan's actions, a policy."""
    check_task(task, "ground_plan", towers=False)
    if not isinstance(actions, (list, tuple)) or not all(isinstance(a, Action) for a in actions):
        raise InputError("ground_plan takes the plan's actions (plan(task).actions, or Action.parse('pickplace "
                         f"cell11 cell12 cube1') for one of yours), got {actions!r:.60}")
    if not isinstance(policy, Policy):
        raise InputError(f"ground_plan takes a Policy (load_policy, cached_policy), got {type(policy).__name__}")


def check_path(path: object, what: str) -> None:
    """A path (str or Path) or None for `what`."""
    if path is not None and not isinstance(path, (str, Path)):
        raise InputError(f"{what} is a path (str or pathlib.Path) or None, got {path!r:.60}")


def check_config(config: object) -> None:
    if config is not None and not isinstance(config, Config):
        raise InputError(f"config is a dmptamp.Config (dmptamp.config.load(FILE) reads a TOML file) or None, got "
                         f"{config!r:.60}")


def check_simulate(task: object, policy: object, *, max_actions: object, feedback: object, video: object,
                    options: dict[str, object]) -> None:
    """`simulate`'s arguments, each what it takes (InputError, one line), before any simulation starts."""
    if not isinstance(task, (Task, StackTask)):
        raise InputError(f"simulate takes a Task or a StackTask (dmptamp.read_task), got {type(task).__name__}")
    if not isinstance(policy, Policy):
        raise InputError(f"simulate takes a Policy (load_policy, cached_policy), got {type(policy).__name__}")
    if feedback is not None and not isinstance(feedback, bool):
        raise InputError(f"feedback is True, False or None, got {feedback!r}")
    if isinstance(max_actions, bool) or not isinstance(max_actions, int) or max_actions < 1:
        raise InputError(f"max_actions is a whole number ≥ 1, got {max_actions!r}")
    towers = isinstance(task, StackTask)
    allowed = TOWER_OPTIONS if towers else RUN_OPTIONS
    odd = sorted(set(options) - set(allowed))
    if odd:
        what = "towers take" if towers else "simulate takes the run options"
        raise InputError(f"{odd[0]}: not an option of simulate; {what} {', '.join(allowed)} (the task gives the "
                         "rest)")
    if video is not None and not isinstance(video, (str, Path)):
        raise InputError(f"video is a path, got {video!r:.60}")
    if video is not None:
        from dmptamp.io import check_writable

        check_writable(video)


def check_outputs(*, json: str | Path | None, figures: str | Path | None, video: str | Path | None,
                   resume: bool) -> None:
    """The experiment's outputs: paths, distinct, writable (InputError otherwise) — before any run starts."""
    from dmptamp.experiments.engines.journal import journal_path
    from dmptamp.io import check_distinct, check_folder, check_writable

    if resume and json is None:
        raise InputError("resume needs json=PATH: the finished runs are journaled in PATH.jsonl")
    if resume and figures is not None:
        raise InputError("figures need every run's paths, which the journal does not keep; draw them in an "
                         "experiment without resume")
    given = {"json": json, "video": video, "figures": figures}
    odd = [name for name, path in given.items() if path is not None and not isinstance(path, (str, Path))]
    if odd:
        raise InputError(f"{odd[0]} is a path, got {given[odd[0]]!r:.60}")
    for path in (json, video):   # first: a folder has no journal beside it
        if path is not None:
            check_writable(path)
    outputs = {**given, "its journal": None if json is None else journal_path(json)}
    check_distinct([("output", name, path) for name, path in outputs.items() if path is not None])
    if figures is not None:
        check_folder(figures, "figures")
