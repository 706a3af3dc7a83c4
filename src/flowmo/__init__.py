"""FlowMo-WM reproducibility artifact: simulator, dataset, world models, evaluation, planning, figures."""

__version__ = "0.1.0"
