# Helpers shared by all rules.

import os
import sys

from flowmo.config import sections_json, validate as flowmo_validate
from flowmo.models import MODELS

# What snakemake's validation (JSON schema) cannot check: ordered ranges, proportions.
flowmo_validate(config)

# Rules call `flowmo`; the bin folder of the Python that runs Snakemake goes
# first on PATH, so the workflow works from a virtualenv whether or not it is
# activated.
os.environ["PATH"] = os.path.dirname(sys.executable) + os.pathsep + os.environ.get("PATH", "")

SPLITS = ["train", "test"]


wildcard_constraints:
    split="|".join(SPLITS),


def config_json(*sections):
    """Canonical JSON of the config sections a job depends on, passed as a param.

    Snakemake reruns a job whose params changed, so a job reruns only when one
    of its own sections changes.
    """
    return sections_json(config, *sections)


def _one_model(model):
    """The config with only ``model``'s architecture in its models section."""
    return dict(config, models={k: v for k, v in config["models"].items() if k not in MODELS or k == model})


def train_config_json(model):
    """The sections a model's training depends on, with only that model's architecture.

    Changing another model's architecture does not rerun this model's training.
    """
    return sections_json(_one_model(model), "seed", "render", "windows", "models", "train")


def eval_config_json(model):
    """What a model's evaluation depends on: its training's sections and the eval section."""
    return sections_json(_one_model(model), "seed", "render", "windows", "models", "train", "eval")
