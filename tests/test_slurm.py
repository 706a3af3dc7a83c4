"""The SLURM profile on a real single-node SLURM cluster on localhost (Debian's slurm-wlm and munge).

The suite installs the two packages where they are missing (conftest's SYSTEM_TOOLS, before any test runs; it
needs root and Debian's package registry: without either, or with FLOWMO_TESTS_NO_INSTALL set, the test is
skipped, saying why), starts munged, slurmctld and slurmd on this machine, runs the
quick test profile (`tests/quick.yaml`) through `profiles/slurm` (adapted to a 2-CPU node without GPUs or
accounting), and checks the outputs equal those of a local run of it.
"""

import os
import shutil
import signal
import subprocess
import time
from pathlib import Path

import pytest
import yaml
from conftest import QUICK_PROFILE, require_tools, rule_threads, snakemake_cmd
from test_resilience import outputs

from flowmo.config import REPO_ROOT
from flowmo.stages import STAGES

SLURM_CONF = """\
ClusterName=flowmo
SlurmctldHost=localhost
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
AccountingStorageType=accounting_storage/none
JobAcctGatherType=jobacct_gather/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core_Memory
SchedulerType=sched/backfill
MinJobAge=600
ReturnToService=2
StateSaveLocation={d}/state
SlurmdSpoolDir={d}/spool
SlurmctldPidFile={d}/slurmctld.pid
SlurmdPidFile={d}/slurmd.pid
SlurmctldLogFile={d}/slurmctld.log
SlurmdLogFile={d}/slurmd.log
SlurmctldPort=16817
SlurmdPort=16818
NodeName=localhost CPUs=2 RealMemory=12000 State=UNKNOWN
PartitionName=debug Nodes=localhost Default=YES MaxTime=INFINITE State=UP
"""


def _munge_answers():
    """Whether a munged answers on the default socket: a socket file alone may be a dead daemon's."""
    return subprocess.run(["munge", "-n"], capture_output=True).returncode == 0


@pytest.fixture(scope="session")
def slurm_tools():
    """Skip where SLURM is missing after the session's installs, before the quick run (a session fixture, so set
    up first) is started for nothing."""
    require_tools("SLURM")


