"""Every `snakemake` command the documentation writes runs as written.

The collector reads each command from the README, docs/, the other Markdown files, the Snakefile's and rule
files' comments, the config files' and profiles' comment headers, the benchmarks', studies' and tools'
docstrings: fenced code
blocks, inline code spans (`...`, also across a line break) and comment lines that begin with a command, with
a `.venv/bin/snakemake`, a plain `snakemake` or a `python -m snakemake` in front, shell quoting, `&&` chains,
trailing `# comments` and `\\` line continuations read as a shell reads them. Placeholders are replaced from
``PLACEHOLDERS``; one not in it fails the command's test rather than being dropped.

Each distinct command is then checked twice:

* statically (``refusals``), against what Snakemake's own argument parser reads from it: one `--configfile`
  flag at most (argparse keeps the last of several, silently dropping the others), every word that flag takes
  an existing config file (it takes every word up to the next flag, so a target after it, as in
  `--configfile config/paper.yaml all`, is read as a config file), and a local run gives the cores it may use
  (Snakemake refuses to run without them, though a dry run passes);
* by running it (``run_documented``) in an empty workdir with a copy of the checkout's workflow, as
  ``TREATMENTS`` says: a dry run for most, for real for the few a dry run cannot check. It must exit 0 and the
  run's config must be config/config.yaml merged with exactly the files the command names.
"""

import contextlib
import glob
import json
import re
import shlex
import subprocess
from dataclasses import dataclass, field
from pathlib import Path

import pytest
from conftest import REPO_MARK, checkout_copy, snakemake_as_user, snakemake_env

from flowmo.config import REPO_ROOT, load

#: Where the commands are written, as globs relative to the repository root. Markdown-like files are read
#: for code blocks and code spans; the others (``COMMENTED``) for their full-line `#` comments.
SOURCES = ("README.md", "ARCHITECTURE.md", "docs/*.md", "paper/*.md", "figures/README.md", "reference/*.md",
           "benchmarks/*.py", "benchmarks/*.md", "studies/*.md", "studies/*/*.md", "studies/*/*.py",
           "src/flowmo/tools/*.py",
           "workflow/Snakefile", "workflow/rules/*.smk", "config/*.yaml", "profiles/*/config.yaml",
           "workflow/profiles/*/config.yaml")
COMMENTED = (".yaml", ".smk", "Snakefile")

#: Each placeholder a command may hold, with the real value its test substitutes: a documented target.
PLACEHOLDERS = {
    "<target>": "figures/failure_by_flow.pdf",  # README: "Each target (a file) runs as ... <target>"
    "{model}": "flowmo",
}
#: What reads as a placeholder: `<name>`, `{name}`, `...`, or a word (or a value after `=`) in capitals, such
#: as `N` or `FILE`.
PLACEHOLDER = re.compile(r"<[^<>\s]+>|\{[^{}\s]*\}|\.\.\.|(?:^|(?<==))[A-Z][A-Z_]*$")

#: The commands a dry run in an empty workdir cannot check as written, by flag: how each is checked instead.
TREATMENTS = {
    "--unlock": ("run", "it removes a killed run's lock files: run for real, which is cheap in an empty workdir "
                        "(it reads the workflow and runs no job)"),
    "--report": ("report", "it collects the figures and tables of a finished run: run for real in the empty "
                           "workdir, where it must read the workflow and stop only at the first report file "
                           "that the run would have made"),
    "--rerun-incomplete": ("dry-run", "it matters after a killed run only; in an empty workdir there is nothing "
                                      "incomplete, and the dry run checks that it parses and the DAG builds"),
}
#: How a report run in an empty workdir stops when the command is right: at the run's missing outputs.
REPORT_NEEDS_A_RUN = "marked for report but does not exist"

#: Modes of Snakemake that run no job, so need no `--cores`.
NO_JOBS = ("dryrun", "touch", "unlock", "report", "lint", "list_rules", "list_target_rules", "dag", "rulegraph",
           "filegraph", "summary", "detailed_summary", "cleanup_metadata", "list_changes", "delete_all_output",
           "delete_temp_output", "archive", "containerize", "create_envs_only", "print_compilation")
