"""The splits outside the training distribution (``ood.splits``): their flows, their seeds, their evaluation's
summary and figure (``flowmo.data.split_config``, ``flowmo.ood``)."""

import csv

import numpy as np
import pytest
from conftest import profile

from flowmo.config import ConfigError, merge, validate
from flowmo.data import OOD, DatasetError, build_episodes, dataset_flows, generate_dataset, load_dataset
from flowmo.names import FLOW_FAMILIES, MODELS

#: Each ``sim.flows`` range a split may change, as the instance values it draws: (family, config key) ->
#: values from a flow's parameters (a family of None: every family's characteristic speed).
DRAWN = {
    (None, "speed"): lambda p: np.abs(p["speed"]),
    ("vortex", "core_radius"): lambda p: p["radius"],
    ("source_sink", "core_radius"): lambda p: p["radius"],
    ("source_sink_pair", "core_radius"): lambda p: p["radius"],
    ("gradient", "sharpness"): lambda p: p["sharpness"],
    ("shear", "width"): lambda p: p["width"],
    ("turbulent_patch", "eddy_core"): lambda p: p["eddy_radius"],
    ("random_fourier", "wavelength"): lambda p: 2 * np.pi / np.hypot(p["kx"], p["ky"]),
}


def small(cfg: dict, episodes: int = 30) -> dict:
    """``cfg`` with short episodes and ``episodes`` episodes in each split: enough draws of every family."""
    over = {"data": {"steps": 70, "train_episodes": episodes, "test_episodes": episodes},
            "ood": {"splits": {n: {"episodes": episodes} for n in cfg["ood"]["splits"]}}}
    return merge(cfg, over)


def drawn(ds) -> dict:
    """{(family, key): every value the dataset's flows drew for that range}."""
    out: dict = {}
    for flow in dataset_flows(ds):
        for (family, key), fn in DRAWN.items():
            if flow.family != "none" and family in (None, flow.family):
                out.setdefault((family, key), []).extend(np.atleast_1d(fn(flow.params)))
    return {k: np.array(v) for k, v in out.items()}


@pytest.fixture(scope="module")
def datasets(tmp_path_factory):
    cfg = small(profile("default"))
    root = tmp_path_factory.mktemp("ood")
    splits = ["train", "test", *(OOD + n for n in cfg["ood"]["splits"])]
    return cfg, {s: load_dataset(generate_dataset(cfg, s, root / s.replace("/", "_"), log=lambda m: None))
                 for s in splits}


def test_the_ood_splits_flows_lie_outside_the_training_ranges_and_the_test_splits_inside(datasets):
    cfg, ds = datasets
    train = cfg["sim"]["flows"]

    def rng(flows, family, key):
        return flows[key] if family is None else flows[family][key]

    for split in ("train", "test"):
        for (family, key), v in drawn(ds[split]).items():
            lo, hi = rng(train, family, key)
            assert lo - 1e-9 <= v.min() and v.max() <= hi + 1e-9, f"{split} {family}.{key} inside training range"
    for name, split in cfg["ood"]["splits"].items():
        got = drawn(ds[OOD + name])
        changed = [(f, k) for (f, k) in DRAWN if (k in split["flows"] if f is None else k in split["flows"].get(f, {}))]
        assert changed, f"{name} changes a range"
        for family, key in changed:
            v, (lo, hi), (tlo, thi) = got[(family, key)], rng(split["flows"], family, key), rng(train, family, key)
            assert lo - 1e-9 <= v.min() and v.max() <= hi + 1e-9, f"{name} draws {family}.{key} from its own range"
            assert v.min() >= thi - 1e-9 or v.max() <= tlo + 1e-9, f"{name}'s {family}.{key} outside training's"
        fams = {FLOW_FAMILIES[i] for i in ds[OOD + name]["flow_family"]}
        assert fams <= set(split["families"]) and len(fams) > 1, f"{name} draws its own families"
    # the stronger split's flows reach beyond the training speeds where they are measured, not only as parameters
    peak = [f.peak_speed() for f in dataset_flows(ds[OOD + "stronger"]) if f.family != "none"]
    assert min(peak) >= 0.45 - 0.02, "every stronger flow peaks beyond the training range's top"


def test_no_ood_episode_appears_in_a_training_split(datasets):
    cfg, ds = datasets
    train = ds["train"]
    for name in cfg["ood"]["splits"]:
        o = ds[OOD + name]
        assert o.manifest["split"] == OOD + name
        assert not set(o["seed"].tolist()) & set(train["seed"].tolist()), "seeds from their own namespace"
        assert not set(map(tuple, o["states"][:, 0].round(9))) & set(map(tuple, train["states"][:, 0].round(9)))
        assert o.manifest["config"]["sim"]["flows"] != cfg["sim"]["flows"]
    # and the training split is the one the config makes without the OOD splits (its bytes do not depend on them)
    cols, _ = build_episodes({**cfg, "ood": {"splits": {}}}, "train")
    assert all(np.array_equal(cols[k], train[k], equal_nan=True) for k in cols)


