"""Seam-detection metrics, exactly as defined in ``../shared/docs/metrics.md``.

Edges considered: all canonical edges of the mesh (the truth never marks boundary edges as seams, so a model that
predicts a seam there is counted as a false positive). ``valid`` optionally restricts the count to a subset.

Every rate is a fraction in ``[0, 1]``. A rate whose denominator is zero (e.g. TPR on a mesh with no true seams,
precision when nothing was predicted) is defined as 0.0, so that JSON reports never carry NaN; sums over a set
(:func:`summed`) avoid the question for any realistic test set.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

COUNT_KEYS = ("tp", "fp", "tn", "fn")


def confusion(truth: np.ndarray, predicted: np.ndarray, valid: np.ndarray | None = None) -> dict:
    """Counts ``{tp, fp, tn, fn}`` (ints) of ``predicted`` against ``truth``, both ``(E,)`` bool.

    ``valid`` ``(E,)`` bool: count only these edges (default: all).
    """
    truth = np.asarray(truth, dtype=bool)
    predicted = np.asarray(predicted, dtype=bool)
    if truth.shape != predicted.shape or truth.ndim != 1:
        raise ValueError(f"truth and predicted must be (E,) arrays of one length, got {truth.shape} and "
                         f"{predicted.shape}")
    if valid is not None:
        valid = np.asarray(valid, dtype=bool)
        if valid.shape != truth.shape:
            raise ValueError(f"valid must have shape {truth.shape}, got {valid.shape}")
        truth, predicted = truth[valid], predicted[valid]
    tp = int(np.count_nonzero(truth & predicted))
    fp = int(np.count_nonzero(~truth & predicted))
    fn = int(np.count_nonzero(truth & ~predicted))
    tn = int(truth.size - tp - fp - fn)
    return {"tp": tp, "fp": fp, "tn": tn, "fn": fn}


def _ratio(num: float, den: float) -> float:
    return float(num) / float(den) if den else 0.0


def rates(counts: dict) -> dict:
    """``{tpr, fpr, accuracy, precision, f1}`` fractions from confusion counts (0/0 defined as 0.0)."""
    tp, fp, tn, fn = (int(counts[k]) for k in COUNT_KEYS)
    precision = _ratio(tp, tp + fp)
    tpr = _ratio(tp, tp + fn)
    return {
        "tpr": tpr,
        "fpr": _ratio(fp, fp + tn),
        "accuracy": _ratio(tp + tn, tp + fp + tn + fn),
        "precision": precision,
        "f1": _ratio(2 * tp, 2 * tp + fp + fn),
    }


def summed(list_of_counts) -> dict:
    """Micro aggregate: the counts summed over meshes."""
    out = {k: 0 for k in COUNT_KEYS}
    for c in list_of_counts:
        for k in COUNT_KEYS:
            out[k] += int(c[k])
    return out


def edge_midpoints(mesh) -> np.ndarray:
    """``(E, 3)`` midpoints of the canonical edges."""
    e = mesh.edges
    return 0.5 * (mesh.vertices[e[:, 0]] + mesh.vertices[e[:, 1]])


def tolerant_f1(pred_mesh, pred_seams: np.ndarray, true_mesh, true_seams: np.ndarray, k: float = 2.0) -> dict:
    """Tolerant precision / recall / F1 between seams on possibly different tessellations.

    A predicted seam edge is correct when its midpoint lies within ``k`` mean edge lengths of some true seam
    edge's midpoint; a true seam edge is recovered when a predicted seam midpoint lies that close. The length
    unit is the mean edge length of ``true_mesh`` (the reference), so both directions use one radius.
    Returns ``{precision, recall, f1, k}``; 0/0 is 0.0 as for :func:`rates`.
    """
    pred_seams = np.asarray(pred_seams, dtype=bool)
    true_seams = np.asarray(true_seams, dtype=bool)
    if pred_seams.shape != (pred_mesh.n_edges,) or true_seams.shape != (true_mesh.n_edges,):
        raise ValueError("pred_seams / true_seams must have one entry per canonical edge of their mesh")
    radius = k * true_mesh.mean_edge_length
    p = edge_midpoints(pred_mesh)[pred_seams]
    t = edge_midpoints(true_mesh)[true_seams]
    if len(p) and len(t):
        d_pt, _ = cKDTree(t).query(p, k=1)
        d_tp, _ = cKDTree(p).query(t, k=1)
        precision = float(np.mean(d_pt <= radius))
        recall = float(np.mean(d_tp <= radius))
    else:
        precision = recall = 0.0
    f1 = 2 * precision * recall / (precision + recall) if precision + recall else 0.0
    return {"precision": precision, "recall": recall, "f1": f1, "k": float(k)}


def roc_points(truth: np.ndarray, probabilities: np.ndarray):
    """Cumulative ``(tp, fp, thresholds)`` for every distinct probability taken as the threshold (an edge is a
    seam when its probability is >= it), highest threshold first."""
    truth = np.asarray(truth, dtype=bool)
    prob = np.asarray(probabilities, dtype=np.float64)
    order = np.argsort(-prob, kind="stable")
    p_sorted, t_sorted = prob[order], truth[order]
    tp = np.cumsum(t_sorted)
    fp = np.cumsum(~t_sorted)
    # Only cut between distinct probability values.
    last = np.r_[p_sorted[1:] != p_sorted[:-1], True]
    return tp[last], fp[last], p_sorted[last]


def best_tpr_at_fpr(truth: np.ndarray, probabilities: np.ndarray, max_fpr: float,
                    valid: np.ndarray | None = None) -> dict:
    """The ROC operating point with the highest TPR whose FPR is at most ``max_fpr``.

    Returns ``{threshold, tpr, fpr}``: an edge is a seam when its probability is ``>= threshold``. Used by the
    benchmarks to report whether *some* threshold meets a (TPR, FPR) target, beside the fixed-0.5 figures.
    """
    truth = np.asarray(truth, dtype=bool)
    prob = np.asarray(probabilities, dtype=np.float64)
    if valid is not None:
        truth, prob = truth[valid], prob[valid]
    n_pos, n_neg = int(truth.sum()), int((~truth).sum())
    tp, fp, thr = roc_points(truth, prob)
    ok = fp <= max_fpr * n_neg
    if not ok.any():
        return {"threshold": 1.0, "tpr": 0.0, "fpr": 0.0}
    i = int(np.flatnonzero(ok)[-1])
    return {"threshold": float(thr[i]), "tpr": _ratio(tp[i], n_pos), "fpr": _ratio(fp[i], n_neg)}
