r"""The estimator objects the nodes, ``evaluate`` and the tests all drive.

Plain timestamped samples in (seconds, SI units, wheels in the order FL, FR,
RL, RR), estimate + standard deviation + status out. No ROS imports. One
estimator a module: :mod:`.mass`, :mod:`.cg`; what they share in :mod:`.base`,
their wheel inputs in :mod:`.wheels`, what a turn does in :mod:`.lateral`, the
CG's tyre calibration in :mod:`.tyre_calibration`. Each reads its parameters once, into the frozen config
:func:`reckf_ros.parameters.config_class` makes from the one table (``cfg``).
"""
from .base import Estimate
from .cg import CGEstimator
from .mass import MassEstimator

__all__ = ['Estimate', 'MassEstimator', 'CGEstimator']
