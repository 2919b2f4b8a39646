"""Layer 1, the plant: a vehicle following a path (paper, "Problem Statement").

Read in this order: `params` (the vehicle and every assumption), `paths` (arc length,
curvature, look-ahead P_s), `random_paths` (the paper's random paths), `roll` (load
transfer, the one-DOF roll model) and `contact` (the same roll plane in pymunk),
`vehicle` (the planar rigid body), `pursuit` (the steering), `drive` (N vehicles on N
paths, one control step at a time, failures by name; the loop over the steps is
`revo_lite.env.evaluate`). Last, `single`: the same closed loop for one vehicle on Python
floats, which `drive` runs for N = 1 (numpy's per-call overhead made one vehicle ~15x
slower per vehicle-step).
"""

from revo_lite.sim.drive import DrivingSim
from revo_lite.sim.params import G, VehicleParams
from revo_lite.sim.paths import Path, curvature
from revo_lite.sim.pursuit import PursuitConfig
from revo_lite.sim.random_paths import PathConfig, random_path
from revo_lite.sim.vehicle import FAILURES, ROLL_ENGINES, Vehicle

__all__ = [
    "FAILURES",
    "G",
    "ROLL_ENGINES",
    "DrivingSim",
    "Path",
    "PathConfig",
    "PursuitConfig",
    "Vehicle",
    "VehicleParams",
    "curvature",
    "random_path",
]
