"""The ``flowmo`` command's tools for a person, beside the stages' verbs that the workflow's rules call.

Each tool is a module here with a docstring (its ``--help``), ``add_arguments(parser)`` and ``main(args) -> int``
(the exit status). A module is imported only when its verb runs, so a tool's heavy imports (torch, Snakemake)
cost the workflow's jobs nothing. The verbs and what they are for are documented once, in docs/usage.md.
"""

from __future__ import annotations

#: verb -> (module, one line of help)
TOOLS = {
    "compare": ("flowmo.tools.compare", "a run's summaries beside a reference's, each value with both intervals"),
    "time-split": ("flowmo.tools.time_split", "where a run's time went, per stage and rule, from the workflow's DAG "
                                              "and its benchmark files; its wall time projected on more cores"),
    "calibrate-los": ("flowmo.tools.calibrate_los", "the LOS controllers on every cell of the grid beside the "
                                                    "paper's LOS block (Table 1)"),
    "device-check": ("flowmo.tools.device_check", "what the paper profile will cost on this GPU, in at most 8 "
                                                  "minutes: one JSON summary"),
    "estimate": ("flowmo.tools.estimate", "the default run's wall time on this machine, projected from the "
                                          "reference's job times and a minute of timed units"),
    "reference": ("flowmo.tools.reference", "rebuild a reference from a run: its summaries, models, job times and "
                                            "this machine's unit times"),
    "docs": ("flowmo.tools.docs", "rebuild the docs' generated blocks (the profiles table) from their sources; "
                                  "--check fails where one differs"),
}
