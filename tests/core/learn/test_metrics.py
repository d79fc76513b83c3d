import numpy as np
import pytest

from core.learn.metrics import best_tpr_at_fpr, confusion, rates, summed, tolerant_f1
from tests.core.learning_meshes import uv_cube


def test_confusion_and_rates_exact():
    truth = np.array([1, 1, 1, 0, 0, 0, 0, 0, 0, 0], bool)
    pred = np.array([1, 1, 0, 1, 0, 0, 0, 0, 0, 0], bool)
    c = confusion(truth, pred)
    assert c == {"tp": 2, "fp": 1, "tn": 6, "fn": 1}
    r = rates(c)
    assert r["tpr"] == pytest.approx(2 / 3) and r["fpr"] == pytest.approx(1 / 7)
    assert r["accuracy"] == pytest.approx(0.8) and r["precision"] == pytest.approx(2 / 3)
    assert r["f1"] == pytest.approx(2 / 3)


def test_valid_mask_restricts_the_count():
    truth = np.array([1, 0, 1, 0], bool)
    pred = np.array([1, 1, 0, 0], bool)
    assert confusion(truth, pred, valid=np.array([1, 1, 0, 0], bool)) == {"tp": 1, "fp": 1, "tn": 0, "fn": 0}


def test_zero_denominators_are_zero():
    r = rates({"tp": 0, "fp": 0, "tn": 0, "fn": 0})
    assert r == {"tpr": 0.0, "fpr": 0.0, "accuracy": 0.0, "precision": 0.0, "f1": 0.0}
    assert rates({"tp": 0, "fp": 0, "tn": 5, "fn": 0})["accuracy"] == 1.0


def test_summed_is_micro():
    a = {"tp": 1, "fp": 0, "tn": 10, "fn": 1}
    b = {"tp": 3, "fp": 2, "tn": 5, "fn": 0}
    s = summed([a, b])
    assert s == {"tp": 4, "fp": 2, "tn": 15, "fn": 1}
    assert rates(s)["tpr"] == pytest.approx(4 / 5)  # not the mean of 1/2 and 1


def test_shape_mismatch_is_an_error():
    with pytest.raises(ValueError, match="one length"):
        confusion(np.zeros(3, bool), np.zeros(4, bool))


def brute_tolerant(pm, ps, tm, ts, k):
    mid = lambda m: 0.5 * (m.vertices[m.edges[:, 0]] + m.vertices[m.edges[:, 1]])  # noqa: E731
    p, t = mid(pm)[ps], mid(tm)[ts]
    d = np.linalg.norm(p[:, None] - t[None], axis=2)
    r = k * tm.mean_edge_length
    return (d.min(axis=1) <= r).mean(), (d.min(axis=0) <= r).mean()


def test_tolerant_f1_matches_brute_force_and_forgives_near_misses():
    m = uv_cube(4)
    truth = m.uv_seams
    assert tolerant_f1(m, truth, m, truth) == {"precision": 1.0, "recall": 1.0, "f1": 1.0, "k": 2.0}
    rng = np.random.default_rng(0)
    pred = truth.copy()
    pred[rng.choice(np.flatnonzero(truth), 20, replace=False)] = False
    pred[rng.choice(np.flatnonzero(~truth), 15, replace=False)] = True
    for k in (0.01, 1.0, 2.0):
        got = tolerant_f1(m, pred, m, truth, k=k)
        p, r = brute_tolerant(m, pred, m, truth, k)
        assert got["precision"] == pytest.approx(p) and got["recall"] == pytest.approx(r)
        assert got["f1"] == pytest.approx(2 * p * r / (p + r))
    exact = tolerant_f1(m, pred, m, truth, k=0.01)
    assert exact["precision"] == pytest.approx(28 / 43) and exact["recall"] == pytest.approx(28 / 48)
    assert tolerant_f1(m, pred, m, truth, k=2.0)["f1"] > exact["f1"]
    none = tolerant_f1(m, np.zeros(m.n_edges, bool), m, truth)
    assert none == {"precision": 0.0, "recall": 0.0, "f1": 0.0, "k": 2.0}


def test_tolerant_f1_across_tessellations_is_symmetric_in_radius():
    coarse, fine = uv_cube(2), uv_cube(4)
    r = tolerant_f1(fine, fine.uv_seams, coarse, coarse.uv_seams, k=1.0)
    assert r["precision"] == 1.0 and r["recall"] == 1.0


def test_best_tpr_at_fpr_picks_the_right_threshold():
    truth = np.array([1, 1, 0, 0, 0, 0], bool)
    prob = np.array([0.9, 0.4, 0.8, 0.3, 0.2, 0.1])
    assert best_tpr_at_fpr(truth, prob, 0.0) == {"threshold": 0.9, "tpr": 0.5, "fpr": 0.0}
    r = best_tpr_at_fpr(truth, prob, 0.25)
    assert r == {"threshold": 0.4, "tpr": 1.0, "fpr": 0.25}
