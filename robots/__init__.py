"""Robot models: data and kinematics (numpy, CasADi, pinocchio); no planner, no HTTP."""

from robots.registry import get, names

__all__ = ["get", "names"]