CONFIG_SUFFIXES = (".yaml", ".yml", ".json")
SHELL_OPERATORS = set(";&|()")


@dataclass
class Command:
    """One documented command: the arguments after the executable, placeholders substituted, and where it is
    written (every place, once deduplicated)."""

    argv: tuple
    written: list = field(default_factory=list)  # "source:line: the command as written"
    unresolved: list = field(default_factory=list)  # placeholders with no entry in PLACEHOLDERS

    def where(self) -> str:
        return "; ".join(self.written)


# ---- the collector ---------------------------------------------------------------------------------------------

def _segments(text: str):
    """The simple commands of one shell line, each as its words (quoting, comments and `&&` as a shell reads
    them)."""
    lex = shlex.shlex(text, posix=True, punctuation_chars=";&|()")
    lex.whitespace_split = True
    seg = []
    for tok in lex:
        if set(tok) <= SHELL_OPERATORS:
            yield seg
            seg = []
        else:
            seg.append(tok)
    yield seg


def _snakemake_args(words):
    """The arguments after the snakemake executable, or None when the words run something else."""
    while words and re.fullmatch(r"\w+=.*", words[0]):  # VAR=value before the command
        words = words[1:]
    if words and re.fullmatch(r"(?:\S*/)?snakemake", words[0]):
        return words[1:]
    if len(words) >= 3 and re.fullmatch(r"(?:\S*/)?python[\d.]*", words[0]) and words[1:3] == ["-m", "snakemake"]:
        return words[3:]
    return None


def _substitute(args):
    out, unresolved = [], []
    for word in args:
        for hole in PLACEHOLDER.findall(word):
            if hole in PLACEHOLDERS:
                word = word.replace(hole, PLACEHOLDERS[hole])
            else:
                unresolved.append(hole)
        out.append(word)
    return tuple(out), unresolved


def commands_in(text: str, bare_ok: bool = True):
    """The snakemake commands of one line of shell (or one code span): ``(argv, unresolved)`` each. A span that
    is the bare word `snakemake` names the tool and is no command (``bare_ok=False``)."""
    if not re.search(r"(?<![\w-])snakemake(?![\w-])", text):
        return []
    text = re.sub(r"^\s*\$\s+", "", text)  # a shell prompt
    found = []
    for words in _segments(text):
        args = _snakemake_args(words)
        if args is not None and (args or bare_ok):
            found.append(_substitute(args))
    return found


def _line_of(text: str, offset: int) -> int:
    return text.count("\n", 0, offset) + 1


def _join_continuations(lines):
    """``(lineno, text)`` lines with the `\\`-continued ones joined to their first."""
    out, pending = [], None
    for no, line in lines:
        if pending is not None:
            pending = (pending[0], pending[1][:-1] + " " + line.strip())
        else:
            pending = (no, line)
        if pending[1].rstrip().endswith("\\"):
            pending = (pending[0], pending[1].rstrip())
            continue
        out.append(pending)
        pending = None
    if pending is not None:
        out.append(pending)
    return out


def _spans(text: str):
    """``(offset, content)`` of each inline code span (any run of backticks, closed by one as long), its line
    breaks read as spaces."""
    for m in re.finditer(r"(?<!`)(`+)(?!`)(.+?)(?<!`)\1(?!`)", text, re.S):
        yield m.start(), " ".join(m.group(2).split())


def _markdown(text: str):
    """``(line, command text, from a code line)`` for a Markdown-like file: fenced blocks line by line, then
    the code spans of the rest."""
    code, prose, fence = [], [], None
    for no, line in enumerate(text.split("\n"), 1):
        m = re.match(r"\s*(```+|~~~+)", line)
        if fence is None and m:
            fence = m.group(1)
            prose.append("")
        elif fence is not None and line.strip().startswith(fence):
            fence = None
            prose.append("")
        elif fence is not None:
            code.append((no, line))
            prose.append("")
        else:
            prose.append(line)
    for no, line in _join_continuations(code):
        yield no, line, True
    rest = "\n".join(prose)
    for offset, span in _spans(rest):
        yield _line_of(rest, offset), span, False


