"""The MuJoCo scene of the grid benchmark (thesis §3, Fig. 3.1), built from the planner's grid model.

The scene is generated from a `Layout` (cell centres, block size) and a `State` (which cube sits
on which cell), so the simulator and the planner can never disagree about the world:

* a table whose top is the plane Z = 0, reaching `TABLE_MARGIN` beyond the outermost cells;
* one free-floating box per cube, L̂ × L̂ × Ĥ, its body and geom named after the cube, resting
  upright on its cell's centre, each with its own colour;
* the hand (`sim.hand`): the floating gripper of `sim.gripper` or the Panda arm of `sim.panda`.

Physics options are those measured to make friction grasps reliable (DESIGN.md): the
`implicitfast` integrator, elliptic friction cones with impratio 10, condim 3, friction 1.  Blocks at
rest sleep (`SimSettings.sleep`, set where the scene is compiled: `sim.hand_world`).
"""

from __future__ import annotations

import colorsys
import math
from collections.abc import Mapping

from dmptamp.arrays import FloatArray
from dmptamp.sim.hand import HandMJCF, HandSpec
from dmptamp.world.grid import (
    TABLE,
    TABLE_THICKNESS,
    Layout,
    State,
    check_state,
    cube_cells,
    cube_order,
    table_extent,
)

__all__ = ["CUBE_DENSITY", "block_body", "build_scene", "cube_names", "cube_rgba", "place_marks", "scene_xml"]

CUBE_DENSITY = 781.0    # kg/m³: a 0.04 m cube weighs 50 g


def cube_rgba(i: int) -> tuple[float, float, float, float]:
    """A distinct colour for the i-th cube (0-based): hues spaced by the golden ratio."""
    h = (0.08 + i * 0.618034) % 1.0
    r, g, b = colorsys.hsv_to_rgb(h, 0.75, 0.9)
    return (r, g, b, 1.0)


def cube_names(state: State) -> list[str]:
    """The cubes of a state, in their natural order (cube2 before cube10)."""
    return sorted(cube_cells(state), key=cube_order)


def build_scene(layout: Layout, state: State, hand: HandSpec, timestep: float, cell_width: float,
                extra: str = "") -> str:
    """MJCF text of the benchmark scene with every cube resting on its cell.

    Each cell's w_g × w_g goal square (`cell_width`) is drawn on the table, for the eye only.
    The hand's controller (`HandController.place`) sets its starting pose; `extra` adds to the world body.
    """
    check_state(layout.grid, state)
    centre, half = table_extent(layout)
    L, H = layout.cube.L, layout.cube.H
    on = cube_cells(state)
    cubes = []
    for i, name in enumerate(cube_names(state)):
        x, y = layout.xy(on[name])
        cubes.append(block_body(name, (x, y, H / 2), (L / 2, L / 2, H / 2), cube_rgba(i)))
    marks = place_marks(layout.cell_xy, cell_width)
    return scene_xml(hand.mjcf(layout), (centre, half), marks + "".join(cubes), timestep, extra)


def block_body(name: str, pos: tuple[float, float, float], half: tuple[float, float, float],
               rgba: tuple[float, float, float, float], yaw: float = 0.0) -> str:
    """A free-floating box, its body and geom named `name`, of half extents `half`, centred at `pos`, turned by
    `yaw` degrees about the vertical."""
    colour = " ".join(f"{c:.3f}" for c in rgba)
    turn = f' euler="0 0 {math.radians(yaw)!r}"' if yaw else ""
    return f"""
    <body name="{name}" pos="{pos[0]} {pos[1]} {pos[2]}"{turn}>
      <freejoint name="{name}"/>
      <geom name="{name}" type="box" size="{half[0]} {half[1]} {half[2]}" density="{CUBE_DENSITY}"
            rgba="{colour}"/>
    </body>"""


def place_marks(spots: Mapping[str, tuple[float, float]], width: float) -> str:
    """Each spot's w_g × w_g square drawn on the table, for the eye only."""
    return "".join(f"""
    <geom name="mark_{name}" type="box" contype="0" conaffinity="0" rgba="0.75 0.7 0.6 1"
          pos="{x} {y} 0.0001" size="{width / 2} {width / 2} 0.0001"/>""" for name, (x, y) in spots.items())


def scene_xml(parts: HandMJCF, table: tuple[FloatArray, FloatArray], bodies: str, timestep: float,
              extra: str = "", tolerance: float = 1e-8) -> str:
    """The MJCF of a scene: the physics options (the solver's `tolerance`: MuJoCo's default), the table (centre,
    half size), `bodies`, the hand's parts."""
    centre, half = table
    sky = ('<texture name="sky" type="skybox" builtin="gradient" rgb1="0.55 0.65 0.75" rgb2="0.1 0.1 0.12" '
           'width="64" height="64"/>')
    return f"""<mujoco model="dmptamp grid">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="{timestep}" integrator="implicitfast" cone="elliptic" impratio="10" tolerance="{tolerance:g}"/>
  <default>
    <geom condim="3" friction="1 0.005 0.0001"/>{parts.default}
  </default>
  <visual>
    <global offwidth="1920" offheight="1080"/>
    <quality shadowsize="0"/>
    <headlight ambient="0.25 0.25 0.25" diffuse="0.35 0.35 0.35" specular="0 0 0"/>
  </visual>
  <asset>
    {sky}{parts.asset}
  </asset>
  <worldbody>
    <light name="sun" pos="{centre[0]:.3f} {centre[1]:.3f} 2" dir="0 0 -1" directional="true" castshadow="false"
           diffuse="0.5 0.5 0.5"/>
    <geom name="{TABLE}" type="box" pos="{centre[0]} {centre[1]} {-TABLE_THICKNESS / 2}"
          size="{half[0]} {half[1]} {TABLE_THICKNESS / 2}" rgba="0.62 0.55 0.45 1"/>{bodies}
    {parts.worldbody}{extra}
  </worldbody>
  <equality>{parts.equality}
  </equality>
  <actuator>{parts.actuator}
  </actuator>
</mujoco>
"""
