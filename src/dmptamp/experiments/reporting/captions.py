"""The captions of the report's figures (by file stem, under the thesis figure each corresponds to) and videos."""

from __future__ import annotations

from dmptamp.world.arms import ARMS

FIGURES = {   # file stem → caption
    "fig2_5_demonstration": "Fig. 2.5 from a recording — the demonstration, its DMP, θ and the shapes learned from it",
    "fig2_3_optimization": "Fig. 2.3 — one PI^BB optimization: the mean trajectory every 100 iterations, and its cost",
    "fig3_4_pi2_effort": "Fig. 3.4 — PI^BB iterations to reach r_c* for each steepness",
    "fig3_5_precision": "Fig. 3.5 — precision of the learned policy: goal and height deviations",
    "fig3_6_shapes": "Fig. 3.6 — the trajectory shapes the policy can produce",
    "fig3_7_times": "Fig. 3.7 — task- and motion-planning time per run over the plan length",
    "fig3_8_shapes": "Fig. 3.8 — the (r_c, r_L) shapes used in the experiment",
    "fig3_9_shapes_varied": "Fig. 3.9 — the (r_c, r_L) shapes used with varying block sizes",
    "trajectories_by_action_type": "Executed TCP paths, one of each action type, with the blocked spans",
    "tracking": "The hand against the DMP: commanded and executed paths, tracking error per action",
    "grasp_yaws": "The grasp yaw chosen for each pick of run 1 (blue: jaws along Y, orange: along X)",
    "intrusion": "One intrusion: the forearm's separation from the robot, reactive and open loop, with S_p, S_w "
                 "and the reactive phase rate",
    "detour": "A detour around the forearm at rest in the way (R.12–R.13): the remaining path it left and the "
              "detour, from above and from the side, and the separation with the thresholds of an obstacle at rest",
    "dense_grasp_yaws": "The grasp yaw per pick of the dense run (pitch 0.10 × 0.065 m): the jaws turn to X "
                        "where the neighbours along Y leave no room",
}

VIDEOS = {"dense": "a dense layout: pitch 0.10 × 0.065 m, grasps with the jaws along X where Y is too tight",
          "intrusion": "an intruding forearm, the robot reacting (it slows and stops, then resumes)",
          "intrusion_open_loop": "the same episode open loop (the thesis' execution): the hand runs into the forearm",
          "tower": "a tower built: six blocks spread on the table stacked into one, by friction grasps",
          **{f"arm_{name}": f"the {label}: one pick-and-place over the same grid (--robot {name})" for name, label in
             (("panda", "Franka Panda"), *((name, arm.label) for name, arm in ARMS.items()))}}
