"""The GENEA Leaderboard's weight-free measures, recomputed with numpy /
scipy as GENEALeaderboard/objective_metric's exp_eval_metrics.py computes
them (evaluation_a2p: FD_g, FD_k, var_k on every joint's axis-angles,
pooled over sequences; calculate_frechet_distance on np.cov and
scipy.linalg.sqrtm) and EMAGE's L1div on positions. Written for the
cross-check in tests/evaluate.rs, not copied from the reference.
  usage: leaderboard.py NATURAL_DIR NAME=DIR ... [--positions POSITIONS_DIR]
Prints JSON {system: {"fd_g", "fd_k", "var_k"[, "l1_div"]}} computed in float64,
and under "in_the_files_dtype" the same in the files' own dtype, as the
reference's numpy arithmetic runs (BEAT2's poses are float32)."""
import glob
import json
import os
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from frechet import frechet  # noqa: E402  the same formula as the FGD cross-check


def poses(path, dtype):
    # dtype None: the file's own (BEAT2: float32), in which the reference
    # takes its means, variances and differences; np.float64: every step
    # in double precision, as ours.
    p = np.load(path, allow_pickle=True)["poses"]
    p = np.nan_to_num(p, nan=0.0)
    if dtype is not None:
        p = p.astype(dtype)
    return p.reshape(p.shape[0], -1)


def l1div(seqs):
    count, total = 0, 0.0
    for r in seqs:
        count += r.shape[0]
        total += np.sum(np.abs(r - r.mean(axis=0)))
    return total / count


args = sys.argv[1:]
positions = None
if "--positions" in args:
    i = args.index("--positions")
    positions = args[i + 1]
    args = args[:i] + args[i + 2:]
natural_dir, systems = args[0], [("natural", args[0])] + [a.split("=", 1) for a in args[1:]]
stems = sorted(os.path.splitext(os.path.basename(f))[0] for f in glob.glob(os.path.join(natural_dir, "*.npz")))


def measures(dtype):
    gt = [poses(os.path.join(natural_dir, s + ".npz"), dtype) for s in stems]
    gt_frames = np.concatenate(gt)
    gt_diff = np.concatenate([g[1:] - g[:-1] for g in gt])
    out = {}
    for name, d in systems:
        pred = [poses(os.path.join(d, s + ".npz"), dtype) for s in stems]
        r = {
            "fd_g": frechet(gt_frames, np.concatenate(pred)),
            "fd_k": frechet(gt_diff, np.concatenate([p[1:] - p[:-1] for p in pred])),
            "var_k": float(np.concatenate([np.var(p, axis=0) for p in pred]).mean()),
        }
        if positions is not None:
            seqs = [np.load(os.path.join(positions, name, s + ".npy")) / 100.0 for s in stems]
            r["l1_div"] = float(l1div([q.reshape(q.shape[0], -1) for q in seqs]))
        out[name] = r
    return out


result = measures(np.float64)
result["in_the_files_dtype"] = measures(None)
print(json.dumps(result))