def _commented(text: str):
    """``(line, command text, from a code line)`` for a file read for its comments: each full-line comment
    that begins with a command, then the code spans of the other comment lines."""
    comments = [(no, m.group(1)) for no, line in enumerate(text.split("\n"), 1)
                if (m := re.match(r"\s*#(.*)$", line))]
    is_command = lambda s: _snakemake_args(s.split()[:3] or [""]) is not None or s.lstrip().startswith("$ ")
    command_lines = set()
    joined = _join_continuations(comments)
    for no, line in joined:
        if line.strip() and is_command(line.strip()):
            command_lines.add(no)
            yield no, line, True
    # the other comment lines, one text per line of the file, so that a span may wrap
    lines = text.split("\n")
    only = ["" for _ in lines]
    for no, line in comments:
        if no not in command_lines:
            only[no - 1] = line
    rest = "\n".join(only)
    for offset, span in _spans(rest):
        yield _line_of(rest, offset), span, False


def collect(paths, root: Path = REPO_ROOT) -> list:
    """Every snakemake command written in ``paths`` (files under ``root``), deduplicated by its arguments, in
    the order first written."""
    commands: dict = {}
    for path in paths:
        text = Path(path).read_text()
        rel = Path(path).relative_to(root) if Path(path).is_relative_to(root) else Path(path)
        reader = _commented if str(path).endswith(COMMENTED) else _markdown
        for no, written, code_line in reader(text):
            for argv, unresolved in commands_in(written, bare_ok=code_line):
                cmd = commands.setdefault(argv, Command(argv))
                cmd.written.append(f"{rel}:{no}: {written.strip()}")
                cmd.unresolved += [u for u in unresolved if u not in cmd.unresolved]
    return list(commands.values())


def source_files(root: Path = REPO_ROOT) -> list:
    files = []
    for pattern in SOURCES:
        files += sorted(Path(p) for p in glob.glob(str(root / pattern)))
    return files


DOCUMENTED = collect(source_files())


def _id(cmd: Command) -> str:
    return " ".join(cmd.argv) or "<no arguments>"


# ---- the static check ------------------------------------------------------------------------------------------

def configfile_flags(argv) -> list:
    return [a for a in argv if re.fullmatch(r"--configfiles?(=.*)?", a)]


def written_configfiles(argv) -> list:
    """The config files a reader takes the command to name: every word after each `--configfile` flag up to
    the next option."""
    files, taking = [], False
    for a in argv:
        if m := re.fullmatch(r"--configfiles?(?:=(.*))?", a):
            taking = m.group(1) is None
            files += [m.group(1)] if m.group(1) else []
        elif a.startswith("-"):
            taking = False
        elif taking:
            files.append(a)
    return files


def parsed(argv, root: Path = REPO_ROOT):
    """Snakemake's own reading of the command, its profiles applied, as run from ``root`` with its workflow."""
    from snakemake.cli import parse_args

    with contextlib.chdir(root):
        return parse_args(["-s", str(root / "workflow" / "Snakefile"), *argv])[1]


def refusals(argv, root: Path = REPO_ROOT) -> list:
    """Why the command does not run as written, as Snakemake reads it: empty when it does."""
    found = []
    flags = configfile_flags(argv)
    if len(flags) > 1:
        found.append(f"--configfile is given {len(flags)} times: Snakemake keeps the last only and silently "
                     f"drops {' '.join(written_configfiles(argv)[:-1])}; give one flag with every file, the "
                     "overlay last (--configfile config/paper.yaml config/seeds.yaml)")
    try:
        args = parsed(argv, root)
    except SystemExit as e:
        return found + [f"Snakemake cannot parse it (exit {e.code})"]
    for f in args.configfile:
        if f.suffix not in CONFIG_SUFFIXES or not (root / f).is_file():
            found.append(f"Snakemake reads {str(f)!r} as a config file (--configfile takes every word up to the "
                         "next option), not as a target: put the targets before --configfile")
    if not any(getattr(args, mode, None) for mode in NO_JOBS):
        local = getattr(args, "executor", None) in (None, "local")
        if (args.cores is None and args.jobs is None) if local else args.jobs is None:
            found.append("Snakemake refuses to run it: a local run needs --cores (a remote one --jobs), "
                         "from the command line or a profile")
    return found


