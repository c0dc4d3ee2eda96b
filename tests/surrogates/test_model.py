import json

import numpy as np
import pandas as pd
import pytest

from lvstab.errors import InputError, StorageError
from surrogates.model import OnsetSurrogate, _model_digest
from surrogates.training import Settings, train
from uq.distributions import Normal, Uniform
from uq.space import InputSpace

SPACE = InputSpace(("stiffness_scale", "normal_force_scale", "chamber_pressure"),
                   (Normal(dist="normal", mean=1.0, std=0.05),
                    Uniform(dist="uniform", low=0.8, high=1.2),
                    Normal(dist="normal", mean=7.0e6, std=2.45e5)))

# Its module-scoped fixtures are built once: every test of the module on one xdist worker.
pytestmark = pytest.mark.xdist_group("surrogate-model")


def synthetic(n: int, seed: int, *, censor_at: float | None = None) -> pd.DataFrame:
    """A smooth, not quadratic, onset function of the three parameters."""
    rng = np.random.default_rng(seed)
    s = rng.normal(1, 0.05, n)
    f = rng.uniform(0.8, 1.2, n)
    p = rng.normal(7e6, 2.45e5, n)
    onset = 1.05 + 1.2 * (s - 1) - 0.3 * (f - 1) + 0.02 * np.sin(8 * (s - 1)) \
        - 0.1 * np.tanh((p - 7e6) / 3e5) + 0.5 * (s - 1) * (f - 1)
    censored = np.zeros(n, dtype=bool)
    if censor_at is not None:
        censored = onset > censor_at
        onset = np.where(censored, censor_at, onset)
    return pd.DataFrame({"sample": np.arange(n), "stiffness_scale": s, "normal_force_scale": f,
                         "chamber_pressure": p, "onset_mach": onset, "censored": censored,
                         "status": "ok"})


FAST = Settings(widths=(32,))  # one width: speed


@pytest.fixture(scope="module")
def trained():
    return train(synthetic(400, 1), SPACE, FAST)


def test_ensemble_is_accurate_and_beats_the_quadratic(trained):
    model, report = trained
    test = synthetic(500, 2)
    pred = model.predict(test).mean
    rmse = float(np.sqrt(np.mean((pred - test["onset_mach"]) ** 2)))
    spread = float(test["onset_mach"].std())
    # the targets (R^2 >= 0.999, no worse than the quadratic surface), here on a
    # smooth synthetic function: rmse < 0.02 spread is R^2 > 0.9996
    assert rmse < 0.02 * spread
    assert report.test.rmse <= report.rmse_quadratic
    assert report.test.r2 > 0.999


def test_interval_is_calibrated_with_a_real_upper_bound():
    """95 % intervals, calibrated on a validation split of 600 runs, on 2000 fresh ones.

    The coverage varies with the calibration quantile (the 95 % point of 600 ratios:
    standard error sqrt(0.95 * 0.05 / 600) = 0.0089 in coverage) and the test's own
    binomial spread (sqrt(0.95 * 0.05 / 2000) = 0.0049): 0.0102 together. 3.5 of that
    gives 0.914..0.986; an interval too wide (a 99.5 % quantile, or 10 times the spread)
    covers more than 0.99 and fails, one too narrow covers less than 0.91.
    """
    model, report = train(synthetic(4000, 6), SPACE,
                          Settings(epochs=400, patience=100, baselines=False, widths=(32,),
                                   polish=600))  # fewer steps than the product's: speed
    assert report.splits["validation"] == 600
    test = synthetic(2000, 7)
    pred = model.predict(test)
    covered = np.abs(pred.mean - test["onset_mach"]) <= 1.96 * pred.std
    band = 3.5 * np.hypot(np.sqrt(0.95 * 0.05 / 600), np.sqrt(0.95 * 0.05 / 2000))
    assert abs(covered.mean() - 0.95) <= band


