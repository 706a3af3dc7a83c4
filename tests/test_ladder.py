"""The planner's ladder (``flowmo.plan.ladder``): a rung without error is the planner's ceiling, draw for draw;
the differential response is exact for the truth and for a common position error in still water (the dynamics
are translation invariant there), falls as each candidate's own error grows; the summary's ratios are the sums'
and its bad inputs are refused."""

import numpy as np
import pytest
from conftest import profile

from flowmo.io import write_csv
from flowmo.names import LADDER_RUNGS
from flowmo.plan.cell import planner_settings, run_cell
from flowmo.plan.ladder import (
    EPISODE_COLUMNS,
    RESPONSE_COLUMNS,
    DegradedPredictor,
    LadderError,
    describe,
    response_candidates,
    response_horizons,
    response_stats,
    response_terms,
    run_rung,
    rung_error,
    summarize_ladder,
)
from flowmo.plan.tasks import Tracker, sample_task
from flowmo.seeding import rng_for
from flowmo.sim import make_flow, sample_vehicle

QUIET = lambda message: None


def test_each_rung_names_its_error_and_its_sizes_and_an_unknown_rung_is_refused():
    lad = profile("default")["plan"]["ladder"]
    assert rung_error(lad, "pose")[1].tolist() == [0.16, 0.16, 0.06]
    assert rung_error(lad, "velocity")[1].tolist() == [0.16, 0.16, 0.06, 0.08, 0.08, 0.05]
    assert rung_error(lad, "candidate_3")[1].tolist() == [0.1, 0.1, 0.06]
    assert {describe(lad, r) for r in LADDER_RUNGS}.__len__() == len(LADDER_RUNGS)
    with pytest.raises(LadderError, match="unknown ladder rung 'candidate_4'"):
        rung_error(lad, "candidate_4")


def test_a_rung_without_error_plans_the_ceilings_episodes_draw_for_draw():
    """The planner's generators are the ceiling's own and the error's come from a namespace of their own, so a
    candidate rung of size zero plans each of the grid's cells exactly as the ceiling's cell does."""
    cfg = profile("test")
    cfg["plan"]["ladder"]["candidate"][0] = [0.0, 0.0]
    episodes, response = run_rung(cfg, "candidate_1", "twin", QUIET)
    for flow in cfg["plan"]["flows"]:
        ceiling = run_cell(cfg, "ceiling", "twin", "reach", flow, log=QUIET)
        mine = [r for r in episodes if r[3] == flow]
        assert [r[5] for r in mine] == ceiling["success"].astype(int).tolist()
        assert [r[6] for r in mine] == [f"{d:.6f}" for d in ceiling["final_distance"]]
        assert [r[7] for r in mine] == ceiling["steps"].tolist()
    # and its predictions are the truth's: the response is exactly right
    assert response and all(float(r[7]) == pytest.approx(float(r[8]), rel=1e-12) and float(r[9]) == 0.0
                            for r in response)


def test_rungs_are_deterministic_and_their_errors_change_what_is_planned():
    cfg = profile("test")
    a = run_rung(cfg, "candidate_3", "twin", QUIET)
    assert a == run_rung(cfg, "candidate_3", "twin", QUIET)
    assert a[1] != run_rung(cfg, "candidate_1", "twin", QUIET)[1]


def _still_water(n=4, candidates=24, flow="none"):
    cfg = profile("default")
    rng = rng_for(0, "test-ladder")
    params = np.stack([sample_vehicle("twin", rng, cfg["sim"]["boats"]).values for _ in range(n)])
    flows = [make_flow(flow, rng, cfg["sim"]["flows"]) for _ in range(n)]
    state = np.zeros((n, 9))
    state[:, :2] = 5.0 + rng.uniform(-0.5, 0.5, (n, 2))  # far from the walls
    state[:, 2] = rng.uniform(-np.pi, np.pi, n)
    state[:, 3] = 0.3
    settings, _ = planner_settings({**cfg["plan"]["planner"], "candidates": candidates, "horizon": 20})
    insts = [sample_task("reach", rng_for(0, "test-ladder-task", i)) for i in range(n)]
    tracker = Tracker(insts)
    base = np.clip(rng.normal(0, 0.4, (n, 20, 3)), -1, 1)
    base[..., 2] = 0.0
    cand = response_candidates(base, settings, True, [(rng_for(0, "test-ladder-noise"), n)])
    make = lambda kind, sigma, seed: DegradedPredictor("twin", params, flows, cfg["sim"]["dt"], cfg["sim"]["substeps"],
                                                       candidates, kind, sigma, [(rng_for(0, "err", seed), n)])
    return cfg, state, cand, tracker, settings, make


