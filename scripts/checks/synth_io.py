# Shared by the numpy checks of scripts/checks: read manitrack-synth's test-format folders and
# build history features the way engine/data history.hpp does, and the e_dist of positions.
import glob

import numpy as np


def seqs(d):
    """(sensors, positions, activity boundaries) of every take-* sequence under d."""
    out = []
    for s_dir in sorted(glob.glob(d + "/take-*")):
        s = np.loadtxt(s_dir + "/sensors.csv", delimiter=",", skiprows=1)[:, 1:]
        p = np.loadtxt(s_dir + "/positions.csv", delimiter=",", skiprows=1)[:, 1:]
        a = np.genfromtxt(s_dir + "/activity.csv", delimiter=",", skip_header=1, dtype=str)[:, 1]
        out.append((s, p, np.r_[0, np.nonzero(a[1:] != a[:-1])[0] + 1, len(a)]))
    return out


def history(s, offsets):
    """[s_{t+o} for o in offsets] per frame, indices clamped to the sequence."""
    T = len(s)
    return np.hstack([s[np.clip(np.arange(T) + o, 0, T - 1)] for o in offsets])


def edist(P, Y):
    """Mean Euclidean distance per joint (positions, 3 columns per joint)."""
    J = P.shape[1] // 3
    return np.linalg.norm((P - Y).reshape(len(P), J, 3), axis=2).mean()