# ---- running a command -----------------------------------------------------------------------------------------

def treatment(argv) -> tuple:
    """``(how, reason)``: the first of ``TREATMENTS`` the command holds, else a dry run."""
    for a in argv:
        flag = a.split("=", 1)[0]
        if flag in TREATMENTS:
            return TREATMENTS[flag]
    return "dry-run", "a dry run of the command as written"


def run_documented(argv, repo: Path, wd: Path) -> subprocess.CompletedProcess:
    """The command run from the root of ``repo`` (a copy of the checkout) on its workflow, in the empty
    workdir ``wd``, as its treatment says."""
    wd.mkdir(parents=True)
    (wd / REPO_MARK).write_text(str(repo))
    how, _ = treatment(argv)
    extra = ["--dry-run"] if how == "dry-run" else []
    return subprocess.run(snakemake_as_user(wd, *extra, *argv), cwd=repo, env=snakemake_env(wd),
                          capture_output=True, text=True, timeout=600)


def run_config(wd: Path) -> dict:
    """The config the workflow ran with (written once per run, named by its hash, under .snakemake/flowmo/)."""
    files = list((wd / ".snakemake" / "flowmo").glob("config-*.json"))
    assert len(files) == 1, f"the run wrote {len(files)} run configs, not one: {files}"
    return json.loads(files[0].read_text())


def expected_config(argv, repo: Path) -> dict:
    """config/config.yaml merged with every file the command names, in order, as a reader takes it."""
    if any(re.fullmatch(r"--config(=.*)?|-C", a) for a in argv):
        pytest.fail("the command sets --config values, which expected_config does not read: extend it")
    cfg = load([repo / "config" / "config.yaml", *(repo / f for f in written_configfiles(argv))])
    return json.loads(json.dumps(cfg))


def _tail(proc, n=40) -> str:
    return "\n".join((proc.stdout + proc.stderr).strip().split("\n")[-n:])


@pytest.fixture(scope="module")
def repo_copy(tmp_path_factory):
    return checkout_copy(tmp_path_factory.mktemp("checkout"))


# ---- the collector's tests -------------------------------------------------------------------------------------

PLANTED_MARKDOWN = """\
# A planted page

```bash
bash install.sh && .venv/bin/snakemake --cores 2 all      # set up, run
$ snakemake --cores 2 \\
    results/tables/params.md --configfile config/test.yaml   # continued
.venv/bin/python -m pytest                # not snakemake
```

Rebuild one with `.venv/bin/snakemake --cores 2 <target>`, or (`snakemake
--unlock`, then `snakemake --cores 2 all --rerun-incomplete`). The `snakemake` tool,
snakemake 9.27.1, `snakemake-executor-plugin-slurm` and ``python -m snakemake --cores 2 claims``.
"""

PLANTED_COMMENTS = """\
# Header:
#   snakemake --cores 2 all                       # default profile
#   .venv/bin/snakemake all --configfile config/paper.yaml \\
#       --profile profiles/gpu
# merged over it (`snakemake --cores 2 all
# --configfile config/test.yaml`); Every entry is a snakemake command-line option.
key: 1                   # `snakemake --cores 2 never` is a value's comment, not the header
"""


def test_collector_reads_code_blocks_spans_chains_comments_and_continuations(tmp_path):
    md, yml = tmp_path / "page.md", tmp_path / "profile.yaml"
    md.write_text(PLANTED_MARKDOWN)
    yml.write_text(PLANTED_COMMENTS)
    assert [c.argv for c in collect([md], tmp_path)] == [
        ("--cores", "2", "all"),
        ("--cores", "2", "results/tables/params.md", "--configfile", "config/test.yaml"),
        ("--cores", "2", "figures/failure_by_flow.pdf"),
        ("--unlock",),
        ("--cores", "2", "all", "--rerun-incomplete"),
        ("--cores", "2", "claims"),
    ]
    cmds = collect([yml], tmp_path)
    assert [c.argv for c in cmds] == [
        ("--cores", "2", "all"),
        ("all", "--configfile", "config/paper.yaml", "--profile", "profiles/gpu"),
        ("--cores", "2", "all", "--configfile", "config/test.yaml"),
    ]
    assert cmds[0].written == ["profile.yaml:2: snakemake --cores 2 all                       # default profile"]
    assert [w.split(":")[1] for w in cmds[1].written] == ["3"], "a continued command is where it begins"


