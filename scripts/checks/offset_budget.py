#!/usr/bin/env python3
# What the noisy condition's pose error is made of (docs/results.md section 15): a kNN lookup
# (k = 10, distance-weighted, on [s_t, s_t-4, s_t-8]) trained on takes 1-4 and tested on take 5 of
# bandai-10 (the inner fold inner-6.5), with the mounting offsets present or absent in training and
# test data, and an offline self-calibration of the test clips (oracle clip boundaries).
# Independent of the engine's models: numpy + scikit-learn (Debian: /usr/bin/python3).
#
#   B=build/bin; D=/tmp/offsets
#   for k in 1 2 3 4 5; do
#     $B/manitrack-synth --fold bandai-10/take-$k --noise --seed $k --out $D/take$k --force
#     $B/manitrack-synth --fold bandai-10/take-$k --out $D/take${k}clean --force
#   done
#   /usr/bin/python3 scripts/checks/offset_budget.py $D            # the budget (a few minutes)
#   /usr/bin/python3 scripts/checks/offset_budget.py $D --online   # + causal self-calibration (~10 min)
import sys

import numpy as np
from sklearn.neighbors import NearestNeighbors

from synth_io import edist, history, seqs

args = [a for a in sys.argv[1:] if not a.startswith("--")]
root = args[0] if args else "/tmp/offsets"
offsets = [0, -4, -8]


def feat(s):
    return history(s, offsets)


class Knn:
    def __init__(self, train):
        self.Y = np.vstack([p for _, p, _ in train])
        self.S = np.vstack([s for s, _, _ in train])
        self.nn = NearestNeighbors(n_neighbors=10).fit(np.vstack([feat(s) for s, _, _ in train]))

    def __call__(self, s):
        d, i = self.nn.kneighbors(feat(s))
        w = 1 / np.maximum(d, 1e-9)
        w /= w.sum(1, keepdims=True)
        return (self.Y[i] * w[:, :, None]).sum(1), (self.S[i] * w[:, :, None]).sum(1)


def score(model, test):
    P = np.vstack([model(s)[0] for s, _, _ in test])
    return edist(P, np.vstack([p for _, p, _ in test]))


def grav(pr):
    p, r = np.radians(pr[..., 0]), np.radians(pr[..., 1])
    return np.stack([np.sin(p), -np.sin(r) * np.cos(p), -np.cos(r) * np.cos(p)], -1)


def pitch_roll(g):
    return np.stack([np.degrees(np.arcsin(np.clip(g[..., 0], -1, 1))), np.degrees(np.arctan2(-g[..., 1], -g[..., 2]))], -1)


def kabsch(a, b):  # R = argmin sum |R a - b|^2
    U, _, Vt = np.linalg.svd((b[:, :, None] * a[:, None, :]).sum(0))
    return U @ np.diag([1, 1, np.sign(np.linalg.det(U @ Vt))]) @ Vt


rng = np.random.default_rng(0)
train_noisy = sum([seqs(f"{root}/take{k}") for k in (1, 2, 3, 4)], [])
train_clean = sum([seqs(f"{root}/take{k}clean") for k in (1, 2, 3, 4)], [])
train_frame_noise = [(s + rng.normal(0, 2, s.shape), p, b) for s, p, b in train_clean]
test_noisy, test_clean = seqs(f"{root}/take5"), seqs(f"{root}/take5clean")
test_frame_noise = [(s + rng.normal(0, 2, s.shape), p, b) for s, p, b in test_clean]

print("training sensors | test sensors | e_dist mm")
knn_noisy, knn_fn, knn_clean = Knn(train_noisy), Knn(train_frame_noise), Knn(train_clean)
print("noisy | noisy |", round(score(knn_noisy, test_noisy), 2))
print("clean + 2 deg per frame | noisy |", round(score(knn_fn, test_noisy), 2))
print("clean + 2 deg per frame | clean + 2 deg per frame |", round(score(knn_fn, test_frame_noise), 2))
print("clean | clean |", round(score(knn_clean, test_clean), 2))

# Offline self-calibration of each test clip (oracle boundaries): Kabsch between the observed gravity
# directions and those of the neighbours' training readings, then look up again.
for passes in (1, 2):
    total, n = 0.0, 0
    for s, p, bounds in test_noisy:
        sc = s.copy()
        for _ in range(passes):
            _, s_hat = knn_fn(sc)
            for c0, c1 in zip(bounds[:-1], bounds[1:]):
                for k in range(s.shape[1] // 2):
                    a = grav(s[c0:c1, 2 * k:2 * k + 2])
                    sc[c0:c1, 2 * k:2 * k + 2] = pitch_roll(a @ kabsch(a, grav(s_hat[c0:c1, 2 * k:2 * k + 2])).T)
        total += edist(knn_fn(sc)[0], p) * len(p)
        n += len(p)
    print(f"clean + 2 deg per frame | noisy, self-calibrated per clip ({passes} pass) |", round(total / n, 2))


if "--online" not in sys.argv:
    sys.exit(0)

# Causal self-calibration, no clip boundaries (docs/results.md section 16): frame by frame, the
# residual between the raw observation and the neighbours' (calibrated) readings enters a forgetting
# mean, which is removed from the next frame before the lookup. "bias": per column, additive, as
# [tracker] self_calibration does; "rotation": Kabsch on the gravity directions per sensor, with the
# same pseudo-frames of identity as a prior.
from scipy.spatial import cKDTree

tree = cKDTree(np.vstack([feat(s) for s, _, _ in train_frame_noise]))


def lookup(f):
    d, i = tree.query(f, k=10)
    w = 1 / np.maximum(d, 1e-9)
    w /= w.sum()
    return (knn_fn.Y[i] * w[:, None]).sum(0), (knn_fn.S[i] * w[:, None]).sum(0)


def online(s, kind, lam, prior):
    T, C = s.shape
    K = C // 2
    sc, P = np.zeros_like(s), np.zeros((T, knn_fn.Y.shape[1]))
    B, bias, wsum = np.zeros((K, 3, 3)), np.zeros(C), 0.0
    A = grav(s.reshape(T, K, 2))
    for t in range(T):
        if kind == "rotation":
            for k in range(K):
                sc[t, 2 * k:2 * k + 2] = pitch_roll(kabsch_from(B[k] + prior * np.eye(3)) @ A[t, k])
        else:
            sc[t] = s[t] - bias * wsum / (wsum + prior)
        P[t], s_hat = lookup(np.hstack([sc[max(t + o, 0)] for o in offsets]))
        if kind == "rotation":
            B = lam * B + grav(s_hat.reshape(K, 2))[:, :, None] * A[t][:, None, :]
        else:
            r = s[t] - s_hat
            bias = (lam * wsum * bias + r) / (lam * wsum + 1)
            wsum = lam * wsum + 1
    return P


def kabsch_from(M):
    U, _, Vt = np.linalg.svd(M)
    return U @ np.diag([1, 1, np.sign(np.linalg.det(U @ Vt))]) @ Vt


for kind in ("bias", "rotation"):
    for half_life in (17, 34):
        lam = 0.5 ** (1 / half_life)
        total, n = 0.0, 0
        for s, p, _ in test_noisy:
            total += edist(online(s, kind, lam, 20.0), p) * len(p)
            n += len(p)
        print(f"clean + 2 deg per frame | noisy, self-calibrated online ({kind}, half-life {half_life}, prior 20) |",
              round(total / n, 2), flush=True)
