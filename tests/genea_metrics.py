"""Recompute `gesture evaluate`'s measures the way the GENEA 2020 scripts do
(numpy diff / linalg.norm / histogram, scikit-learn CCA + scipy pearsonr),
from positions computed here, independently of ours: each BVH parsed by the
`bvh` package, forward kinematics with rotation matrices, hip-centred, and
resampled to FPS by linear interpolation; then compared with its
metrics.parquet (and the positions with those it saved, --save-positions).
Prints the worst relative difference per measure; exits 1 above the tolerance.
  usage: genea_metrics.py REPORT_DIR FPS SPEED_JOINT_INDICES TOLERANCE SYSTEM=BVH_DIR..."""
import glob
import os
import sys

import numpy as np
import pyarrow.parquet as pq
from bvh import Bvh
from scipy import stats
from sklearn.cross_decomposition import CCA

out, fps = sys.argv[1], float(sys.argv[2])
wrists = [int(i) for i in sys.argv[3].split(",")]
tolerance = float(sys.argv[4])
folders = dict(a.split("=", 1) for a in sys.argv[5:])
ours = {(r["system"], r["sequence"], r["metric"]): r["value"]
        for r in pq.read_table(os.path.join(out, "metrics.parquet")).to_pylist()}

# The GENEA 2020 evaluation's joints, in its order.
JOINTS = ["Hips", "Spine", "Spine1", "Spine2", "Spine3", "Neck", "Neck1", "Head",
          "RightArm", "RightForeArm", "RightHand", "LeftArm", "LeftForeArm", "LeftHand"]
AXES = {"X": 0, "Y": 1, "Z": 2}


def axis_matrices(axis, degrees):
    """Rotation matrices (frames x 3 x 3) about one axis."""
    c, s = np.cos(np.radians(degrees)), np.sin(np.radians(degrees))
    m = np.zeros((len(degrees), 3, 3))
    # The two other axes in cyclic order (Y, Z for X; Z, X for Y; X, Y for Z):
    # a right-handed rotation takes i towards j.
    i, j = (axis + 1) % 3, (axis + 2) % 3
    m[:, axis, axis] = 1.0
    m[:, i, i], m[:, j, j] = c, c
    m[:, i, j], m[:, j, i] = -s, s
    return m


def bvh_positions(path):
    """Hip-centred positions (frames x joints x 3, cm) of JOINTS at fps."""
    m = Bvh(open(path).read())
    names = m.get_joints_names()
    # Channel values as the file's 32-bit floats.
    values = np.array(m.frames, dtype=np.float32).astype(np.float64)
    n = len(values)
    rot, pos, first = {}, {}, 0
    for name in names:
        channels = m.joint_channels(name)
        parent = m.joint_parent(name)
        local_r = np.tile(np.eye(3), (n, 1, 1))
        local_t = np.tile(np.array(m.joint_offset(name), dtype=np.float64), (n, 1))
        for k, ch in enumerate(channels):
            v = values[:, first + k]
            if ch.endswith("rotation"):
                local_r = local_r @ axis_matrices(AXES[ch[0]], v)
            else:
                local_t[:, AXES[ch[0]]] += v
        first += len(channels)
        if parent is None:
            rot[name], pos[name] = local_r, local_t
        else:
            p = parent.value[1]
            rot[name] = rot[p] @ local_r
            pos[name] = pos[p] + np.einsum("fij,fj->fi", rot[p], local_t)
    root = pos[names[0]]
    x = np.stack([pos[j] - root for j in JOINTS], axis=1)
    frame_time = m.frame_time
    frames = int(np.floor((n - 1) * frame_time * fps + 1e-6)) + 1
    out_x = np.empty((frames, len(JOINTS), 3))
    for k in range(frames):
        t = k / fps / frame_time
        i = int(np.floor(t + 1e-9))
        u = max(t - i, 0.0)
        a = x[min(i, n - 1)]
        out_x[k] = a if u < 1e-9 or i + 1 >= n else a + u * (x[i + 1] - a)
    return out_x


loaded = {}


def load(system):
    """Each BVH of SYSTEM's folder, by stem, as positions (computed once)."""
    if system not in loaded:
        loaded[system] = {os.path.basename(f)[:-4]: bvh_positions(f)
                          for f in sorted(glob.glob(os.path.join(folders[system], "*.bvh")))}
    return loaded[system]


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
# Our saved positions against these, in cm (absolute).
for system in folders:
    for stem, x in load(system).items():
        saved = np.load(os.path.join(out, "positions", system, stem + ".npy"))
        if saved.shape != x.shape:
            print(f"MISMATCH positions {system}/{stem}: shape {saved.shape}, here {x.shape}")
            worst["positions"] = float("inf")
            continue
        worst["positions"] = max(worst.get("positions", 0.0), float(np.max(np.abs(saved - x))))
if worst.get("positions", 0.0) > 1e-6:
    print(f"MISMATCH positions: {worst['positions']:.2e} cm apart")


def check(key, theirs):
    mine = ours[key]
    # Relative, with an absolute floor of tolerance x 1e-4 for values near 0
    # (the Hellinger distance of near-identical histograms: a square root of rounding).
    rel = abs(mine - theirs) / max(abs(theirs), 1e-4)
    worst[key[2]] = max(worst.get(key[2], 0.0), rel)
    if rel > tolerance:
        print(f"MISMATCH {key}: ours {mine!r}, numpy {theirs!r} (relative {rel:.2e})")


for system in sorted(folders):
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
print("worst relative difference (positions: cm): "
      + ", ".join(f"{k} {v:.2e}" for k, v in sorted(worst.items())))
bad = {k: v for k, v in worst.items() if v > (1e-6 if k == "positions" else tolerance)}
sys.exit(1 if bad else 0)
