"""Recompute `gesture evaluate`'s measures the way the GENEA 2020 scripts do
(numpy diff / linalg.norm / histogram, scikit-learn CCA + scipy pearsonr),
from the positions it saved (--save-positions), and compare with its
metrics.parquet. Prints the worst relative difference per measure; exits 1
above the tolerance.
  usage: genea_metrics.py REPORT_DIR FPS SPEED_JOINT_INDICES TOLERANCE"""
import glob
import os
import sys

import numpy as np
import pyarrow.parquet as pq
from scipy import stats
from sklearn.cross_decomposition import CCA

out, fps = sys.argv[1], float(sys.argv[2])
wrists = [int(i) for i in sys.argv[3].split(",")]
tolerance = float(sys.argv[4])
ours = {(r["system"], r["sequence"], r["metric"]): r["value"]
        for r in pq.read_table(os.path.join(out, "metrics.parquet")).to_pylist()}


def load(system):
    return {os.path.basename(f)[:-4]: np.load(f)
            for f in sorted(glob.glob(os.path.join(out, "positions", system, "*.npy")))}


def mean_norm(x, n):
    # The scripts' compute_jerks / compute_acceleration, at our frame rate.
    d = np.diff(x.reshape(x.shape[0], -1), n=n, axis=0)
    return np.mean(np.linalg.norm(d.reshape(d.shape[0], -1, 3), axis=2), axis=0) * fps ** n


def cca(a, b):
    # cca.py's calculate_CCA_score: constant columns dropped, CCA fitted, Pearson r.
    a = a[:, np.std(a, axis=0) > 1e-8]
    b = b[:, np.std(b, axis=0) > 1e-8]
    model = CCA(n_components=1, max_iter=1500)
    model.fit(a, b)
    u, v = model.transform(a, b)
    return stats.pearsonr(np.asarray(u, dtype="float64").squeeze(), np.asarray(v, dtype="float64").squeeze())[0]


def speed_hist(seqs):
    bins = np.arange(0, 59 + 1, 1)
    total = np.zeros(len(bins) - 1)
    for x in seqs.values():
        v = np.linalg.norm(np.diff(x, n=1, axis=0), axis=2) * fps
        for j in wrists:
            total += np.histogram(v[:, j], bins=bins)[0]
    return total


def wrist_share(seqs):
    # The 2020 script's per-bin (LeftHand + RightHand) / all joints (but the first two).
    bins = np.arange(0, 59 + 1, 1)
    per_joint = None
    for x in seqs.values():
        v = np.linalg.norm(np.diff(x, n=1, axis=0), axis=2) * fps
        h = np.stack([np.histogram(v[:, j], bins=bins)[0] for j in range(v.shape[1])])
        per_joint = h if per_joint is None else per_joint + h
    total = per_joint[2:].sum(axis=0)
    if np.any(total == 0):
        return None
    return per_joint[wrists].sum(axis=0) / total


def hellinger(h1, h2):
    # hellinger_distance.py's formula; clamped at 0, where rounding can take
    # 1 - sum just below zero for identical histograms.
    return np.sqrt(max(0.0, 1.0 - np.sum(np.sqrt(h1 / np.sum(h1) * h2 / np.sum(h2)))))


natural = load("natural")
worst = {}


def check(key, theirs):
    mine = ours[key]
    # Relative, with an absolute floor of tolerance x 1e-4 for values near 0
    # (the Hellinger distance of near-identical histograms: a square root of rounding).
    rel = abs(mine - theirs) / max(abs(theirs), 1e-4)
    worst[key[2]] = max(worst.get(key[2], 0.0), rel)
    if rel > tolerance:
        print(f"MISMATCH {key}: ours {mine!r}, numpy {theirs!r} (relative {rel:.2e})")


for system in sorted(os.listdir(os.path.join(out, "positions"))):
    seqs = load(system)
    for stem, x in seqs.items():
        check((system, stem, "aj"), float(np.mean(mean_norm(x, 3))))
        check((system, stem, "aa"), float(np.mean(mean_norm(x, 2))))
        n = natural[stem]
        t = min(len(n), len(x))
        check((system, stem, "cca"), float(cca(n[:t].reshape(t, -1), x[:t].reshape(t, -1))))
    if system == "natural":
        # Identical histograms: ours is exactly 0; numpy's formula gives the
        # square root of a rounding error (about 1e-8).
        for k in ("hellinger_speed", "hellinger_speed_genea2020"):
            if (system, None, k) in ours and ours[(system, None, k)] != 0.0:
                print(f"MISMATCH natural {k}: {ours[(system, None, k)]}, not 0")
                worst[k] = float("inf")
        continue
    if (system, None, "hellinger_speed") in ours:
        check((system, None, "hellinger_speed"), float(hellinger(speed_hist(natural), speed_hist(seqs))))
    compat = (system, None, "hellinger_speed_genea2020")
    a, b = wrist_share(natural), wrist_share(seqs)
    if a is None or b is None:
        if compat in ours:
            print(f"MISMATCH {compat}: ours {ours[compat]}, but a bin is empty (undefined)")
            worst["hellinger_speed_genea2020"] = float("inf")
    elif compat in ours:
        check(compat, float(hellinger(a, b)))
print("worst relative difference: " + ", ".join(f"{k} {v:.2e}" for k, v in sorted(worst.items())))
sys.exit(1 if any(v > tolerance for v in worst.values()) else 0)