def _explained(pred, true, cand, tracker, settings, horizons=(10, 20)):
    xd, dd, ee, rank = response_terms(pred, true, cand, tracker.goals, tracker.idx, tracker.n_goals, settings,
                                      horizons)
    return 1 - ee.sum(axis=0) / dd.sum(axis=0), xd.sum(axis=0) / dd.sum(axis=0), rank


def test_the_response_is_exact_for_the_truth_and_for_a_common_position_error_in_still_water():
    cfg, state, cand, tracker, settings, make = _still_water()
    truth = make("none", [], 0)
    truth.observe(state)
    true = truth(cand)
    explained, gain, rank = _explained(true, true, cand, tracker, settings)
    assert np.all(explained == 1.0) and np.allclose(gain, 1.0, rtol=1e-12) and np.allclose(rank, 1.0)
    shifted = make("pose", [0.3, 0.3, 0.0], 1)  # a common offset of the position only
    shifted.observe(state)
    explained, gain, _ = _explained(shifted(cand), true, cand, tracker, settings)
    assert np.allclose(explained, 1.0, atol=1e-9) and np.allclose(gain, 1.0, atol=1e-9)
    turned = make("pose", [0.0, 0.0, 0.3], 2)  # a common heading error turns every displacement
    turned.observe(state)
    assert np.all(_explained(turned(cand), true, cand, tracker, settings)[0] < 1 - 1e-3)


def test_each_candidates_own_error_explains_less_the_larger_it_is():
    cfg, state, cand, tracker, settings, make = _still_water(n=8, flow="uniform")
    truth = make("none", [], 0)
    truth.observe(state)
    true = truth(cand)
    shares = []
    for k, sigma in enumerate(([0.02, 0.01], [0.1, 0.06], [0.3, 0.2])):
        p = make("candidate", [sigma[0], sigma[0], sigma[1]], 10 + k)
        p.observe(state)
        shares.append(_explained(p(cand), true, cand, tracker, settings)[0][1])
    assert shares[0] > shares[1] > shares[2] and shares[0] > 0.5


def test_the_response_horizons_are_10_20_and_the_planners_each_at_most_it():
    assert response_horizons(45) == (10, 20, 45)
    assert response_horizons(20) == (10, 20)
    assert response_horizons(5) == (5,)


def _response_file(path, entry, values):
    rows = [[entry, "twin", "reach", "none", e, t, 5, xd, dd, ee, rank] for e, t, xd, dd, ee, rank in values]
    write_csv(path, RESPONSE_COLUMNS, rows)


