"""VOD: Velocity Optimisation using Direct computation (the paper's baseline).

Section "Computing the Time optimal Velocity Profile" of the paper, after Shiller & Lu
(1992) and Bobrow, Dubowsky & Gibson (1985). Three steps, one module each, to read in
this order:

1. `revo_lite.vod.limits`: the **velocity limit curve** v_lim(kappa), the minimum of the
   speed limits that sliding, rollover, contact, the roll limit and v_max set under VOD's
   quasi-static, rigid-body model (`velocity_limit_curve`, `limit_terms`).
2. `revo_lite.vod.profile`: the **time-optimal profile** under that curve, a linear
   program whose solution is the bang-bang profile of one backward and one forward pass:
   first as two plain loops (`optimal_velocity_profile`), then the same passes without a
   loop for a batch (`optimal_velocity_profile_batch`, what the controller runs for a batch).
3. `revo_lite.vod.controller`: the **receding-horizon controller** (`VODController`,
   `VODConfig`): every control step, the profile over the look-ahead P_s from the current
   speed, and the throttle that realises its initial acceleration.

Then `revo_lite.vod.identified`: the **identified VOD** (`VODConfig.identified()`), two
of the paper's assumptions replaced by what the simulator shows (a speed-dependent lateral
limit, a plan that ends beyond P_s), each with the assumption it makes.
`revo_lite.vod.single` is steps 1-3 again for one vehicle on Python floats, what the
controller runs for a single env (the same bits as the batch form, three times faster): read
the three modules above for the method.
"""

from revo_lite.vod.controller import VODConfig, VODController
from revo_lite.vod.identified import (
    IDENTIFIED_BEYOND_HORIZON_M,
    IDENTIFIED_LATERAL_LIMIT,
    lateral_speed_limit,
)
from revo_lite.vod.limits import (
    IDENTIFIED_LIMIT_NAMES,
    LIMIT_NAMES,
    limit_terms,
    velocity_limit_curve,
)
from revo_lite.vod.profile import optimal_velocity_profile, optimal_velocity_profile_batch

__all__ = [
    "IDENTIFIED_BEYOND_HORIZON_M",
    "IDENTIFIED_LATERAL_LIMIT",
    "IDENTIFIED_LIMIT_NAMES",
    "LIMIT_NAMES",
    "VODConfig",
    "VODController",
    "lateral_speed_limit",
    "limit_terms",
    "optimal_velocity_profile",
    "optimal_velocity_profile_batch",
    "velocity_limit_curve",
]