@pytest.fixture(scope="module")
def cluster(slurm_tools, tmp_path_factory):
    d = tmp_path_factory.mktemp("slurm")
    for sub in ("state", "spool"):
        (d / sub).mkdir()
    # at the default path: srun inside a batch job reads /etc/slurm/slurm.conf (SLURM_CONF is not passed on)
    conf = Path("/etc/slurm/slurm.conf")
    backup = conf.read_bytes() if conf.exists() else None
    conf.parent.mkdir(parents=True, exist_ok=True)
    conf.write_text(SLURM_CONF.format(d=d))
    env = dict(os.environ, SLURM_CONF=str(conf))
    munged = None  # the munged this test starts (in the foreground, in its own process group), if any
    if not _munge_answers():  # none runs, or a dead one left its socket behind (munged --force replaces it)
        os.makedirs("/run/munge", exist_ok=True)
        shutil.chown("/run/munge", "munge", "munge")
        munged = subprocess.Popen(["runuser", "-u", "munge", "--", "/usr/sbin/munged", "--foreground", "--force"],
                                  start_new_session=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        deadline = time.time() + 30
        while not _munge_answers() and time.time() < deadline:
            time.sleep(0.2)
        if not _munge_answers():
            pytest.fail("munged did not answer within 30 s (`munge -n` failed)")
    subprocess.run(["/usr/sbin/slurmctld", "-f", str(conf)], check=True, env=env)
    subprocess.run(["/usr/sbin/slurmd", "-f", str(conf)], check=True, env=env)
    deadline = time.time() + 60
    while time.time() < deadline:
        out = subprocess.run(["sinfo", "-h", "-o", "%T"], capture_output=True, text=True, env=env).stdout
        if out.strip() in ("idle", "mixed", "allocated"):
            break
        time.sleep(0.5)
    else:
        pytest.fail(f"the SLURM node did not come up: {(d / 'slurmctld.log').read_text()[-2000:]}")
    yield env, d
    subprocess.run(["scancel", "--user", "root"], env=env, capture_output=True)
    for pid_file in ("slurmd.pid", "slurmctld.pid"):
        try:
            os.kill(int((d / pid_file).read_text()), signal.SIGTERM)
        except (OSError, ValueError):
            pass
    if munged is not None:  # by the process group id it kept, never by name
        os.killpg(munged.pid, signal.SIGTERM)
        munged.wait(timeout=30)
    if backup is None:
        conf.unlink()
    else:
        conf.write_bytes(backup)


def local_profile(d):
    """profiles/slurm adapted to this cluster: 2 CPUs, no GPUs (the GPU rules at gpu=0), no accounting, and each
    rule at the thread count the local workflow gives it (a training's float sums depend on it, so the outputs
    can match the local run's)."""
    prof = yaml.safe_load((REPO_ROOT / "profiles" / "slurm" / "config.yaml").read_text())
    prof["set-threads"] = {rule: min(n, rule_threads(rule)) for rule, n in prof["set-threads"].items()}
    for res in prof["set-resources"].values():
        res["mem_mb"] = min(res["mem_mb"], 4000)
    for rule in (name for name, stage in STAGES.items() if stage.device):  # the node has no GPU: the rules' own
        prof["set-resources"].setdefault(rule, {})["gpu"] = 0  # gpu=1 would ask SLURM for one
    # fewer, larger submissions than on a real cluster: each stage's jobs in one (the profile's own groups stay)
    stages = {"train": ["train", "count_params"], "evaluation": ["evaluate", "ablation", "probes", "gather_prediction"]}
    for group, rules in stages.items():
        prof["groups"].update(dict.fromkeys(rules, group))
        prof["group-components"][group] = 100  # a bound: all of the stage's jobs
    prof["group-components"].update({"los_cells": 16, "learned_cells": 16})
    prof.update({"slurm-status-command": "squeue", "slurm-no-account": True, "latency-wait": 5, "jobs": 8,
                 "slurm-logdir": str(d / "logs"), "slurm-keep-successful-logs": True,
                 "slurm-init-seconds-before-status-checks": 2, "seconds-between-status-checks": 2})
    out = d / "profile"
    out.mkdir(exist_ok=True)
    (out / "config.yaml").write_text(yaml.safe_dump(prof))
    return out


def test_the_test_profile_runs_on_slurm_with_the_local_runs_outputs(slurm_tools, cluster, quick_workdir, tmp_path):
    env, d = cluster
    wd = tmp_path / "wd"
    wd.mkdir()
    cmd = snakemake_cmd(wd, "all", "--configfile", *QUICK_PROFILE, "--profile", str(local_profile(d)))
    proc = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=1200)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-5000:]
    submissions = {p.relative_to(d / "logs").parts[0] for p in (d / "logs").rglob("*.log")}
    assert {"rule_generate_dataset", "rule_summarize_plan"} <= submissions, "the jobs ran as SLURM jobs"
    assert any(name.startswith("group_") for name in submissions), "grouped jobs went as one submission"
    slurm, local = outputs(wd), outputs(quick_workdir)
    assert set(slurm) == set(local)
    differ = [k for k in local if slurm[k] != local[k]]
    assert not differ, f"outputs differ between the SLURM and the local run: {differ}"


def test_the_cluster_and_gpu_profiles_name_only_the_workflows_rules():
    """A rule named in a profile's groups, threads or resources that the workflow lacks would be ignored without
    a word (its jobs left ungrouped, at the default threads): every name is one of the rule files' rules."""
    from conftest import workflow_rules

    rules = set().union(*workflow_rules().values())
    assert {"figure", "table", "table_of_csv", "train", "plan_cell_learned", "plan_cells_learned"} <= rules
    for name in ("slurm", "gpu"):
        prof = yaml.safe_load((REPO_ROOT / "profiles" / name / "config.yaml").read_text())
        for key in ("groups", "set-threads", "set-resources"):
            assert set(prof.get(key) or {}) <= rules, (name, key, set(prof.get(key) or {}) - rules)
