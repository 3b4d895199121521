#!/usr/bin/env python3
# Which history feature tells the activities apart on a style the training data lack (docs/results.md
# section 20a)? Independently of the engine: a kNN classifier (k = 10 nearest training frames, majority
# of their labels over the last 15 frames, causal) on
#   s      = s_t
#   hist   = [s_t, s_t-4, s_t-8]                 (temporal.ini's readout feature)
#   d:L:c  = [s_t, c * (s_t - s_t-L) / max(|s_t - s_t-L|, 10)]   (a direction item dL, scale c)
#   hd:L:c = [s_t, s_t-4, s_t-8, the same direction]
# scored on all frames of: take 5 with takes 1-4 training (seen styles, as inner-6.5), and three
# unseen styles (elderly and normal with takes 1-5 of the five other styles training, as
# inner-style-normal.elderly; active with active and youthful left out). Also the accuracy with
# the walks merged. Training: clean synthetic sensors + 2 degrees noise (the calibrated training
# recordings); test: noisy with mounting offsets. numpy + scipy (Debian: /usr/bin/python3).
#
#   B=build/bin; D=/tmp/offsets      # the data of scripts/checks/offset_budget.py
#   for k in 1 2 3 4 5; do
#     $B/manitrack-synth --fold bandai-10/take-$k --noise --seed $k --out $D/take$k --force
#     $B/manitrack-synth --fold bandai-10/take-$k --out $D/take${k}clean --force
#   done
#   /usr/bin/python3 scripts/checks/direction_features.py $D hist d:8:60 hd:8:60 d:8:100
import glob
import sys

import numpy as np
from scipy.spatial import cKDTree

from synth_io import history

root = sys.argv[1] if len(sys.argv) > 1 else "/tmp/offsets"
kinds = sys.argv[2:] or ["s", "hist", "d:8:60", "hd:8:60"]
rng = np.random.default_rng(0)
WALKS = ["walk", "walk-turn-left", "walk-turn-right"]
FLOOR = 10.0


def read(d):
    s = np.loadtxt(d + "/sensors.csv", delimiter=",", skiprows=1)[:, 1:]
    a = np.genfromtxt(d + "/activity.csv", delimiter=",", skip_header=1, dtype=str)[:, 1]
    return s, a


def sequences(take, clean, leave_out=(), only=None):
    out = []
    for d in sorted(glob.glob(f"{root}/take{take}{'clean' if clean else ''}/take-*")):
        style = d.split("_", 1)[1]
        if style in leave_out or (only and style != only):
            continue
        s, a = read(d)
        out.append((s + rng.normal(0, 2, s.shape) if clean else s, a))
    return out


def feature(s, kind):
    if kind == "s":
        return s
    if kind == "hist":
        return history(s, [0, -4, -8])
    base, lag, scale = kind.split(":")
    d = s - history(s, [-int(lag)])
    direction = float(scale) * d / np.maximum(np.linalg.norm(d, axis=1, keepdims=True), FLOOR)
    return np.hstack([history(s, [0, -4, -8]) if base == "hd" else s, direction])


def accuracy(train, test, kind, k=10, window=15):
    labels = np.concatenate([a for _, a in train])
    names = sorted(set(labels))
    code = np.searchsorted(names, labels)
    tree = cKDTree(np.vstack([feature(s, kind) for s, _ in train]))
    right = merged = frames = 0
    for s, a in test:
        _, idx = tree.query(feature(s, kind), k=k)
        votes = np.zeros((len(s), len(names)))
        for c in range(k):
            votes[np.arange(len(s)), code[idx[:, c]]] += 1
        cum = np.vstack([np.zeros(len(names)), np.cumsum(votes, 0)])
        t = np.arange(1, len(s) + 1)
        decided = np.array(names)[(cum[t] - cum[np.maximum(0, t - window)]).argmax(1)]
        right += (decided == a).sum()
        merged += ((decided == a) | (np.isin(decided, WALKS) & np.isin(a, WALKS))).sum()
        frames += len(a)
    return 100 * right / frames, 100 * merged / frames


seen = (sum([sequences(k, True) for k in (1, 2, 3, 4)], []), sequences(5, False))
pair = sum([sequences(k, True, leave_out=("normal", "elderly")) for k in (1, 2, 3, 4, 5)], [])
folds = [("seen (take 5)", seen),
         ("elderly", (pair, sum([sequences(k, False, only="elderly") for k in (1, 2, 3, 4, 5)], []))),
         ("normal", (pair, sum([sequences(k, False, only="normal") for k in (1, 2, 3, 4, 5)], []))),
         ("active", (sum([sequences(k, True, leave_out=("active", "youthful")) for k in (1, 2, 3, 4, 5)], []),
                     sum([sequences(k, False, only="active") for k in (1, 2, 3, 4, 5)], [])))]
print("feature      " + "  ".join(f"{name:>17s}" for name, _ in folds) + "   (all frames % / walks merged %)")
for kind in kinds:
    cells = [accuracy(tr, te, kind) for _, (tr, te) in folds]
    print(f"{kind:12s} " + "  ".join(f"{a:8.1f} / {m:5.1f}" for a, m in cells), flush=True)