def test_collector_deduplicates_and_keeps_every_place():
    for cmd in DOCUMENTED:
        assert cmd.written, cmd
    assert len({c.argv for c in DOCUMENTED}) == len(DOCUMENTED)
    default_run = next(c for c in DOCUMENTED if c.argv == ("--cores", "2", "all"))
    places = {w.split(":")[0] for w in default_run.written}
    assert {"README.md", "docs/usage.md", "config/config.yaml"} <= places, places


def test_collector_refuses_to_drop_an_unknown_placeholder(tmp_path):
    page = tmp_path / "page.md"
    page.write_text("Run `snakemake --cores 2 <target>` or `snakemake --cores N results/<thing>.csv`.\n")
    known, unknown = collect([page], tmp_path)
    assert known.argv == ("--cores", "2", PLACEHOLDERS["<target>"]) and not known.unresolved
    assert unknown.unresolved == ["N", "<thing>"], unknown


def test_collector_finds_the_readme_commands_and_the_profiles_table():
    """The README's first command and its profiles' commands, each row of the profiles table (docs/usage.md),
    and in every source at least as many commands as a crude search for `snakemake` followed by an option, `all`
    or a path sees."""
    readme = REPO_ROOT / "README.md"
    text = readme.read_text()
    from_readme = {c.argv for c in DOCUMENTED if any(w.startswith("README.md:") for w in c.written)}

    block = text.split("## Two commands", 1)[1].split("```", 2)[1]
    run = [line for line in block.split("\n") if "snakemake" in line]
    assert run, "the README's two commands run the pipeline with snakemake"
    for line in run:
        assert tuple(line.split("#")[0].split("snakemake", 1)[1].split()) in from_readme, line

    profiles = text.split("## Profiles", 1)[1].split("\n## ", 1)[0].split("```", 2)[1]
    for line in (line for line in profiles.split("\n") if "snakemake" in line):
        assert tuple(line.split("#")[0].split("snakemake", 1)[1].split()) in from_readme, line

    usage = (REPO_ROOT / "docs" / "usage.md").read_text()
    from_usage = {c.argv for c in DOCUMENTED if any(w.startswith("docs/usage.md:") for w in c.written)}
    section = usage.split("\n## Profiles\n", 1)[1].split("\n## ", 1)[0]
    table = section.split("\n|", 1)[1].split("\n\n", 1)[0]  # the first table: each profile's command
    rows = [r for r in ("|" + table).split("\n") if r.startswith("|")][2:]
    assert rows, "docs/usage.md has a profiles table"
    for row in rows:
        cells = [c.strip() for c in row.strip("|").split("|")]
        spans = [s for s in re.findall(r"`([^`]+)`", cells[1]) if "snakemake" in s]
        assert spans, f"the profiles table's row {cells[0]!r} gives no snakemake command: {cells[1]!r}"
        for span in spans:
            assert tuple(span.split("snakemake", 1)[1].split()) in from_usage, span

    crude = re.compile(r"(?<![\w-])snakemake\s+(?:--?[a-z]|all\b|[\w.<>{}-]+/)")
    for path in source_files():
        rel = str(path.relative_to(REPO_ROOT))
        seen = len(crude.findall(path.read_text()))
        found = sum(w.startswith(rel + ":") for c in DOCUMENTED for w in c.written)
        assert found >= seen, f"{rel}: the collector finds {found} snakemake commands, a plain search {seen}"
    assert len(DOCUMENTED) >= len(rows) + 1


# ---- the checker's tests ---------------------------------------------------------------------------------------

