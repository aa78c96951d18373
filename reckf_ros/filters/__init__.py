"""The filter core: cubature Kalman filters (CKF, RECKF), their point rules, and the
small linear Kalman filter the estimators and the signal observers share.

Pure numpy and the standard library (no ROS); the fixed API is the one in
``shared/spec/interface.md`` ("The filter core"). :mod:`.rules` holds the point
rules, :mod:`.cubature` the two cubature filters, :mod:`._linalg` the small linear
algebra and validation they share.
"""
from .cubature import CKF, RECKF, identity
from .linear import LinearKF
from .rules import EmbeddedRule, PointRule, SphericalRadialRule

__all__ = ['PointRule', 'SphericalRadialRule', 'EmbeddedRule', 'CKF', 'RECKF', 'LinearKF', 'identity']