def test_censored_runs_are_not_ordinary_values():
    cut = 1.10
    model, _ = train(synthetic(400, 4, censor_at=cut), SPACE, FAST)
    truth = synthetic(2000, 5)
    pred = model.predict(truth)
    high = truth["onset_mach"] > cut + 0.03
    # beyond the censoring Mach the model knows the onset is higher, and says it is censored;
    # the thresholds are design targets of the censored loss (one-sided squared error and
    # the censoring head), with margins of several of the model's test errors (~0.002)
    pred = pred.frame(truth.index)
    assert (pred.loc[high, "onset_mean"] > cut - 0.01).mean() > 0.95
    assert pred.loc[high, "p_censored"].mean() > 0.8
    assert pred.loc[truth["onset_mach"] < cut - 0.05, "p_censored"].mean() < 0.1


def test_out_of_domain_flag(trained):
    model, _ = trained
    frame = pd.DataFrame({"stiffness_scale": [1.0, 1.5], "normal_force_scale": [1.0, 1.0],
                          "chamber_pressure": [7e6, 7e6]})
    assert model.predict(frame).out_of_domain.tolist() == [False, True]


def test_save_load_roundtrip_and_refusals(trained, tmp_path):
    model, _ = trained
    path = model.save(tmp_path / "m")
    again = OnsetSurrogate.load(path)
    frame = synthetic(50, 6)
    pd.testing.assert_frame_equal(model.predict(frame).frame(), again.predict(frame).frame())
    meta = json.loads((path / "metadata.json").read_text())
    assert meta["domain"]["names"] == list(SPACE.names) and "metrics" in meta
    with pytest.raises(StorageError, match="not a surrogate model directory"):
        OnsetSurrogate.load(tmp_path / "nothing")
    (tmp_path / "foreign").mkdir()
    (tmp_path / "foreign" / "metadata.json").write_text('{"kind": "other"}')
    with pytest.raises(StorageError, match="not an lvstab onset surrogate"):
        OnsetSurrogate.load(tmp_path / "foreign")
    weights = path / "weights.npz"
    weights.write_bytes(weights.read_bytes()[:-10])
    with pytest.raises(StorageError, match="does not match its metadata"):
        OnsetSurrogate.load(path)


class Payload:
    """Unpickling this would run code."""

    def __reduce__(self):
        return (exec, ("import pathlib; pathlib.Path('PWNED').write_text('x')",))


def test_loading_never_runs_pickled_code(trained, tmp_path, monkeypatch):
    """An archive holding a pickled object (NumPy stores it when allow_pickle is on),
    with a matching hash: the loader refuses it without unpickling."""
    import hashlib

    model, _ = trained
    path = model.save(tmp_path / "m")
    np.savez(path / "weights.npz", w1=np.array([Payload()], dtype=object))
    meta = json.loads((path / "metadata.json").read_text())
    meta["weights_sha256"] = hashlib.sha256((path / "weights.npz").read_bytes()).hexdigest()
    meta["model_sha256"] = _model_digest(meta)  # the hashes say who wrote it, not what it is
    (path / "metadata.json").write_text(json.dumps(meta))
    monkeypatch.chdir(tmp_path)
    with pytest.raises(StorageError, match="not a plain array archive"):
        OnsetSurrogate.load(path)
    assert not (tmp_path / "PWNED").exists()


