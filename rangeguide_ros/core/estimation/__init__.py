"""
Range-rate estimation: the interface, scalar filters, the range-only EKF, the registry.

``base`` defines :class:`RangeRateEstimator`; ``scalar`` the filters on the range
alone; ``ekf`` the Gaussian-sum EKF that also uses the pursuer's own motion;
``registry`` builds one by name.
"""

from .base import RangeEstimate, RangeRateEstimator
from .ekf import RangeOnlyEKF
from .registry import ESTIMATORS, make_estimator
from .scalar import ConstantVelocityKalman, FiniteDifference, LevantDifferentiator

__all__ = ['ESTIMATORS', 'ConstantVelocityKalman', 'FiniteDifference', 'LevantDifferentiator',
           'RangeEstimate', 'RangeOnlyEKF', 'RangeRateEstimator', 'make_estimator']
