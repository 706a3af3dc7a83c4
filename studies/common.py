"""What the studies' drivers share: the profiles they load and the results CSVs they read by column name.

A driver is run as a file (``.venv/bin/python studies/<study>/<script>.py``), so it puts the checkout on
``sys.path`` and imports this module as ``studies.common``; a study imports no other study's folder, and the
``flowmo`` package imports no study.
"""

from __future__ import annotations

from flowmo.config import DEFAULT_CONFIG_PATH, load
from flowmo.io import read_csv_rows


def profile_option(ap) -> None:
    """``--profile YAML`` (repeatable): the profiles merged, in order, over ``config/config.yaml``."""
    ap.add_argument("--profile", action="append", default=[], metavar="YAML",
                    help="a profile merged over config/config.yaml (repeatable, merged in order)")


def planning_options(ap, work_help: str) -> None:
    """The options of a driver that plans validation episodes: ``--profile``, ``--work`` (its folder),
    ``--threads`` (torch's, 1 as the workflow's cells) and ``--episodes`` (per cell)."""
    profile_option(ap)
    ap.add_argument("--work", required=True, help=work_help)
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--episodes", type=int, default=1, help="validation planning episodes per cell")


def load_profiles(profiles) -> dict:
    """``config/config.yaml`` with ``profiles`` merged over it, validated (``flowmo.config.load``)."""
    return load([DEFAULT_CONFIG_PATH, *profiles])


def read_rows(path, columns) -> list[dict]:
    """The rows of the CSV ``path`` as dicts by column (``flowmo.io.read_csv_rows``), refusing a file that
    lacks any of ``columns``."""
    header, rows = read_csv_rows(path, SystemExit)
    missing = [c for c in columns if c not in header]
    if missing:
        raise SystemExit(f"{path}: lacks column(s) {missing} (has {header})")
    return rows
