"""The AQR-RRT planner: AQR distance, exact discretisation, MPC steering, tree, samplers.

The math modules work on arrays only; nothing in ``planning`` imports a concrete
environment.
"""

from pps_explore.planning.aqr import AQRMetric, aqr_cost_reference, aqr_features
from pps_explore.planning.config import PlannerConfig, default_config
from pps_explore.planning.linear import affine_continuize, affine_discretize
from pps_explore.planning.rrt import AQRRRT, Extension, PlannerStats
from pps_explore.planning.samplers import (
    RewardAdaptiveSampler,
    Sampler,
    UniformSampler,
    make_sampler,
)
from pps_explore.planning.steering import MPCSettings, MPCSteer
from pps_explore.planning.tree import Tree

__all__ = [
    "AQRRRT",
    "AQRMetric",
    "Extension",
    "PlannerConfig",
    "PlannerStats",
    "RewardAdaptiveSampler",
    "Sampler",
    "Tree",
    "UniformSampler",
    "default_config",
    "MPCSettings",
    "MPCSteer",
    "affine_continuize",
    "affine_discretize",
    "aqr_cost_reference",
    "aqr_features",
    "make_sampler",
]
