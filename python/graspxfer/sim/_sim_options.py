"""The settings and the outcome of a simulated grasp: SimOptions, SimResult, OUTCOMES (re-exported
by graspxfer.sim.grasp)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Optional

import numpy as np

from .._poses import checked_pose
from .decompose import DecompositionOptions


def _pose(T, name: str) -> np.ndarray:
    """graspxfer._poses.checked_pose, its rotation made exactly orthonormal for the physics."""
    T = checked_pose(T, name)
    R = T[:3, :3]
    # Re-orthonormalise the tiny residue so the physics gets an exact rotation.
    U, _, Vt = np.linalg.svd(R)
    out = T.copy()
    out[:3, :3] = U @ Vt
    return out


#: Every outcome a SimResult can report.
OUTCOMES = ("success", "collision", "missed", "slipped", "dropped")

#: Finger servo target while closed: 10 mm past the centre, so the force saturates at grip_force.
_SHUT = -0.01

#: Seconds per phase of the script (the shake lasts 1 / shake_frequency per axis).
DEFAULT_DURATIONS = {
    "settle": 0.05,
    "approach": 0.3,
    "close": 0.4,
    "squeeze": 0.1,
    "lift": 0.6,
    "hold": 0.2,
    "rest": 0.1,
}


@dataclass
class SimOptions:
    """Physics and script settings of ``simulate_grasp`` (SI units)."""

    grip_force: float = 100.0  #: N, force limit of each finger's servo (= squeeze); a Robotiq 2F-85 gives 20-235 N
    friction: float = 0.8  #: sliding friction of every geom (rubber pad on plastic/metal: 0.5-1.0)
    torsional_friction: float = 0.005  #: m, torsional friction (condim 4) about the contact normal
    density: float = 1000.0  #: kg/m^3, mass = density x volume of the mesh (water, most plastics ~ 900-1400)
    mass: Optional[float] = None  #: kg, overrides density x volume when set
    table: bool = True  #: a table at z = 0; without it gravity acts on the object only once it is grasped
    backoff: float = 0.10  #: m, pre-grasp distance behind the grasp along its approach axis (0: start at the grasp)
    min_backoff: float = 0.05  #: m, with a table: the pre-grasp comes nearer (not below this) when ``backoff`` would put the gripper into it
    lift_height: float = 0.20  #: m
    shake_angle: float = 0.35  #: rad, amplitude of the shake (about 20 degrees)
    shake_frequency: float = 2.5  #: Hz, one period per shake axis
    push_tolerance: float = 0.01  #: m, object displacement during the approach counted as a collision
    table_tolerance: float = 0.002  #: m, how far a gripper box may reach below the table surface
    drop_distance: float = 0.03  #: m, object displacement between the fingers counted as dropped
    timestep: float = 0.001  #: s, physics step (2 ms let thin parts slip out numerically)
    gravity: float = 9.81  #: m/s^2
    solref: tuple[float, float] = (0.006, 1.0)  #: contact time constant (s, >= 3 timesteps) and damping ratio
    solimp: tuple[float, float, float] = (0.95, 0.995, 0.001)  #: contact impedance (dmin, dmax, width m)
    durations: dict = field(default_factory=lambda: dict(DEFAULT_DURATIONS))  #: s per phase (see DEFAULT_DURATIONS)
    shake_axes: tuple[str, ...] = ("x", "y")  #: shaken about each in turn: "x", "y" (world), "approach" (the grasp's)
    jerk: float = 0.0  #: m, a vertical jerk after the shake: down by this and back up (0: none)
    jerk_time: float = 0.2  #: s, the jerk's duration (down and up)
    friction_range: Optional[tuple[float, float]] = (
        None  #: drawn uniformly per run, replacing ``friction`` (None: fixed)
    )
    mass_range: Optional[tuple[float, float]] = (
        None  #: the object's mass times a factor drawn uniformly per run (None: fixed)
    )
    random_seed: int = 0  #: seed of those draws when run() is given none
    decomposition: DecompositionOptions = field(default_factory=DecompositionOptions)
    cache_dir: Optional[str] = None  #: convex-decomposition cache folder (None: see graspxfer.sim.decompose)
    arm: bool = False  #: the robot's links as kinematic bodies following the hand by IK (sim/arm.py); contacts in SimResult.arm_contacts
    robot: Any = None  #: the graspxfer.Robot of ``arm`` (None: the built-in FANUC)
    T_world_base: Optional[np.ndarray] = (
        None  #: (4, 4) robot base in the world (None: the demo cell's, inv(demo.T_BASE_TABLE))
    )
    T_flange_grasp: Optional[np.ndarray] = None  #: (4, 4) grasp frame in the tip frame (None: PlannerConfig's default)
    arm_period: float = 0.01  #: s between IK updates of the links

    @classmethod
    def strict(cls, **overrides) -> SimOptions:
        """The stricter protocol (issue 24): hold 1 s after the lift, shake about world x, world y and
        the approach axis, then a 20 mm vertical jerk; every other setting as the defaults (or `overrides`)."""
        durations = dict(DEFAULT_DURATIONS)
        durations["hold"] = 1.0
        base = dict(shake_axes=("x", "y", "approach"), jerk=0.02, durations=durations)
        base.update(overrides)
        return cls(**base)

    def validate(self) -> None:
        positive = (
            "grip_force",
            "friction",
            "density",
            "lift_height",
            "shake_frequency",
            "push_tolerance",
            "drop_distance",
            "timestep",
            "torsional_friction",
        )
        for name in positive:
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and np.isfinite(v) and v > 0):
                raise ValueError(f"options.{name}: expected a finite number > 0, got {v!r}")
        for name in ("backoff", "min_backoff", "shake_angle", "table_tolerance", "gravity"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and np.isfinite(v) and v >= 0):
                raise ValueError(f"options.{name}: expected a finite number >= 0, got {v!r}")
        if self.mass is not None and not (np.isfinite(self.mass) and self.mass > 0):
            raise ValueError(f"options.mass: expected None or a finite number > 0, got {self.mass!r}")
        if self.timestep > 0.01:
            raise ValueError(f"options.timestep: expected at most 0.01 s, got {self.timestep!r}")
        for k in DEFAULT_DURATIONS:
            v = self.durations.get(k)
            if v is None or not (np.isfinite(v) and v > 0):
                raise ValueError(f"options.durations[{k!r}]: expected a finite number of seconds > 0, got {v!r}")
        axes = tuple(self.shake_axes)
        if any(a not in ("x", "y", "approach") for a in axes):
            raise ValueError(f"options.shake_axes: expected names among 'x', 'y', 'approach', got {axes!r}")
        if not (isinstance(self.jerk, (int, float)) and np.isfinite(self.jerk) and 0 <= self.jerk <= 0.1):
            raise ValueError(f"options.jerk: expected a number of metres in [0, 0.1], got {self.jerk!r}")
        if not (
            isinstance(self.jerk_time, (int, float)) and np.isfinite(self.jerk_time) and 0.02 <= self.jerk_time <= 5
        ):
            raise ValueError(f"options.jerk_time: expected a number of seconds in [0.02, 5], got {self.jerk_time!r}")
        for name, hi in (("friction_range", 10.0), ("mass_range", 100.0)):
            r = getattr(self, name)
            if r is None:
                continue
            try:
                lo_, hi_ = (float(x) for x in r)
            except (TypeError, ValueError):
                raise ValueError(f"options.{name}: expected None or a (low, high) pair, got {r!r}") from None
            if not (np.isfinite(lo_) and np.isfinite(hi_) and 0 < lo_ <= hi_ <= hi):
                raise ValueError(f"options.{name}: expected 0 < low <= high <= {hi:g}, got {r!r}")
        if not isinstance(self.random_seed, (int, np.integer)) or self.random_seed < 0:
            raise ValueError(f"options.random_seed: expected an integer >= 0, got {self.random_seed!r}")
        _ = [
            _pose(getattr(self, n), f"options.{n}")
            for n in ("T_world_base", "T_flange_grasp")
            if getattr(self, n) is not None
        ]
        if not (
            isinstance(self.arm_period, (int, float)) and np.isfinite(self.arm_period) and 0 < self.arm_period <= 1
        ):
            raise ValueError(f"options.arm_period: expected a number of seconds in (0, 1], got {self.arm_period!r}")
        self.decomposition.validate()


@dataclass
class SimResult:
    """The outcome of one simulated grasp."""

    success: bool
    outcome: str  #: one of OUTCOMES
    message: str  #: why, in words
    lift_height: float  #: m, how far the object rose from before the lift to the end
    slip: float  #: m, how far the object moved between the fingers from the squeeze to the end
    slip_lift: float  #: m, the same, from the squeeze to the end of the lift and hold
    opening: float  #: m, finger opening after the squeeze (nan when not reached)
    push: float  #: m, object displacement during the approach
    mass: float  #: kg
    sim_time: float  #: s of simulated time
    wall_time: float  #: s of wall time (building the model excluded)
    cpu_time: float = 0.0  #: s of this process's CPU time over the same span (one thread: the cost on a free core)
    phases: dict = field(default_factory=dict)  #: per phase: object height and slip at its end
    lifted: bool = False  #: still held after the lift and hold (before the shake); success implies it
    friction: float = float("nan")  #: the friction this run used (drawn when options.friction_range is set)
    #: options.arm: (phase, link, "object") per link touching the part, (phase, "arm", "unreachable") where IK failed
    arm_contacts: list = field(default_factory=list)

    def to_dict(self) -> dict[str, Any]:
        return {k: getattr(self, k) for k in self.__dataclass_fields__}
