"""The results page (flowmo.summary): the reference's page is the one its own summaries make, and it says each
headline number beside the paper's with the distance between them."""

import csv

from flowmo.config import REPO_ROOT
from flowmo.paper import values as P
from flowmo.summary import page

REFERENCE = REPO_ROOT / "reference" / "default"


def test_the_shipped_reference_page_is_the_one_its_summaries_make():
    assert (REFERENCE / "summary.md").read_text() == page(REFERENCE), \
        "stale: .venv/bin/flowmo summary --in results=reference/default --out md=reference/default/summary.md"


def test_the_page_opens_with_the_run_and_says_each_learned_success_beside_the_papers():
    text = page(REFERENCE)
    lines = text.splitlines()
    assert lines[0] == "# Results of the default run" and lines[2].startswith("- commit: `")
    assert lines[3].startswith("- profile: default") and lines[4].startswith("- machine: ")
    rows = {(r["method"], r["boat"]): r for r in csv.DictReader(open(REFERENCE / "plan" / "summary.csv"))
            if r["task"] == r["flow"] == "all"}
    k, n = int(rows["flowmo", "twin"]["successes"]), int(rows["flowmo", "twin"]["episodes"])
    ours, paper = 100 * k / n, P.TABLE1["flowmo", "twin"][0]
    sentence = next(line for line in lines if line.startswith("- FlowMo-WM plans ") and " of twin " in line)
    assert sentence.startswith(f"- FlowMo-WM plans {ours:.1f} % [")
    claims = {r["id"]: r for r in csv.DictReader(open(REFERENCE / "claims.csv"))}
    verdict = claims["table1_flowmo_twin_success_pct"]["verdict"]
    assert f"the paper: {paper:.1f} %; {abs(ours - paper):.1f} points {'below' if ours < paper else 'above'}; " \
           f"Table 1's entry: {verdict}" in sentence and sentence.endswith(".")
    # the ceiling's sentence, on the same episodes
    assert any(line.startswith("- The shared planner over the true simulator (the ceiling) plans ")
               and line.endswith(" of the same twin episodes.") for line in lines)
    assert f"| FlowMo-WM | {ours:.1f} [" in text and "## The claims check" in text
