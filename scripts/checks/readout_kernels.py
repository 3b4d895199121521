#!/usr/bin/env python3
# Which kernel regression reads the pose out of the observation history best (docs/results.md
# section 17e)? On bandai-10 inner-6.5 (train takes 1-4, test take 5) with the history feature
# [s_t, s_t-4, s_t-8]: the distance-weighted kNN lookup (k = 10, weights 1/d, the baseline), the
# Nadaraya-Watson regression with one Gaussian bandwidth (what the compound model's readouts are), and
# a balloon Nadaraya-Watson whose bandwidth at a query is alpha times the distance to its k-th nearest
# training feature (a variable bandwidth). h and alpha are chosen on takes 1-3 -> take 4, then applied.
# Independent of the engine's models: numpy + scipy (Debian: /usr/bin/python3).
#
#   B=build/bin; D=/tmp/offsets      # the data of scripts/checks/offset_budget.py
#   for k in 1 2 3 4 5; do
#     $B/manitrack-synth --fold bandai-10/take-$k --noise --seed $k --out $D/take$k --force
#     $B/manitrack-synth --fold bandai-10/take-$k --out $D/take${k}clean --force
#   done
#   /usr/bin/python3 scripts/checks/readout_kernels.py $D
import sys

import numpy as np
from scipy.spatial import cKDTree

from synth_io import edist, history, seqs

root = sys.argv[1] if len(sys.argv) > 1 else "/tmp/offsets"
lags = [0, -4, -8]
rng = np.random.default_rng(0)


def feat(s):
    return history(s, lags)


class Data:
    def __init__(self, train):
        self.Z = np.vstack([feat(s) for s, _ in train])
        self.Y = np.vstack([p for _, p in train])
        self.tree = cKDTree(self.Z)


def neighbours(data, Zq, k):
    d, i = data.tree.query(Zq, k=k)
    return d, i


def knn(data, d, i, k=10):
    w = 1 / np.maximum(d[:, :k], 1e-9)
    w /= w.sum(1, keepdims=True)
    return (data.Y[i[:, :k]] * w[:, :, None]).sum(1)


def nw(data, d, i, h):  # Gaussian, truncated at the neighbours queried
    lw = -0.5 * (d / h) ** 2
    w = np.exp(lw - lw.max(1, keepdims=True))
    w /= w.sum(1, keepdims=True)
    return (data.Y[i] * w[:, :, None]).sum(1)


def balloon(data, d, i, k, alpha):
    h = alpha * np.maximum(d[:, k - 1:k], 1e-9)
    return nw(data, d, i, h)


def load(takes, clean_noise):  # (sensors, positions); calibrated training: clean + 2 degrees per frame
    out = []
    for k in takes:
        for s, p, _ in seqs(f"{root}/take{k}clean" if clean_noise else f"{root}/take{k}"):
            out.append((s + rng.normal(0, 2.0, s.shape) if clean_noise else s, p))
    return out


K = 300  # neighbours kept for the Gaussian kernels
# Choice on takes 1-3 -> take 4 (test sensors noisy, with their mounting offsets; training
# calibrated: clean + 2 degrees per frame, as [data] calibrate_training leaves them).
val_train, val_test = Data(load((1, 2, 3), True)), load((4,), False)
Zv = np.vstack([feat(s) for s, _ in val_test])
Yv = np.vstack([p for _, p in val_test])
dv, iv = neighbours(val_train, Zv, K)
print("choice on takes 1-3 -> 4 (e_dist mm)")
print("  kNN k=10, 1/d:", round(edist(knn(val_train, dv, iv), Yv), 2))
best_h = min(((edist(nw(val_train, dv, iv, h), Yv), h) for h in (6, 8, 10, 12, 14, 17, 20, 25)))
print("  Nadaraya-Watson, one bandwidth: best h", best_h[1], "->", round(best_h[0], 2))
best_b = min(((edist(balloon(val_train, dv, iv, k, a), Yv), k, a) for k in (5, 10, 30) for a in (0.2, 0.3, 0.5, 0.7, 1.0)))
print("  balloon Nadaraya-Watson: best k", best_b[1], "alpha", best_b[2], "->", round(best_b[0], 2))

train, test = Data(load((1, 2, 3, 4), True)), load((5,), False)
Zt = np.vstack([feat(s) for s, _ in test])
Yt = np.vstack([p for _, p in test])
dt, it = neighbours(train, Zt, K)
print("inner-6.5: takes 1-4 -> take 5 (e_dist mm)")
print("| readout | e_dist mm |")
print("|---|---:|")
print("| kNN k = 10, weights 1/d |", round(edist(knn(train, dt, it), Yt), 2), "|")
print(f"| Nadaraya-Watson, h = {best_h[1]} |", round(edist(nw(train, dt, it, best_h[1]), Yt), 2), "|")
print(f"| balloon Nadaraya-Watson, h = {best_b[2]} d_{best_b[1]}(z) |",
      round(edist(balloon(train, dt, it, best_b[1], best_b[2]), Yt), 2), "|")