def test_metadata_that_changes_the_answer_is_refused(trained, tmp_path):
    """Issue 16: the metadata's numbers are covered by the model's hash (an edited
    calibration or scale is refused), and metadata made consistent again by someone
    who recomputes the hash is still checked against the weights before any use."""
    model, _ = trained
    path = model.save(tmp_path / "m")
    meta = json.loads((path / "metadata.json").read_text())
    (path / "metadata.json").write_text(json.dumps({**meta, "y_scale": -meta["y_scale"]}))
    with pytest.raises(StorageError, match="does not match its hash"):
        OnsetSurrogate.load(path)
    for change, message in (({"hidden": 12000}, "hidden: expected an integer in 1..1024"),
                            ({"hidden": meta["hidden"] + 4}, "w1 has shape"),
                            ({"calibration": "x"}, "calibration: expected a finite number"),
                            ({"domain": [1, 2]}, "domain: expected names")):
        edited = {**meta, **change}
        edited["model_sha256"] = _model_digest(edited)
        (path / "metadata.json").write_text(json.dumps(edited))
        with pytest.raises(StorageError, match=message):
            OnsetSurrogate.load(path)
    (path / "metadata.json").write_text(json.dumps([1, 2, 3]))
    with pytest.raises(StorageError, match="not an lvstab onset surrogate"):
        OnsetSurrogate.load(path)
    (path / "metadata.json").write_text(json.dumps(meta))
    (path / "weights.npz").write_bytes(b"")
    with pytest.raises(StorageError, match="does not match its metadata"):
        OnsetSurrogate.load(path)


def test_a_model_of_the_earlier_format_asks_to_be_retrained(trained, tmp_path):
    model, _ = trained
    path = model.save(tmp_path / "m")
    meta = json.loads((path / "metadata.json").read_text())
    (path / "metadata.json").write_text(json.dumps({**meta, "format": 1}))
    with pytest.raises(StorageError, match="retrain it: lvstab surrogate train DIR"):
        OnsetSurrogate.load(path)


@pytest.mark.slow  # two more trainings; determinism: test_surrogate_jobs trains twice by default
def test_training_is_deterministic():
    """Adam, the L-BFGS polish and the choice of width: the same model twice."""
    settings = {"epochs": 300, "patience": 300, "polish": 500}
    a, _ = train(synthetic(120, 7), SPACE, Settings(**settings))
    b, _ = train(synthetic(120, 7), SPACE, Settings(**settings))
    frame = synthetic(20, 8)
    pd.testing.assert_frame_equal(a.predict(frame).frame(), b.predict(frame).frame())


def test_training_is_the_same_bit_for_bit_on_one_thread_or_two():
    """A user's core count does not change the model: trained with PyTorch set to one
    thread and to two, the weights are equal bit for bit, and the caller's thread
    count is given back (training runs on one thread of its own, issue 39)."""
    import torch

    settings = {"epochs": 120, "patience": 120, "polish": 100, "baselines": False,
                "widths": (8, 32)}
    before = torch.get_num_threads()
    models = []
    try:
        for threads in (1, 2):
            torch.set_num_threads(threads)
            model, _ = train(synthetic(400, 11), SPACE, Settings(**settings))
            assert torch.get_num_threads() == threads
            models.append(model)
    finally:
        torch.set_num_threads(before)
    one, two = models
    assert one.weights.keys() == two.weights.keys()
    for name in one.weights:
        assert np.array_equal(one.weights[name], two.weights[name]), name
    assert one.calibration == two.calibration


def test_the_width_with_the_lowest_validation_loss_is_kept():
    """The widths are trained in the same steps, each as it would be alone (Adam is per
    parameter and each member's gradient its own); the model keeps the width whose
    members' mean validation loss is lowest, and its settings say which."""
    from surrogates.training import fit_ensemble

    rng = np.random.default_rng(3)
    z = rng.standard_normal((160, 3))
    y = np.sin(2 * z[:, 0]) + z[:, 1] * z[:, 2]
    c = np.zeros(y.size, dtype=bool)
    split = (z[:120], y[:120], c[:120], z[120:], y[120:], c[120:])
    # no early stop and no polish: the joint run is the runs alone, step for step
    settings = {"epochs": 150, "patience": 150, "polish": 0}
    both = Settings(widths=(4, 32), **settings)
    weights, losses = fit_ensemble(*split, both)
    alone = {w: fit_ensemble(*split, Settings(widths=(w,), **settings))[1][w] for w in (4, 32)}
    assert losses == pytest.approx(alone, rel=1e-5)  # float32 sums in another grouping
    assert losses[4] != pytest.approx(losses[32], rel=1e-2)  # a choice to make
    assert both.hidden == min(losses, key=losses.get)
    assert weights["w1"].shape[2] == both.hidden


