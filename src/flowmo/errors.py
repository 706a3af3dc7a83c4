"""The base of every error that the ``flowmo`` command reports as one line naming the thing and what is wrong.

Each stage defines its own subclass beside its code (``ConfigError``, ``DatasetError``, ``TrainingError``,
``CheckpointError``, ``PlanError``); the command catches this base, so it never has to import a stage (and,
for LOS planning cells, torch) just to name its errors.
"""


class FlowmoError(Exception):
    pass
