"""The 2D aquatic surface-vehicle simulator (paper: "Environment, Vehicles, and Tasks")."""

from flowmo.sim.dynamics import (
    ACTION_DIM,
    STATE_DIM,
    STATE_NAMES,
    WORKSPACE,
    Dynamics,
    pose_targets,
    rollout,
    rollout_batch,
)
from flowmo.sim.flows import FLOW_FAMILIES, Flow, FlowBatch, make_flow
from flowmo.sim.vehicles import BOATS, MORPHOLOGIES, PARAM_NAMES, VehicleParams, sample_vehicle, top_speed

__all__ = [
    "ACTION_DIM", "BOATS", "FLOW_FAMILIES", "MORPHOLOGIES", "PARAM_NAMES", "STATE_DIM", "STATE_NAMES", "WORKSPACE",
    "Dynamics", "Flow", "FlowBatch", "VehicleParams", "make_flow", "pose_targets", "rollout", "rollout_batch",
    "sample_vehicle",
    "top_speed",
]
