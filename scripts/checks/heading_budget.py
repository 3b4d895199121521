#!/usr/bin/env python3
# How much of the lookup's pose error can the sensors' own physics remove (docs/results.md section
# 18a)? A pitch/roll sensor fixes its segment's rotation up to a turn about the vertical: the bone's
# elevation is observed, its heading is not. On bandai-10 inner-6.5 (train takes 1-4 calibrated,
# test take 5 noisy) and on a leave-one-style-out split of takes 1-5 (train the other styles):
#   1. each sensed bone's error split into its vertical and horizontal parts;
#   2. e_dist with every vertical error of every joint removed: a bound for any fit to the sensors;
#   3. the elevation error of the lookup against that of the sensor itself (raw, and perfectly
#      calibrated: clean + 2 degrees);
#   4. the sensed bones' elevation snapped (a share of the way) to the sensor's, in position space,
#      raw and perfectly calibrated: what a fit to the sensors can take.
# The lookup: kNN (k = 10, 1/d) on [s_t, s_t-4, s_t-8]. numpy + scipy (Debian: /usr/bin/python3).
#
#   B=build/bin; D=/tmp/offsets      # the data of scripts/checks/offset_budget.py
#   for k in 1 2 3 4 5; do
#     $B/manitrack-synth --fold bandai-10/take-$k --noise --seed $k --out $D/take$k --force
#     $B/manitrack-synth --fold bandai-10/take-$k --out $D/take${k}clean --force
#   done
#   /usr/bin/python3 scripts/checks/heading_budget.py $D [style, default elderly]
import glob
import sys

import numpy as np
from scipy.spatial import cKDTree

from synth_io import history

root = sys.argv[1] if len(sys.argv) > 1 else "/tmp/offsets"
style = sys.argv[2] if len(sys.argv) > 2 else "elderly"
rng = np.random.default_rng(0)
lags = [0, -4, -8]
names = [n.split(".")[0] for n in open(glob.glob(f"{root}/take5/take-5_*/positions.csv")[0]).readline().strip().split(",")[1::3]]
idx = {n: k for k, n in enumerate(names)}
J = len(names)
# Sensor order of the synthetic files: forearms, upper arms, shins (left, right); the bone runs from
# the sensor's segment joint to its distal joint (positions are named by joint).
bones = [("LowerArm_L", "Hand_L"), ("LowerArm_R", "Hand_R"), ("UpperArm_L", "LowerArm_L"),
         ("UpperArm_R", "LowerArm_R"), ("LowerLeg_L", "Foot_L"), ("LowerLeg_R", "Foot_R")]


def read(d):
    s = np.loadtxt(d + "/sensors.csv", delimiter=",", skiprows=1)[:, 1:]
    p = np.loadtxt(d + "/positions.csv", delimiter=",", skiprows=1)[:, 1:]
    return s, p


def split(test_style):
    """(train, test noisy, test clean) lists of (sensors, positions); train calibrated (clean + 2 deg)."""
    tr, te, tc = [], [], []
    takes = (1, 2, 3, 4, 5)
    for k in takes:
        for d in sorted(glob.glob(f"{root}/take{k}clean/take-*")):
            st = d.split("_", 1)[1]
            is_test = (st == test_style) if test_style else (k == 5)
            if is_test:
                te.append(read(d.replace(f"take{k}clean", f"take{k}")))
                tc.append(read(d))
            elif test_style or k != 5:
                s, p = read(d)
                tr.append((s + rng.normal(0, 2.0, s.shape), p))
    return tr, te, tc


def elev_pos(P, a, b):
    X = P.reshape(len(P), J, 3)
    v = X[:, idx[a]] - X[:, idx[b]]
    return np.degrees(np.arcsin(v[:, 1] / np.linalg.norm(v, axis=1)))


def elev_sensor(S, k):  # the sensor's y axis (along the bone, proximal) against up: u_y = sin r cos p
    p, r = np.radians(S[:, 2 * k]), np.radians(S[:, 2 * k + 1])
    return np.degrees(np.arcsin(np.clip(np.sin(r) * np.cos(p), -1, 1)))