def test_untrained_widths_are_ranked_by_their_own_validation_loss():
    """With a zero learning rate no width moves from its start (the least-squares
    quadratic trend and its own initial network), so the validation losses can be
    computed by hand from ``Ensemble``'s forward pass: squared error plus 1e-3 of the
    censoring head's cross-entropy ``log(1 + exp(logit))`` for observed runs. The
    width kept is the one whose members' mean is lowest (here the narrower one, by
    about 10 %: far beyond float32 round-off)."""
    import torch

    from surrogates.baselines import quadratic_design
    from surrogates.ensemble import Ensemble
    from surrogates.training import fit_ensemble

    rng = np.random.default_rng(3)
    z = rng.standard_normal((60, 3))
    y = 1 + z[:, 0] - 0.5 * z[:, 1] * z[:, 2]
    c = np.zeros(60, dtype=bool)
    settings = Settings(widths=(4, 32), epochs=1, learning_rate=0.0, polish=0, seed=5)
    weights, losses = fit_ensemble(z[:30], y[:30], c[:30], z[30:], y[30:], c[30:], settings)
    coef, *_ = np.linalg.lstsq(quadratic_design(z[:30]), y[:30], rcond=None)
    hand = {}
    for w in (4, 32):
        net = Ensemble(3, 5, w, seed=5, dtype=torch.float32)
        with torch.no_grad():
            net.wq.copy_(torch.as_tensor(coef, dtype=torch.float32)[None, :, None]
                         .expand_as(net.wq))
            out = net(torch.as_tensor(z[30:], dtype=torch.float32)).double().numpy()
        err = ((out[..., 0] - y[30:]) ** 2).mean(axis=1)
        bce = np.log1p(np.exp(out[..., 1])).mean(axis=1)
        hand[w] = float((err + 1e-3 * bce).mean())
    assert losses == pytest.approx(hand, rel=1e-4)  # float32 sums
    assert hand[4] < 0.95 * hand[32]
    assert settings.hidden == 4 and weights["w1"].shape[2] == 4


def test_each_member_keeps_its_own_best_state():
    """Early stopping per member: a member whose validation loss falls takes its current
    state; the others keep theirs, whatever the rest of the ensemble did."""
    import torch

    from surrogates.ensemble import Ensemble
    from surrogates.training import _Group

    net = Ensemble(2, members=2, hidden=3, seed=0)
    group = _Group([net])
    start = net.w1.detach().clone()
    assert group.keep_better(torch.tensor([[1.0, 2.0]]))
    with torch.no_grad():
        net.w1.add_(1.0)
    assert group.keep_better(torch.tensor([[0.5, 3.0]]))  # member 0 better, 1 worse
    torch.testing.assert_close(group.state[0]["w1"][0], start[0] + 1.0)
    torch.testing.assert_close(group.state[0]["w1"][1], start[1])
    assert group.best.tolist() == [[0.5, 2.0]]
    assert not group.keep_better(torch.tensor([[0.6, float("nan")]]))  # NaN never best


def test_the_censoring_probability_is_the_members_mean_probability(trained):
    """``p_censored`` averages the members' probabilities (the ensemble as a mixture),
    not the sigmoid of their mean logit: with the censoring head of each member set
    to a constant logit, ``mean(expit(logits))`` is known by hand (0.5505 for logits 4
    and -2; the sigmoid of their mean, 0.7311, is not it)."""
    from dataclasses import replace

    from scipy.special import expit

    model, _ = trained
    members = model.weights["w3"].shape[0]
    logits = np.linspace(4.0, -2.0, members)
    w3, b3 = np.array(model.weights["w3"]), np.array(model.weights["b3"])
    w3[..., 1] = 0.0
    b3[:, 0, 1] = logits
    constant = replace(model, weights={**model.weights, "w3": w3, "b3": b3})
    p = constant.predict(synthetic(7, 8)).p_censored
    np.testing.assert_allclose(p, expit(logits).mean(), rtol=1e-6)  # float32 inference
    assert abs(expit(logits).mean() - expit(logits.mean())) > 0.1


