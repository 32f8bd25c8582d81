"""The training-free event rules of Yu et al. on one track's kinematic samples (DESIGN.md §3).

Each model has a frame-level trigger, a looser border condition, and an event-level validity
test, decided on border runs (`runs.py`): the turning model (`turning.py`: left, right, U-turn)
and the linear model (`linear.py`: starts, stops). Each module opens with the paper's model in
one paragraph, then one paragraph per policy that extends it, each with its own switch: with
every switch off, the rules are the paper's.
"""

from traffic3d.core.kinematics.rules.linear import LinearDetector, LinearParams
from traffic3d.core.kinematics.rules.runs import Candidate
from traffic3d.core.kinematics.rules.turning import TurnDetector, TurnParams

__all__ = ["Candidate", "LinearDetector", "LinearParams", "TurnDetector", "TurnParams"]
