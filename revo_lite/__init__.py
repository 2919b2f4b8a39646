"""revo_lite: time-optimal velocity control of a ground vehicle, with and without RL.

Reproduces Hartmann, Shiller & Azaria, "Deep Reinforcement Learning for Time
Optimal Velocity Control using Prior Knowledge".
"""

from revo_lite.params import VehicleParams

__version__ = "0.1.0"

__all__ = ["VehicleParams", "__version__"]