PLANTED_TRAP = "snakemake --cores 2 --configfile config/paper.yaml all"
PLANTED_TWO_FLAGS = "snakemake --cores 2 all --configfile config/paper.yaml --configfile config/seeds.yaml"


def _planted(tmp_path, line) -> tuple:
    page = tmp_path / "planted.md"
    page.write_text(f"Run the paper's profile:\n\n```bash\n{line}\n```\n")
    (cmd,) = collect([page], tmp_path)
    return cmd.argv


def test_checker_refuses_a_target_after_configfile(tmp_path):
    argv = _planted(tmp_path, PLANTED_TRAP)
    found = refusals(argv)
    assert any("'all' as a config file" in r for r in found), found
    assert not refusals(_planted(tmp_path, "snakemake --cores 2 all --configfile config/paper.yaml"))


def test_checker_refuses_two_configfile_flags(tmp_path):
    found = refusals(_planted(tmp_path, PLANTED_TWO_FLAGS))
    assert any("given 2 times" in r and "drops config/paper.yaml" in r for r in found), found
    assert not refusals(("--cores", "2", "all", "--configfile", "config/paper.yaml", "config/seeds.yaml"))


def test_checker_refuses_a_local_run_without_cores():
    assert any("needs --cores" in r for r in refusals(("all",)))
    for fine in [("-n", "all"), ("--unlock",), ("all", "--profile", "profiles/gpu"), ("-j", "2", "all"),
                 ("all", "--profile", "profiles/slurm")]:
        assert not refusals(fine), fine


@pytest.mark.parametrize("cmd", DOCUMENTED, ids=_id)
def test_documented_command_reads_as_written(cmd):
    assert not cmd.unresolved, (
        f"placeholder(s) {cmd.unresolved} have no entry in PLACEHOLDERS: {cmd.where()}")
    found = refusals(cmd.argv)
    assert not found, f"{cmd.where()}\n" + "\n".join(found)


# ---- the runs --------------------------------------------------------------------------------------------------

@pytest.mark.pipeline
@pytest.mark.parametrize("cmd", DOCUMENTED, ids=_id)
def test_documented_command_runs(cmd, repo_copy, tmp_path):
    """The command, as its treatment says, in an empty workdir: it exits 0 (a report: stops only at the run's
    missing outputs), and the workflow's config is config/config.yaml with exactly the files the command
    names merged over it."""
    how, why = treatment(cmd.argv)
    proc = run_documented(cmd.argv, repo_copy, tmp_path / "wd")
    ok = proc.returncode == 0 or (how == "report" and REPORT_NEEDS_A_RUN in proc.stdout + proc.stderr)
    assert ok, f"{cmd.where()}\n{how} ({why}) exited {proc.returncode}:\n{_tail(proc)}"
    assert run_config(tmp_path / "wd") == expected_config(cmd.argv, repo_copy), (
        f"{cmd.where()}\nthe run's config is not config/config.yaml merged with the files the command names")


@pytest.mark.pipeline
def test_planted_target_after_configfile_fails(repo_copy, tmp_path):
    """A page that writes `--configfile FILE all` fails its check: the checker refuses it and the dry run
    exits non-zero (Snakemake looks for a config file named `all`)."""
    argv = _planted(tmp_path, PLANTED_TRAP)
    assert refusals(argv, repo_copy)
    proc = run_documented(argv, repo_copy, tmp_path / "wd")
    assert proc.returncode != 0, _tail(proc)
    assert "all" in _tail(proc, 5), _tail(proc)


@pytest.mark.pipeline
def test_planted_two_configfile_flags_read_other_config(repo_copy, tmp_path):
    """Two `--configfile` flags dry-run cleanly but read the last file only: the checker refuses the command,
    and the run's config differs from the one the command writes."""
    argv = _planted(tmp_path, PLANTED_TWO_FLAGS)
    assert refusals(argv, repo_copy)
    proc = run_documented(argv, repo_copy, tmp_path / "wd")
    assert proc.returncode == 0, _tail(proc)
    assert run_config(tmp_path / "wd") != expected_config(argv, repo_copy)
