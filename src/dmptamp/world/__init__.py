"""The world model shared by the task planner, the obstacle description and the simulator."""
