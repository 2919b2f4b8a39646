"""Why VOD-like driving at ~3.7 m/s "slid" on tests/data/slide_at_3mps_path.npy.

The path (101 points, 2.81 m apart, smallest Menger radius 4.68 m) loops: it turns left
by ~340 degrees between s = 40 and 100 m and crosses itself, segment 15-16 (s = 42-47 m,
first pass) with segment 27 (s = 76-79 m, second pass). The drive that was reported (tau = 0.3
below 3.67 m/s, -0.3 above 4.17 m/s, else 0; reset seed 72) ended at control step 63 with
failure "slide" at 3.68 m/s. Cause, traced internal step by internal step (this script):

* not the tyres or the slide criterion: up to the failure the slip angles are -1.6 deg
  (front) and -1.5 deg (rear), no tyre saturated, a_y 2.1 m/s^2, steering +26.6 deg;
  not a division by a small speed either (v_x = 3.68 m/s, the low-speed blend starts
  below 3 m/s);
* the path projection: `DrivingSim` searched the closest segment among the 16 points
  from 4 behind to 12 ahead of the previous one, which at 2.81 m spacing reaches 34 m of
  arc ahead - beyond the 33 m to the later pass. At the crossing the later pass is the
  closer one: the CoM's progress jumped 44.8 -> 78.2 m in control step 61 (so the
  deviation was measured to the wrong pass from then on), the rear axle's 45.1 -> 77.8 m
  in internal step 6 of step 63. Pure pursuit's target moved to s = 82.4 m, behind and to
  the right, and the steering went from +26.6 to -23.9 deg in one 0.02 s internal step
  (the model has no steering-rate limit);
* the front slip angle became atan2(v_y + a r, v_x) - delta = 25.0 + 23.9 = 48.9 deg;
  with the linear tyre (8 per rad of load) that asks 6.8 times the load, beyond the
  friction circle mu = 5: both front tyres saturated, slip > 8 deg, so "slide" - true for
  the tyres at that instant (a_y -19.5 m/s^2, a_x -10.9 m/s^2 in that step, hence the
  3.68 -> 2.98 m/s drop), but caused by a wrong closest point, not by the driving.

Fix (revo_lite.sim.drive.PROJECTION_REACH_M): the window is also bounded in arc length,
4 m behind to 12 m ahead of the previous segment's start. On the 1 m random paths every
segment of the 16-point window lies inside that, so they are bitwise unchanged (checked:
`evaluate(None, "vod", evaluation_paths(300, seed=10_000))` and `revo-lite reproduce
--preset smoke` identical before and after). With it the drive completes its 100 steps.

Run:  python -m benchmarks.studies.slide_at_3mps
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

import revo_lite
from revo_lite.sim import drive, single

FIXTURE = Path(__file__).resolve().parents[2] / "tests" / "data" / "slide_at_3mps_path.npy"


def run(reach) -> None:
    drive.PROJECTION_REACH_M = reach
    env = revo_lite.make_env("vod")
    obs, info = env.reset(seed=72, options={"path": np.load(FIXTURE)})
    rows, real_project = [], single.PathLists.project

    def project(self, qx, qy, hint, window, reach_m=None):  # record every projection
        out = real_project(self, qx, qy, hint, window, reach_m)
        rows.append(out)
        return out

    single.PathLists.project = project
    try:
        for step in range(100):
            speed = info["speed"]
            tau = 0.3 if speed < 3.67 else (-0.3 if speed > 4.17 else 0.0)
            rows.clear()
            obs, reward, terminated, truncated, info = env.step(np.array([tau], np.float32))
            v = env.unwrapped.sim.vehicle
            s_rear, s_com = rows[0::2], rows[1::2]  # rear axle, then CoM, per internal step
            if 59 <= step <= 64 or terminated:
                print(
                    f"  step {step:3d} v {info['speed']:.2f} m/s  s_rear {s_rear[-1][0]:6.1f} "
                    f"s_com {s_com[-1][0]:6.1f}  steer {math.degrees(v.steer[0]):6.1f} deg  "
                    f"slip front {math.degrees(v.slip[0, 0]):6.1f} deg  a_y {v.ay[0]:6.2f}  "
                    f"failure {info.get('failure', '')!r}"
                )
            if terminated or truncated:
                break
    finally:
        single.PathLists.project = real_project
    print(f"  -> {step + 1} steps, failure {info.get('failure', 'none')!r}")


if __name__ == "__main__":
    reach = drive.PROJECTION_REACH_M
    print("16-point window only (before the fix):")
    run(None)
    print(f"window and reach {reach} m (now):")
    run(reach)
    drive.PROJECTION_REACH_M = reach
