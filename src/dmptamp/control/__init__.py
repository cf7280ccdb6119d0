"""The robot's reactive control, pure numpy and called once per control step (2 ms):

- `separation`: speed and separation monitoring of ISO/TS 15066, (R.1), (R.2), (R.12);
- `phase`: a path played in control steps whose phase slows and stops, (R.3)–(R.5);
- `regrounding`: a moved goal bent into the rest of a rollout, a rollout from the commanded state, (R.6)–(R.9);
- `detour`: an obstacle come to rest, what a detour around it starts from, its planes (R.13);
- `geometry`: the exact separation between a capsule and the hand's boxes, (R.10)–(R.11);
- `callbacks`: what the controller may ask the online loop during a motion (a new target, a detour).

Nothing here knows MuJoCo: the simulator (`sim.following`) feeds in what it measures.
"""