def test_dataset_flows_rebuild_every_episodes_flow(datasets):
    _, ds = datasets
    for d in ds.values():
        for i, flow in enumerate(dataset_flows(d)):
            assert np.array_equal(flow.velocity(d["states"][i, :, :2]), d["local_flow"][i]), d.manifest["split"]


def test_window_flow_is_the_flow_along_the_true_path(datasets):
    from flowmo.ood import window_flow

    _, ds = datasets
    d = ds[OOD + "sharper"]
    h = 10
    windows = np.array([[e, t] for e in range(d.n_episodes) for t in (32, 50)])
    got = window_flow(d, windows, h)
    speed = np.array([np.linalg.norm(d["local_flow"][e, t + 1:t + h + 1], axis=-1).mean() for e, t in windows])
    assert np.allclose(got["flow_speed"], speed, rtol=1e-12, atol=1e-15)
    fam = np.array([FLOW_FAMILIES[i] for i in d["flow_family"][windows[:, 0]]])
    assert (got["flow_gradient"] > 0).all(), "every sharper family varies in space"
    # a uniform flow has no gradient; a vortex's at its centre is sqrt(2) U e^(1/2) / R (Jacobian [[0, -g], [g, 0]])
    from flowmo.sim.flows import make_flow

    class One:
        def __init__(self, flow, xy):
            self.manifest = {"flow_param_names": {flow.family: flow.param_names()}}
            self.cols = {"flow_family": np.array([FLOW_FAMILIES.index(flow.family)]),
                         "flow_params": flow.param_vector()[None], "states": np.tile(xy, (1, 40, 1))}

        def __getitem__(self, k):
            return self.cols[k]

    cfg = profile("default")["sim"]["flows"]
    vortex = make_flow("vortex", np.random.default_rng(3), cfg)
    p = vortex.params
    at_centre = window_flow(One(vortex, np.array([[[p["cx"], p["cy"]]]])), np.array([[0, 5]]), 4)
    g = abs(float(p["speed"])) * np.exp(0.5) / float(p["radius"])
    assert at_centre["flow_gradient"][0] == pytest.approx(np.sqrt(2) * g, rel=1e-5)
    uniform = make_flow("uniform", np.random.default_rng(3), cfg)
    flat = window_flow(One(uniform, np.array([[[4.0, 6.0]]])), np.array([[0, 5]]), 4)
    assert flat["flow_gradient"][0] == pytest.approx(0.0, abs=1e-9) and fam.size


@pytest.mark.parametrize("bad, match", [
    ({"stronger": {"flows": {"speed": [0.3, 0.6]}}}, r"ood\.splits\.stronger\.flows\.speed: \[0\.3, 0\.6\] overlaps"),
    ({"stronger": {"flows": {"speed": [0.8, 0.5]}}}, "low > high"),
    ({"sharper": {"flows": {"vortex": {"core": [0.1, 0.2]}}}}, r"ood\.splits\.sharper\.flows\.vortex\.core: not a "
                                                                "range of sim.flows"),
    ({"held_out": {"episodes": 4, "windows": 8, "families": ["vortex"], "flows": {}}},
     r"ood\.splits\.held_out: no flow range changed and families \['vortex'\] are in the training split"),
])
def test_a_split_inside_the_training_distribution_is_refused(bad, match):
    cfg = merge(profile("default"), {"ood": {"splits": bad}})
    with pytest.raises(ConfigError, match=match):
        validate(cfg)
    # a family that training never draws makes a split without changed ranges valid (config/holdout.yaml)
    held = merge(profile("default"), {"data": {"flow_families": {"vortex": 0}}, "ood": {"splits": {
        "held_out": {"episodes": 4, "windows": 8, "families": ["vortex"], "flows": {}}}}})
    validate(held)


def _planted_errors(path, n, episodes, gap, benefit, horizon, rng):
    """Per-window errors where FlowMo-WM leads the closest comparison model by ``gap`` and its zero context costs
    ``benefit`` at every horizon."""
    base = 0.5 + rng.random((n, horizon)) * 0.1
    arrays = {"episode": episodes}
    for k, m in enumerate(MODELS):
        arrays[f"{m}/position"] = base + (gap * k if m != "flowmo" else 0.0)
        arrays[f"{m}/heading"] = base
    return arrays, base + benefit


