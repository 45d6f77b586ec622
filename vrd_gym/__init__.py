"""vrd-gym: soft landing of a small lander with Variable Radius Drum legs.

The physics core (``vrd_gym.params``, ``vrd_gym.physics``) reproduces the one-third lander model
of Seriani, "A New Mechanism for Soft Landing in Robotic Space Exploration"; the simulation layer
(``vrd_gym.simulation``) steps batches of landers.
"""

from .params import GRAVITY_PRESETS, SPRING_MODELS, LanderParams
from .simulation import DropResult, LanderBatch, SimulationError, simulate_batch, simulate_drop

__version__ = "0.1.0"

__all__ = [
    "GRAVITY_PRESETS",
    "SPRING_MODELS",
    "DropResult",
    "LanderBatch",
    "LanderParams",
    "SimulationError",
    "__version__",
    "simulate_batch",
    "simulate_drop",
]
