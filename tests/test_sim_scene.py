"""The MuJoCo scene is built from the grid model: names, positions, sizes and the gripper's geometry."""

import dmptamp.sim  # noqa: F401, I001  (first: it sets MUJOCO_GL=egl before MuJoCo loads)

import mujoco
import numpy as np
import pytest

from dmptamp.errors import InputError
from dmptamp.sim.gripper import GripperSpec
from dmptamp.sim.scene import build_scene, cube_rgba
from dmptamp.world.grid import TABLE
from dmptamp.world.grid import CubeSize, GridSpec, cube_cells, perturbed_layout, random_task


def compile_scene(layout, state):
    return mujoco.MjModel.from_xml_string(build_scene(layout, state, GripperSpec(), 0.002, 0.05))


def test_cubes_are_named_sized_and_placed_from_the_layout():
    rng = np.random.default_rng(3)
    layout = perturbed_layout(GridSpec(), CubeSize(0.03, 0.09), rng)
    state, _ = random_task(layout.grid, 8, rng)
    model = compile_scene(layout, state)
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    for cube, cell in cube_cells(state).items():
        body = model.body(cube)
        assert model.jnt_type[body.jntadr[0]] == mujoco.mjtJoint.mjJNT_FREE
        np.testing.assert_allclose(data.xpos[body.id], [*layout.xy(cell), 0.045], atol=1e-9)
        np.testing.assert_allclose(model.geom(cube).size, [0.015, 0.015, 0.045])
    assert model.neq == 1  # the jaw coupling; nothing welds a cube


def test_table_top_is_the_plane_z0_and_covers_every_cell():
    layout = perturbed_layout(GridSpec(5, 5), CubeSize(), np.random.default_rng(0))
    state, _ = random_task(layout.grid, 24, np.random.default_rng(1))
    model = compile_scene(layout, state)
    table = model.geom(TABLE)
    assert table.pos[2] + table.size[2] == pytest.approx(0.0)
    for x, y in layout.cell_xy.values():
        assert abs(x - table.pos[0]) < table.size[0] - 0.1 and abs(y - table.pos[1]) < table.size[1] - 0.1


def test_cube_colours_are_distinct_for_a_5x5_grid():
    colours = {tuple(round(c, 2) for c in cube_rgba(i)) for i in range(24)}
    assert len(colours) == 24


def test_finger_geometry_clears_tall_blocks_and_the_table_at_the_grasp_height():
    spec = GripperSpec()
    model = compile_scene(perturbed_layout(GridSpec(), CubeSize(), np.random.default_rng(0)),
                          {c: None for c in GridSpec().cells})
    palm, pad = model.geom("palm"), model.geom("pad_left")
    grasp_height = 0.02
    assert grasp_height + palm.pos[2] - palm.size[2] > 0.112 + 0.01   # palm above the tallest block
    assert grasp_height + pad.pos[2] - pad.size[2] == pytest.approx(grasp_height - spec.finger_reach)
    assert grasp_height - spec.finger_reach > 0                         # fingertips above the table


def test_a_state_that_does_not_match_the_grid_is_refused():
    layout = perturbed_layout(GridSpec(), CubeSize(), np.random.default_rng(0))
    with pytest.raises(InputError):
        build_scene(layout, {"cell11": "cube1"}, GripperSpec(), 0.002, 0.05)