def test_any_recorded_output_can_be_the_target():
    """``target``: a margin column, never censored (the onset's censoring flags do not
    apply to it; a censored onset run still has a margin), its runs without a value
    left out; the model learns it (RMSE under 1 % of its spread) and names its outputs
    after it. A missing column is refused with the numeric ones it could be."""
    frame = synthetic(400, 11, censor_at=1.06)
    s, f = frame["stiffness_scale"].to_numpy(), frame["normal_force_scale"].to_numpy()
    frame["rigid_phase_margin_deg"] = 35 + 40 * (s - 1) - 12 * (f - 1) ** 2
    frame.loc[:9, "rigid_phase_margin_deg"] = np.nan  # no crossover: not a value
    model, report = train(frame, SPACE, FAST, target="rigid_phase_margin_deg")
    assert report.splits["train"] + report.splits["validation"] + report.splits["test"] == 390
    spread = float(np.nanstd(frame["rigid_phase_margin_deg"]))
    assert report.test.rmse < 0.01 * spread
    pred = model.predict(frame.iloc[20:30])
    assert {"rigid_phase_margin_deg_mean", "rigid_phase_margin_deg_std"} <= set(pred.columns())
    with pytest.raises(InputError, match=r"--target: no column 'bending_9'.*onset_mach"):
        train(frame, SPACE, FAST, target="bending_9")


def test_a_campaign_with_almost_no_onset_in_range_is_refused_on_one_line():
    """Every run censored (a controlled vehicle whose closed loop holds to the sweep's
    end): nothing to learn of the onset, said so, instead of an overflow in training."""
    frame = synthetic(100, 3, censor_at=0.5)
    with pytest.raises(InputError, match=r"only 0 of 100 runs have an onset in range"):
        train(frame, SPACE, FAST)


def test_the_censoring_probability_across_the_edge_is_the_closed_form(trained):
    """A model whose censoring logit is a known function of one input: member ``m``
    reads ``z_0`` (the standardised first input) through one hidden unit of each layer,
    ``logit_m = k_m tanh(c_m tanh(a_m z_0)) + beta_m``, so ``p_censored =
    mean_m expit(logit_m)`` in closed form. On 5000 rows across the censoring edge
    (``z_0`` from -3 to 3: ``p`` from near 0 through 0.5 to near 1; more rows than an
    inference chunk) the model's ``p_censored`` is that, to 2e-6 (float32 inference:
    the logits to 1e-6 relative, the sigmoid's slope at most 1/4)."""
    from dataclasses import replace

    from scipy.special import expit

    model, _ = trained
    w = {k: np.zeros_like(np.asarray(v, dtype=float)) for k, v in model.weights.items()}
    members = w["w1"].shape[0]
    a, c = np.linspace(0.6, 1.4, members), np.linspace(1.5, 0.8, members)
    k, beta = np.linspace(3.0, 5.0, members), np.linspace(-0.4, 0.3, members)
    w["w1"][:, 0, 0], w["w2"][:, 0, 0] = a, c
    w["w3"][:, 0, 1], w["b3"][:, 0, 1] = k, beta
    known = replace(model, weights=w)
    d = model.domain
    z0 = np.linspace(-3.0, 3.0, 5000)
    x = np.tile(np.asarray(d.mean, dtype=float), (z0.size, 1))
    x[:, 0] = d.mean[0] + d.scale[0] * z0
    p = known.predict(x).p_censored
    logits = k[:, None] * np.tanh(c[:, None] * np.tanh(a[:, None] * z0[None])) + beta[:, None]
    want = expit(logits).mean(0)
    assert want.min() < 0.05 and want.max() > 0.95  # the rows cross the edge
    np.testing.assert_allclose(p, want, atol=2e-6)