def snap(P, S, share):
    """The sensed bones' elevation moved `share` of the way to the sensor's, heading and length kept,
    parents first (upper arm, then forearm); joints below follow."""
    X = P.reshape(len(P), J, 3).copy()

    def turn(v, el):
        L = np.linalg.norm(v, axis=1)
        h = np.linalg.norm(v[:, [0, 2]], axis=1) + 1e-9
        cur = np.arcsin(v[:, 1] / L)
        new = cur + share * (np.radians(el) - cur)
        out = v.copy()
        out[:, 1] = L * np.sin(new)
        out[:, [0, 2]] *= (L * np.cos(new) / h)[:, None]
        return out

    chains = [(2, 0, ["Hand_L"]), (3, 1, ["Hand_R"]), (None, 4, ["Toes_L"]), (None, 5, ["Toes_R"])]
    for upper, lower, below in chains:
        if upper is not None:
            a, b = bones[upper]
            v = X[:, idx[a]] - X[:, idx[b]]
            d = v - turn(v, elev_sensor(S, upper))
            X[:, idx[b]] += d
            for j in [bones[lower][1]] + below:
                X[:, idx[j]] += d
        a, b = bones[lower]
        v = X[:, idx[a]] - X[:, idx[b]]
        d = v - turn(v, elev_sensor(S, lower))
        X[:, idx[b]] += d
        for j in below:
            X[:, idx[j]] += d
    return X.reshape(len(P), -1)


def edist(P, Y):
    return np.linalg.norm((P - Y).reshape(len(P), J, 3)[:, 1:], axis=2).mean()


for label, test_style in (("inner-6.5 (take 5 of the training styles)", None), (f"style {style} (takes 1-5)", style)):
    tr, te, tc = split(test_style)
    Z = np.vstack([history(s, lags) for s, _ in tr])
    Y = np.vstack([p for _, p in tr])
    d, i = cKDTree(Z).query(np.vstack([history(s, lags) for s, _ in te]), k=10)
    w = 1 / np.maximum(d, 1e-9)
    w /= w.sum(1, keepdims=True)
    P = (Y[i] * w[:, :, None]).sum(1)
    Yq = np.vstack([p for _, p in te])
    S = np.vstack([s for s, _ in te])
    Sc = np.vstack([s for s, _ in tc])
    Scal = Sc + rng.normal(0, 2.0, Sc.shape)
    print(f"== {label}: lookup e_dist {edist(P, Yq):.2f} mm")
    for k, (a, b) in enumerate(bones):
        X, T = P.reshape(len(P), J, 3), Yq.reshape(len(P), J, 3)
        ve, vt = X[:, idx[b]] - X[:, idx[a]], T[:, idx[b]] - T[:, idx[a]]
        t = elev_pos(Yq, a, b)
        print(f"  {a:>10s}->{b:<8s} bone error {np.linalg.norm(ve - vt, axis=1).mean():5.1f} mm: vertical "
              f"{np.abs(ve[:, 1] - vt[:, 1]).mean():4.1f}, horizontal {np.linalg.norm((ve - vt)[:, [0, 2]], axis=1).mean():5.1f}"
              f" | elevation error: lookup {np.abs(elev_pos(P, a, b) - t).mean():.2f}, sensor raw "
              f"{np.abs(elev_sensor(S, k) - t).mean():.2f}, calibrated {np.abs(elev_sensor(Scal, k) - t).mean():.2f} deg")
    D = (P - Yq).reshape(len(P), J, 3)[:, 1:]
    print(f"  bound: every vertical error removed -> {np.linalg.norm(D[:, :, [0, 2]], axis=2).mean():.2f} mm")
    for share in (1.0, 0.5, 0.3):
        print(f"  elevations snapped {share:.1f} of the way: raw sensors {edist(snap(P, S, share), Yq):.2f} mm, "
              f"perfectly calibrated {edist(snap(P, Scal, share), Yq):.2f} mm")
