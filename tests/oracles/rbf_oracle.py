#!/usr/bin/python3
"""Oracle for plugins/rbf_regression at a given width and ridge.

Usage: rbf_oracle.py DIM TRAIN.csv QUERY.csv CENTRES.csv|all WIDTH RIDGE OUT.csv
  TRAIN.csv:   DIM input columns then the target columns (no header).
  QUERY.csv:   DIM input columns.
  CENTRES.csv: centres in z-score units of the training inputs (M x DIM), or `all`.
  OUT.csv:     one row of predictions per query.
Inputs are standardised with the training mean and standard deviation (ddof=1),
targets centred by their mean — the plugin's documented conventions.
  all:     scikit-learn KernelRidge(kernel='rbf', gamma=1/(2 width^2), alpha=RIDGE),
           i.e. W = (K + ridge I)^-1 Z, solved by scikit-learn's own code.
  centres: min_w |Phi w - z|^2 + ridge w^T K_mm w solved as an augmented least-squares
           problem [Phi; sqrt(ridge) R] w = [z; 0] with K_mm = R^T R (scipy lstsq, SVD
           based) — a different numerical route than the plugin's normal equations.
Exits non-zero when scikit-learn/scipy are missing, so the C++ test fails, not skips.
"""
import sys

import numpy as np

try:
    import scipy.linalg
    from sklearn.kernel_ridge import KernelRidge
except ImportError as e:
    sys.stderr.write("rbf_oracle.py: scikit-learn/scipy not importable (%s); install python3-sklearn python3-scipy\n" % e)
    sys.exit(2)


def gauss(A, B, width):
    d2 = ((A[:, None, :] - B[None, :, :]) ** 2).sum(-1)
    return np.exp(-d2 / (2 * width * width))


def main(argv):
    if len(argv) != 8:
        sys.stderr.write(__doc__)
        return 2
    dim = int(argv[1])
    train = np.loadtxt(argv[2], delimiter=",", ndmin=2)
    query = np.loadtxt(argv[3], delimiter=",", ndmin=2)
    width, ridge = float(argv[5]), float(argv[6])
    X, Z = train[:, :dim], train[:, dim:]
    mean, sd = X.mean(0), X.std(0, ddof=1)
    U, Uq = (X - mean) / sd, (query - mean) / sd
    zm = Z.mean(0)
    if argv[4] == "all":
        model = KernelRidge(kernel="rbf", gamma=1.0 / (2 * width * width), alpha=ridge)
        model.fit(U, Z - zm)
        pred = model.predict(Uq) + zm
    else:
        C = np.loadtxt(argv[4], delimiter=",", ndmin=2)
        Phi = gauss(U, C, width)
        Kmm = gauss(C, C, width)
        # Symmetric square root of K_mm (eigen-decomposition, clipped at 0) as R.
        evals, evecs = np.linalg.eigh(Kmm)
        R = (evecs * np.sqrt(np.clip(evals, 0, None))) @ evecs.T
        A = np.vstack([Phi, np.sqrt(ridge) * R])
        rhs = np.vstack([Z - zm, np.zeros((C.shape[0], Z.shape[1]))])
        W = scipy.linalg.lstsq(A, rhs)[0]
        pred = gauss(Uq, C, width) @ W + zm
    np.savetxt(argv[7], pred, delimiter=",", fmt="%.17g")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
