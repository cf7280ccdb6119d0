"""An arm's joint trajectory for a TCP trajectory: the IK at the control rate, within the joints' limits.

The TCP trajectory (`motion.trajectory`) is sampled every control period dt, as the simulator commands
it (the target moves linearly between waypoints), and the arm's differential IK (`sim.arm_control.ArmIK`,
the controller's own, started from the IK's solution at the first waypoint) takes one step of dt onto
each sample: q_j, j = 0 … n.  Joint velocities are its differences from rest, q̇_j = (q_j − q_{j−1})/dt;
accelerations the change of velocity over one waypoint interval Δ = m dt, q̈_j = (q̇_{j+m} − q̇_j)/Δ,
coming to rest after the end — the joint-space image of the TCP trajectory's ÿ_k (a waypoint's change
of velocity belongs to its interval, not to the one control period in which linear interpolation puts
it).  The DMP of Table 3.2 (α = 10) still moves at 3–10 cm/s at its last waypoint, and the simulator
stops it there, as this trajectory does: that stop is what most often sets the time scale.

Time scaling.  Where a joint would exceed its velocity limit q̇_max or its acceleration limit q̈_max, the
whole trajectory is slowed uniformly by s = max(1, max_j |q̇_j| / q̇_max, √(max_j |q̈_j| / q̈_max)): the
same joint path at times s t_j, q̇ / s, q̈ / s² (a geometric path's time scaling, exact).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import mink
import numpy as np

from dmptamp.arrays import FloatArray
from dmptamp.errors import InputError
from dmptamp.io import JSONObject
from dmptamp.motion.trajectory import Trajectory
from dmptamp.sim.arm_control import ArmIK
from dmptamp.world.grid import Layout
from dmptamp.world.stacks import Scene

CONTROL_PERIOD = 0.002   # s: the simulator's time step, at which the arm's servos are commanded
TCP_TOLERANCE = 0.001    # m: the farthest the joints' TCP may stray from the trajectory (the tests' tracking bound)
MAX_SAMPLES = 1_000_000  # joint samples in one trajectory (33 min at 2 ms)


class ArmDescription(Protocol):
    """What a joint trajectory needs of an arm (`sim.panda.PandaSpec`, `sim.arms.ArmSpec`)."""

    def ik(self, layout: Layout | Scene) -> ArmIK:
        """The arm's IK, its base where a scene of `layout` puts it."""

    def joint_limits(self) -> tuple[tuple[float, ...], tuple[float, ...]]:
        """Each arm joint's velocity (rad/s) and acceleration (rad/s²) limit."""


@dataclass(frozen=True)
class JointTrajectory:
    """An arm's joints in time: n + 1 samples of time (s), angle (rad), velocity (rad/s), acceleration (rad/s²)."""

    joints: tuple[str, ...]
    time: FloatArray            # (n+1,) s, every control period (times `time_scale`)
    positions: FloatArray       # (n+1, J) rad
    velocities: FloatArray      # (n+1, J) rad/s
    accelerations: FloatArray   # (n+1, J) rad/s²
    time_scale: float           # ≥ 1: how much slower than the TCP trajectory, to stay within the limits
    tcp_error: float            # m: the farthest the joints' TCP (forward kinematics) strays from the TCP trajectory
    velocity_limits: tuple[float, ...]
    acceleration_limits: tuple[float, ...]

    @property
    def duration(self) -> float:
        """How long the motion takes (s)."""
        return float(self.time[-1])

    def to_json(self) -> JSONObject:
        """The joint trajectory as `dmptamp trajectory --robot` writes it (SI units, radians)."""
        return {"joints": list(self.joints), "duration_s": self.duration, "time_scale": self.time_scale,
                "tcp_error_mm": round(self.tcp_error * 1000, 4), "time_s": self.time.round(9).tolist(),
                "positions": self.positions.round(9).tolist(), "velocities": self.velocities.round(9).tolist(),
                "accelerations": self.accelerations.round(9).tolist(),
                "velocity_limits": list(self.velocity_limits), "acceleration_limits": list(self.acceleration_limits)}


