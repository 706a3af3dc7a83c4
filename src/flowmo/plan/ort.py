"""The planner's candidate rollout on ONNX Runtime (``plan.rollout: onnxruntime``; paper/PROTOCOL.md, section 21).

A learned cell's predictor rolls out every candidate of every episode at each planning round; that rollout is
almost all of a learned cell's time. With ``plan.rollout: onnxruntime`` the job traces its model's own
``rollout`` once, at its first decision (``torch.onnx.export``'s tracing exporter, at the planner's horizon
and any number of rows), and runs the trace on ONNX Runtime's CPU provider at the job's torch threads,
without spinning. No second implementation of a model exists: the graph is the torch code's own trace, made
in the job from the loaded weights, never stored. The encoder and ``encode_embeddings`` (once per episode and
decision) stay in torch. Only the float order of the products changes; the tests hold the traced rollout to
the suite's float32 rule (section 20) against torch's.
"""

from __future__ import annotations

import io
import warnings

import numpy as np
import torch

from flowmo.errors import FlowmoError
from flowmo.models.base import state_parts

ROLLOUTS = ("torch", "onnxruntime")


class RolloutError(FlowmoError, RuntimeError):
    """A rollout backend that cannot run here."""


def _onnxruntime():
    try:
        import onnxruntime
    except ImportError as e:
        raise RolloutError(f"plan.rollout: onnxruntime needs the onnxruntime package, which this environment lacks "
                           f"({e}); `bash install.sh` installs it from environment.lock, or set plan.rollout: "
                           f"torch") from e
    return onnxruntime


class _Poses(torch.nn.Module):
    """``model.rollout``'s poses from the model state's tensors, flat, and the candidates."""

    def __init__(self, model, tuple_state: bool):
        super().__init__()
        self.model, self.tuple_state = model, tuple_state

    def forward(self, *args):
        *state, fut = args
        return self.model.rollout(tuple(state) if self.tuple_state else state[0], fut)[0]


class OrtRollout:
    """``model.rollout(state, candidates)[0]`` as an ONNX Runtime session, traced from ``state`` and ``fut``
    (examples of the model state and of the (B, H, 3) candidates; the trace holds for any B at this H)."""

    def __init__(self, model, state, fut: torch.Tensor, threads: int):
        ort = _onnxruntime()
        parts = state_parts(state)
        self.horizon = int(fut.shape[1])
        self.names = [f"state{i}" for i in range(len(parts))] + ["candidates"]
        graph = io.BytesIO()
        with torch.no_grad(), warnings.catch_warnings():
            warnings.simplefilter("ignore")  # the tracing exporter's deprecation and tracer notes
            torch.onnx.export(_Poses(model, isinstance(state, tuple)).eval(), (*parts, fut), graph,
                              input_names=self.names, output_names=["poses"], dynamo=False,
                              dynamic_axes={n: {0: "rows"} for n in [*self.names, "poses"]})
        opts = ort.SessionOptions()
        opts.intra_op_num_threads = opts.inter_op_num_threads = int(threads)
        opts.add_session_config_entry("session.intra_op.allow_spinning", "0")
        opts.graph_optimization_level = ort.GraphOptimizationLevel.ORT_ENABLE_ALL
        self.session = ort.InferenceSession(graph.getvalue(), opts, providers=["CPUExecutionProvider"])
        self.inputs = {i.name for i in self.session.get_inputs()}  # a state tensor the poses never read is traced out

    def __call__(self, state, fut: torch.Tensor) -> np.ndarray:
        """The poses (B, H + 1, 4), float32, of candidates ``fut`` (B, H, 3) from ``state`` (B rows)."""
        if int(fut.shape[1]) != self.horizon:
            raise RolloutError(f"the traced rollout holds horizon {self.horizon}, not {int(fut.shape[1])}")
        feed = {n: t.contiguous().numpy() for n, t in zip(self.names, (*state_parts(state), fut)) if n in self.inputs}
        return self.session.run(None, feed)[0]
