"""The numerical core: the grid GP prior and exact incremental conditioning (float64)."""

from suite.gp.conditioning import ConditioningError, IncrementalConditioner
from suite.gp.information import REWARDS, InformationState, mutual_information
from suite.gp.prior import GridPrior

__all__ = [
    "REWARDS",
    "ConditioningError",
    "GridPrior",
    "IncrementalConditioner",
    "InformationState",
    "mutual_information",
]