def joint_trajectory(arm: ArmDescription, layout: Layout | Scene, trajectory: Trajectory,
                     control_period: float = CONTROL_PERIOD) -> JointTrajectory:
    """The joint trajectory that moves the arm's TCP along `trajectory`, its base where `layout`'s scene puts it.

    Args:
        arm: the arm (its IK and its joints' limits).
        layout: the grid or stacking scene the arm stands beside.
        trajectory: the TCP's trajectory (`Motion.trajectory`).
        control_period: the joint samples' spacing before time scaling (s).

    Returns:
        The joint trajectory at the control rate, slowed where a joint would exceed its limits.

    Raises:
        InputError: not an arm, layout or trajectory; a control period that is not positive and at most the
            trajectory's waypoint spacing, or too many samples; a trajectory that leaves the arm's reach (the start
            out of reach, or the joints' TCP more than `TCP_TOLERANCE` from it anywhere) (exit code 2).
    """
    _check(arm, layout, trajectory, control_period)
    ik = arm.ik(layout)
    n_joints = len(ik.chain.joints)
    if ik.solve(trajectory.positions[0], float(trajectory.yaws[0])) is None:
        raise InputError(f"the {ik.chain.label} cannot reach {np.round(trajectory.positions[0], 3).tolist()} "
                         "with its hand down")
    steps = max(1, round(trajectory.duration / control_period))
    t = np.linspace(0.0, trajectory.duration, steps + 1)
    targets = np.column_stack([np.interp(t, trajectory.time, trajectory.positions[:, d]) for d in range(3)])
    yaws = np.interp(t, trajectory.time, trajectory.yaws)
    dt = trajectory.duration / steps
    q, reached = np.empty((steps + 1, n_joints)), np.empty((steps + 1, 3))
    for j in range(steps + 1):
        if j:
            try:
                ik.step(targets[j], dt, float(yaws[j]))
            except mink.NoSolutionFound:   # no joint velocity within the limits moves the hand towards it
                raise InputError(f"the {ik.chain.label} cannot follow the trajectory at t = {t[j]:.3f} s "
                                 f"({np.round(targets[j], 3).tolist()} m): its joints' limits leave no way there; "
                                 "out of reach with the hand down, or too fast for the control period") from None
        q[j] = ik.q[:n_joints]
        reached[j] = ik.configuration.data.site(ik.chain.tcp_site).xpos + ik.base
    velocity = np.zeros_like(q)
    velocity[1:] = np.diff(q, axis=0) / dt
    m = max(1, round(trajectory.duration / (len(trajectory.time) - 1) / dt))   # control periods per waypoint
    ahead = np.concatenate([velocity[m:], np.zeros((m, n_joints))])
    acceleration = (ahead - velocity) / (m * dt)
    stray = np.linalg.norm(reached - targets, axis=1)
    if stray.max() > TCP_TOLERANCE:
        far = int(stray.argmax())
        raise InputError(f"the {ik.chain.label} cannot follow the trajectory: {stray.max() * 1000:.1f} mm from it at "
                         f"t = {t[far]:.3f} s ({np.round(targets[far], 3).tolist()} m): out of reach with the hand "
                         "down, or too fast for the control period")
    v_max, a_max = (np.asarray(limit, dtype=float) for limit in arm.joint_limits())
    scale = max(1.0, float(np.max(np.abs(velocity) / v_max)), float(np.sqrt(np.max(np.abs(acceleration) / a_max))))
    return JointTrajectory(ik.chain.joints, t * scale, q, velocity / scale, acceleration / scale**2, scale,
                           float(stray.max()), tuple(v_max), tuple(a_max))


def _check(arm: object, layout: object, trajectory: object, control_period: float) -> None:
    if not (callable(getattr(arm, "ik", None)) and callable(getattr(arm, "joint_limits", None))):
        raise InputError(f"a joint trajectory needs an arm (hand_spec of 'panda', a built-in arm or an MJCF file), "
                         f"got {type(arm).__name__}")
    if not isinstance(layout, (Layout, Scene)):
        raise InputError(f"a joint trajectory needs the grid's Layout or the stacking Scene, "
                         f"got {type(layout).__name__}")
    if not isinstance(trajectory, Trajectory):
        raise InputError(f"a joint trajectory follows a Trajectory (Motion.trajectory()), "
                         f"got {type(trajectory).__name__}")
    spacing = trajectory.duration / max(1, len(trajectory.time) - 1)
    if not (isinstance(control_period, (int, float)) and 0 < control_period <= spacing):
        raise InputError(f"the control period must be positive and at most the waypoints' spacing ({spacing:.4g} s), "
                         f"got {control_period!r}")
    if trajectory.duration / control_period > MAX_SAMPLES:
        raise InputError(f"a {trajectory.duration:g} s trajectory at {control_period:g} s is more than {MAX_SAMPLES} "
                         "joint samples: give a shorter duration or a longer control period")
