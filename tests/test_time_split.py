"""benchmarks/time_split.py's projection of a run's wall time on more cores, on planted job times."""

import sys
from pathlib import Path

import pytest

from flowmo.config import REPO_ROOT

sys.path.insert(0, str(REPO_ROOT / "benchmarks"))
import time_split  # noqa: E402


def _job(rel: str, s: float) -> dict:
    rel = Path(rel)
    return {"rel": rel, "stage": time_split.stage_of(rel), "s": s, "threads": time_split.THREADS.get(rel.parts[0], 1)}


def planted() -> list[dict]:
    """Data (1 s), two trainings (10 s and 20 s), each model's evaluation on 2 threads (2 s), four learned cells
    per model (3 s each), eight LOS cells (1 s each) and a summary (1 s)."""
    jobs = [_job("generate_dataset/train.tsv", 1), _job("train/a.tsv", 10), _job("train/b.tsv", 20),
            _job("evaluate/a.tsv", 2), _job("evaluate/b.tsv", 2)]
    jobs += [_job(f"plan/{m}/twin/reach/f{k}.tsv", 3) for m in "ab" for k in range(4)]
    jobs += [_job(f"plan/pid_los/twin/reach/f{k}.tsv", 1) for k in range(8)]
    return jobs + [_job("plan/summary.tsv", 1)]


def test_the_projection_follows_the_critical_path_and_the_cores():
    jobs = planted()
    # one core: everything in a row (the 2-thread evaluations scaled down to the one core)
    assert time_split.project(jobs, 1) == pytest.approx(sum(j["s"] for j in jobs))
    # many cores: data, b's training, its evaluation or cells, then the summary
    assert time_split.project(jobs, 64) == pytest.approx(1 + 20 + 3 + 1)
    # two cores: no faster than the critical path, no slower than the work shared out after b's training
    two = time_split.project(jobs, 2)
    assert 1 + 20 + 3 + 1 <= two <= sum(j["s"] for j in jobs) / 2 + 20
    assert time_split.project(jobs, 4) <= two <= time_split.project(jobs, 1)
