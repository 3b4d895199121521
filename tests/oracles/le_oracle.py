#!/usr/bin/python3
"""Oracle for plugins/laplacian_eigenmaps: scikit-learn's spectral embedding of a given
affinity matrix.

Usage: /usr/bin/python3 le_oracle.py AFFINITY.txt D_X OUT.txt
  AFFINITY.txt: first line "n nnz", then nnz lines "i j w" (0-based, symmetric, no diagonal).
  OUT.txt: n lines of D_X numbers, the embedding of
    sklearn.manifold.spectral_embedding(W, n_components=D_X, norm_laplacian=True,
                                        drop_first=True, eigen_solver='arpack'),
    i.e. v = D^-1/2 u for the D_X smallest non-trivial eigenvectors u of the normalised
    Laplacian (the same generalised problem L v = lambda D v as the plugin).
Exits non-zero (and the C++ test fails) when scikit-learn or scipy is missing.
"""
import sys

import numpy as np
import scipy.sparse as sp
from sklearn.manifold import spectral_embedding


def main():
    path, d_x, out = sys.argv[1], int(sys.argv[2]), sys.argv[3]
    with open(path) as f:
        n, nnz = (int(v) for v in f.readline().split())
    data = np.loadtxt(path, skiprows=1, ndmin=2)
    if data.shape[0] != nnz:
        sys.exit(f"{path}: header says {nnz} entries, found {data.shape[0]}")
    W = sp.csr_matrix((data[:, 2], (data[:, 0].astype(int), data[:, 1].astype(int))), shape=(n, n))
    X = spectral_embedding(W, n_components=d_x, norm_laplacian=True, drop_first=True,
                           eigen_solver="arpack", random_state=0)
    np.savetxt(out, X, fmt="%.17g")


if __name__ == "__main__":
    main()
