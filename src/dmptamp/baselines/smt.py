"""Grid rearrangement as an incremental SMT problem: the task layer of IDTMP (Dantam et al. 2018).

Bounded planning as satisfiability, one time step added at a time.  For a horizon of k steps:

    state      on[c, t] ∈ {air, cube1 … cubeN}              every cell c, t = 0 … k
    action     src[t], dst[t] ∈ cells,  obj[t] ∈ cubes      t = 1 … k, exactly one action a step
    initial    on[c, 0] = s_0(c)
    transition (t = 1 … k, for every cell c)
               obj[t] ≠ air,  src[t] ≠ dst[t]
               src[t] = c  →  on[c, t−1] = obj[t]  ∧  on[c, t] = air       precondition + effect
               dst[t] = c  →  on[c, t−1] = air     ∧  on[c, t] = obj[t]    precondition + effect
               src[t] = c  ∨  dst[t] = c  ∨  on[c, t] = on[c, t−1]        explanatory frame axiom
    goal       on[c, k] = G(c)                                          for every cell the goal names

The action of a step is split into its three parameters (operator splitting): O(cells) constraints a
step instead of one Boolean per ground operator (9·8·8 = 576 a step on the 3×3 grid); measured here,
the ground-operator form with a pseudo-Boolean exactly-one is 100× slower at 8 actions, so the
baseline uses the split form.  The state variables are multi-valued (a Z3 enumeration sort), as in
IDTMP's finite-domain encoding.

Incrementality (Z3 push/pop): the initial state and the transitions of steps 1 … k are asserted
once, at the solver's base level; the goal at step k and the motion constraints fed back by the
motion planner live in one scope that `deepen` pops before adding step k + 1 and pushing the goal
at the new horizon.  So the motion constraints of a horizon are discarded when it grows, as in
IDTMP (§1.2 of the thesis: "all motion constraints are discarded and the plan length … increased").
"""

from __future__ import annotations

import z3

from dmptamp.errors import PlannerTimeout
from dmptamp.task.rearrangement import Goal, goal_conditions
from dmptamp.task.strips import Action
from dmptamp.world.grid import AIR, GridSpec, State, check_state, cube_cells, cube_order


class TaskEncoding:
    """The rearrangement task from `initial` to `goal` at a growing horizon, in its own Z3 context."""

    def __init__(self, grid: GridSpec, initial: State, goal: Goal) -> None:
        check_state(grid, initial)
        self.grid = grid
        self.cells = grid.cells
        conditions = goal_conditions(grid, initial, goal)
        self.ctx = z3.Context()
        cubes = sorted(cube_cells(initial), key=cube_order)
        self.content_sort, values = z3.EnumSort("Content", [AIR, *cubes], ctx=self.ctx)
        self.content = dict(zip([AIR, *cubes], values, strict=True))
        self.cell_sort, cell_values = z3.EnumSort("Cell", self.cells, ctx=self.ctx)
        self.cell = dict(zip(self.cells, cell_values, strict=True))
        self.goal = {cell: self.content[content] for cell, content in conditions.items()}
        self.solver = z3.Solver(ctx=self.ctx)
        self.on: list[dict[str, z3.ExprRef]] = [self._state_vars(0)]
        self.src: list[z3.ExprRef] = []   # src[t - 1], dst[t - 1], obj[t - 1] are the action of step t
        self.dst: list[z3.ExprRef] = []
        self.obj: list[z3.ExprRef] = []
        self.solver.add(*(self.on[0][c] == self._value(initial[c]) for c in self.cells))
        self.solver.push()
        self._assert_goal()

    @property
    def horizon(self) -> int:
        """The number of steps k of the plans the solver is asked for now."""
        return len(self.src)

    def deepen(self) -> None:
        """Discard the goal and the motion constraints, add step k + 1, ask for the goal there."""
        self.solver.pop()
        t = self.horizon + 1
        before, after = self.on[-1], self._state_vars(t)
        src, dst = z3.Const(f"src_{t}", self.cell_sort), z3.Const(f"dst_{t}", self.cell_sort)
        obj = z3.Const(f"obj_{t}", self.content_sort)
        air = self.content[AIR]
        constraints = [obj != air, src != dst]
        for c in self.cells:
            here = self.cell[c]
            constraints += [
                z3.Implies(src == here, z3.And(before[c] == obj, after[c] == air)),
                z3.Implies(dst == here, z3.And(before[c] == air, after[c] == obj)),
                z3.Or(src == here, dst == here, after[c] == before[c]),
            ]
        self.solver.add(*constraints)
        self.on.append(after)
        self.src.append(src)
        self.dst.append(dst)
        self.obj.append(obj)
        self.solver.push()
        self._assert_goal()

    def solve(self, timeout: float | None = None) -> list[Action] | None:
        """A plan of exactly `horizon` actions meeting every constraint, or None when none exists.

        Raises `PlannerTimeout` when Z3 gives up within `timeout` seconds.
        """
        if timeout is not None:
            if timeout <= 0:
                raise PlannerTimeout(f"no time left to search plans of {self.horizon} actions")
            self.solver.set("timeout", max(1, int(timeout * 1000)))
        answer = self.solver.check()
        if answer == z3.unsat:
            return None
        if answer != z3.sat:
            raise PlannerTimeout(f"Z3 gave up on plans of {self.horizon} actions: {self.solver.reason_unknown()}")
        model = self.solver.model()
        return [Action("pickplace", (str(model.eval(src)), str(model.eval(dst)), str(model.eval(obj))))
                for src, dst, obj in zip(self.src, self.dst, self.obj, strict=True)]

    def forbid(self, step: int, state: State, action: Action, hand_cell: str | None = None) -> None:
        """A motion failure: `action` cannot be refined as step `step` (0-based) from `state`, with the
        hand coming from `hand_cell` (the previous action's target) when that matters.

        Asserts ¬(on[·, step] = state ∧ [dst[step] = hand_cell] ∧ action[step + 1] = action) in the
        current scope, so that it holds until the horizon grows.
        """
        if not 0 <= step < self.horizon:
            raise ValueError(f"step {step} is outside the horizon of {self.horizon} steps")
        same = [self.on[step][c] == self._value(state[c]) for c in self.cells]
        if hand_cell is not None and step > 0:
            same.append(self.dst[step - 1] == self.cell[hand_cell])
        same += [self.src[step] == self.cell[action.source], self.dst[step] == self.cell[action.target],
                 self.obj[step] == self.content[action.cube]]
        self.solver.add(z3.Not(z3.And(*same)))

    def _state_vars(self, t: int) -> dict[str, z3.ExprRef]:
        return {c: z3.Const(f"on_{c}_{t}", self.content_sort) for c in self.cells}

    def _value(self, content: str | None) -> z3.ExprRef:
        return self.content[AIR if content is None else content]

    def _assert_goal(self) -> None:
        final = self.on[-1]
        self.solver.add(*(final[c] == value for c, value in self.goal.items()))