def test_the_summary_takes_its_ratios_of_the_sums_and_refuses_what_is_missing(tmp_path):
    values = [(0, 0, 1.0, 2.0, 0.5, 0.5), (0, 5, 3.0, 2.0, 1.5, 1.0), (1, 0, 0.0, 4.0, 4.0, -0.5)]
    rows = [{c: str(v) for c, v in zip(RESPONSE_COLUMNS, ["x", "twin", "reach", "none", e, t, 5, xd, dd, ee, r])}
            for e, t, xd, dd, ee, r in values]
    got = response_stats(rows, (5,), 9, 200, 0, ("test",))[5]
    assert got["gain"][0] == pytest.approx(4.0 / 8.0) and got["explained"][0] == pytest.approx(1 - 6.0 / 8.0)
    assert got["rank"][0] == pytest.approx(1.0 / 3.0) and got["spread"] == pytest.approx(np.sqrt(8.0 / (3 * 8)))
    assert got["gain"][1] <= got["gain"][0] <= got["gain"][2]

    cfg = profile("test")
    plan = tmp_path / "summary.csv"
    ceiling = tmp_path / "ceiling.csv"
    head = ["method", "boat", "task", "flow", "episodes", "successes"]
    write_csv(plan, head, [["flowmo", "twin", "all", "all", 2, 1]])
    write_csv(ceiling, head, [["ceiling", "twin", "all", "all", 2, 2]])
    paths = []
    for rung in LADDER_RUNGS:
        ep = tmp_path / f"{rung}.csv"
        write_csv(ep, EPISODE_COLUMNS, [[rung, "twin", "reach", "none", 0, 1, "0.1", 10],
                                        [rung, "twin", "reach", "uniform", 0, 0, "2.0", 300]])
        _response_file(tmp_path / f"{rung}.response.csv", rung, values)
        paths += [ep, tmp_path / f"{rung}.response.csv"]
    _response_file(tmp_path / "flowmo.response.csv", "flowmo", values)
    text = summarize_ladder(*paths, tmp_path / "flowmo.response.csv", plan_summary=plan, ceiling_summary=ceiling,
                            table=tmp_path / "ladder.csv", cfg=cfg, log=QUIET)
    lines = text.splitlines()
    assert len(lines) == 1 + 2 + len(LADDER_RUNGS)  # the ceiling, each rung and the one model, at h = 5
    assert lines[1].startswith("ceiling,twin,") and ",1.0000,1.0000,1.0000," in lines[1]
    assert lines[-1].startswith("flowmo,twin,the learned world model,2,1,50.00,")
    with pytest.raises(LadderError, match="no episodes of the ladder's rung flow_hidden"):
        summarize_ladder(*[p for p in paths if "flow_hidden" not in p.name], plan_summary=plan,
                         ceiling_summary=ceiling, table=tmp_path / "x.csv", cfg=cfg, log=QUIET)
    write_csv(tmp_path / "bad.csv", ["a", "b"], [[1, 2]])
    with pytest.raises(LadderError, match="bad.csv: not a ladder file"):
        summarize_ladder(tmp_path / "bad.csv", plan_summary=plan, ceiling_summary=ceiling, table=tmp_path / "x.csv",
                         cfg=cfg, log=QUIET)


def test_the_ladders_table_and_figure_show_each_entry_at_h_20_or_the_shorter_horizon(tmp_path):
    from flowmo.figures import ladder, ladder_table
    from flowmo.plan.ladder import LADDER_COLUMNS

    rows = []
    for entry, success, explained in (("ceiling", 100.0, 1.0), ("pose", 97.5, 0.99), ("velocity", 95.0, 0.9),
                                      ("flow_hidden", 80.0, 0.7), ("candidate_1", 90.0, 0.5),
                                      ("candidate_2", 70.0, -2.0), ("candidate_3", 50.0, -20.0),
                                      ("flowmo", 45.0, 0.68)):
        for h in (10, 20, 45):
            rows.append([entry, "twin", "e", 80, int(success * 0.8), success, success - 10, min(success + 5, 100),
                         h, 100, 0.7, 0.6, 0.8, explained, explained - 0.1, explained + 0.1, 0.4, 0.3, 0.5,
                         0.17])
    write_csv(tmp_path / "ladder.csv", LADDER_COLUMNS, rows)
    ladder_table.build(tmp_path / "ladder.csv", tmp_path / "t.tex", tmp_path / "t.csv", tmp_path / "t.md")
    md = (tmp_path / "t.md").read_text()
    flowmo_row = "| Twin-thruster boat | FlowMo-WM | e | 45.0 [35.0, 50.0] (36/80) | 0.70 [0.60, 0.80] |"
    assert "Gain @20" in md and flowmo_row in md and "Own velocity error, large" in md
    assert md.count("| Twin-thruster boat |") == 8, "one row per entry, at one horizon"
    ladder.build(tmp_path / "ladder.csv", tmp_path / "f.pdf", tmp_path / "f.png")
    assert (tmp_path / "f.pdf").read_bytes()[:4] == b"%PDF"
    write_csv(tmp_path / "empty.csv", LADDER_COLUMNS, [])
    from flowmo.figures.common import FigureError

    with pytest.raises(FigureError, match="empty.csv: has no rows"):
        ladder.build(tmp_path / "empty.csv", tmp_path / "g.pdf", tmp_path / "g.png")
