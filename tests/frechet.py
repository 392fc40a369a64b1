"""The Frechet distance of two feature sets as the FGD code computes it
(scipy.linalg.sqrtm of the covariance product, its real part, 1e-6 offset
when not finite). Prints the distance.
  usage: frechet.py A.npy B.npy"""
import sys

import numpy as np
from scipy import linalg


def frechet(a, b):
    """The distance between row sets a and b."""
    mu1, mu2 = a.mean(axis=0), b.mean(axis=0)
    s1, s2 = np.cov(a, rowvar=False), np.cov(b, rowvar=False)
    covmean, _ = linalg.sqrtm(s1.dot(s2), disp=False)
    if not np.isfinite(covmean).all():
        offset = np.eye(s1.shape[0]) * 1e-6
        covmean = linalg.sqrtm((s1 + offset).dot(s2 + offset))
    covmean = covmean.real
    diff = mu1 - mu2
    return float(diff.dot(diff) + np.trace(s1) + np.trace(s2) - 2 * np.trace(covmean))


if __name__ == "__main__":
    print(repr(frechet(np.load(sys.argv[1]), np.load(sys.argv[2]))))