def test_the_summary_gives_the_planted_margin_and_context_benefit_and_the_figure_rebuilds_byte_identically(
        tmp_path):
    from flowmo.claims.report import ood_rows, read_ood_summary
    from flowmo.evaluate import eval_windows
    from flowmo.figures import ood_strength
    from flowmo.figures.common import FigureError
    from flowmo.io import atomic_write_bytes, npz_bytes
    from flowmo.ood import ABLATED, label, summarize_ood

    cfg = profile("test")
    rng = np.random.default_rng(0)
    test = generate_dataset(cfg, "test", tmp_path / "test", log=lambda m: None)
    ds = load_dataset(test)
    windows = eval_windows(ds, cfg)
    H = cfg["windows"]["horizon"]
    inputs = {}
    arrays, zero = _planted_errors(None, len(windows), windows[:, 0], 0.1, 0.2, H, rng)
    for m in MODELS:
        inputs[m] = tmp_path / f"{m}.npz"
        atomic_write_bytes(inputs[m], npz_bytes({"episode": arrays["episode"], f"{m}/position": arrays[f"{m}/position"],
                                                 f"{m}/heading": arrays[f"{m}/heading"]}))
    abl = {"episode": arrays["episode"], **{f"{c}/{k}": (zero if c == "zero" else arrays["flowmo/position"])
                                            for c in ("inferred", *ABLATED) for k in ("position", "heading")}}
    atomic_write_bytes(tmp_path / "ablation.npz", npz_bytes(abl))
    for name in cfg["ood"]["splits"]:
        data = generate_dataset(cfg, OOD + name, tmp_path / name, log=lambda m: None)
        from flowmo.ood import ood_windows, window_flow

        w = ood_windows(load_dataset(data), cfg, name)
        arr, zero_o = _planted_errors(None, len(w), w[:, 0], 0.3, -0.05, H, rng)
        arr.update({f"{label('flowmo', c)}/{k}": zero_o if c == "zero" else arr["flowmo/position"]
                    for c in ABLATED for k in ("position", "heading")})
        arr.update(window_flow(load_dataset(data), w, H))
        arr["flow_family"] = load_dataset(data)["flow_family"][w[:, 0]].astype(np.int64)
        atomic_write_bytes(tmp_path / f"{name}.npz", npz_bytes(arr))
        inputs[f"data_{name}"], inputs[f"errors_{name}"] = data, tmp_path / f"{name}.npz"
    summarize_ood(cfg, test, tmp_path / "ablation.npz", tmp_path / "summary.csv", tmp_path / "bins.csv",
                  log=lambda m: None, **inputs)
    swapped = {**inputs, "data_stronger": inputs["data_sharper"], "data_sharper": inputs["data_stronger"]}
    with pytest.raises(DatasetError, match="split is 'ood/sharper', expected 'ood/stronger'"):
        summarize_ood(cfg, test, tmp_path / "ablation.npz", tmp_path / "x.csv", tmp_path / "y.csv",
                      log=lambda m: None, **swapped)
    rows = read_ood_summary(tmp_path / "summary.csv")
    got = {(r["split"], r["label"], r["statistic"]): float(r["mean"]) for r in rows}
    assert got[("test", "margin", "pos@60")] == pytest.approx(0.1)
    assert got[("test", "context_benefit", "pos@60")] == pytest.approx(0.2)
    for name in cfg["ood"]["splits"]:
        assert got[(name, "margin", "pos@60")] == pytest.approx(0.3)
        assert got[(name, "context_benefit", "pos@1")] == pytest.approx(-0.05)
        r = next(r for r in rows if r["split"] == name and r["label"] == "margin" and r["statistic"] == "pos@20")
        assert float(r["lo"]) == pytest.approx(0.3) == float(r["hi"]), "a constant planted gap has no spread"
    md = "\n".join(ood_rows(rows))
    assert "reported, not judged" in md and "0.300 [0.300, 0.300]" in md
    with open(tmp_path / "bins.csv", newline="") as f:
        bins = list(csv.DictReader(f))
    assert {r["split"] for r in bins} >= {"test"} and {r["model"] for r in bins} == set(MODELS)
    for k in "ab":
        ood_strength.build(tmp_path / "bins.csv", tmp_path / f"f{k}.pdf", tmp_path / f"f{k}.png")
    for ext in ("pdf", "png"):
        assert (tmp_path / f"fa.{ext}").read_bytes() == (tmp_path / f"fb.{ext}").read_bytes()
    (tmp_path / "nobins.csv").write_text(",".join(ood_strength.COLUMNS) + "\nstronger,flow_speed,0,0.1,flowmo,"
                                         "30,5,1,0.9,1.1\n")
    with pytest.raises(FigureError, match="no rows of the test split"):
        ood_strength.build(tmp_path / "nobins.csv", tmp_path / "x.pdf", tmp_path / "x.png")


def test_a_held_out_familys_row_compares_against_the_whole_test_split():
    from flowmo.claims.report import ood_rows

    def r(split, lab, stat, mean):
        return {"split": split, "label": lab, "statistic": stat, "mean": mean, "lo": mean, "hi": mean,
                "windows": "40", "episodes": "8"}

    rows = [r(s, lab, "pos@60", v) for s, off in (("test", 0.0), ("held_out", 1.0))
            for lab, v in (("flowmo", 1.0 + off), ("margin", 0.1 - off / 2), ("context_benefit", 0.2))]
    md = "\n".join(ood_rows(rows))
    assert "| held_out (in: test) |" in md and "1.000 [1.000, 1.000] -> 2.000 [2.000, 2.000]" in md
    assert "0.100 [0.100, 0.100] -> -0.400 [-0.400, -0.400]" in md, "a margin lost out of distribution shows"
    assert "test:held_out" not in md
