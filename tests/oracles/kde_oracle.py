#!/usr/bin/python3
"""Oracles for plugins/gaussian_kde.

  kde_oracle.py logpdf POINTS.txt QUERIES.txt FACTOR full|diagonal OUT.txt
      scipy.stats.gaussian_kde(points.T, bw_method=FACTOR).logpdf(queries.T): kernel
      covariance = data covariance (N - 1) * FACTOR^2. `diagonal` replaces the cached data
      covariance (and its Cholesky factor) by its diagonal before setting the bandwidth.
  kde_oracle.py loo POINTS.txt FACTOR_SCOTT OUT.txt
      The leave-one-out log-likelihood bandwidth factor h maximising
      sum_i log(1/(N-1) sum_{j!=i} N(x_i; x_j, h^2 C)) (C the full data covariance, every
      row evaluated), by scipy.optimize.minimize_scalar (bounded, xatol 1e-7) over
      log h in [log(scott*1e-4), log(scott*10)], with scipy.special.logsumexp.
Text files: one row per point, whitespace separated. Exits non-zero when scipy is missing.
"""
import sys

import numpy as np
from scipy import linalg, optimize, special, stats


def logpdf(points_path, queries_path, factor, covariance, out):
    X = np.loadtxt(points_path, ndmin=2)
    Q = np.loadtxt(queries_path, ndmin=2)
    kde = stats.gaussian_kde(X.T, bw_method=float(factor))
    if covariance == "diagonal":
        kde._data_covariance = np.diag(np.diag(kde._data_covariance))
        kde._data_cho_cov = linalg.cholesky(kde._data_covariance, lower=True)
        kde.set_bandwidth(float(factor))
    elif covariance != "full":
        sys.exit(f"unknown covariance {covariance}")
    np.savetxt(out, kde.logpdf(Q.T), fmt="%.17g")


def loo(points_path, scott, out):
    X = np.loadtxt(points_path, ndmin=2)
    n, d = X.shape
    C = np.cov(X, rowvar=False)
    L = linalg.cholesky(C, lower=True)
    U = linalg.solve_triangular(L, X.T, lower=True).T
    D2 = ((U[:, None, :] - U[None, :, :]) ** 2).sum(axis=2)
    np.fill_diagonal(D2, np.inf)
    log_det_l = np.log(np.diag(L)).sum()

    def negative_loo(log_h):
        h2 = np.exp(2 * log_h)
        per_row = special.logsumexp(-0.5 * D2 / h2, axis=1)
        const = -np.log(n - 1) - d * log_h - log_det_l - 0.5 * d * np.log(2 * np.pi)
        return -(per_row.sum() + n * const)

    s = float(scott)
    res = optimize.minimize_scalar(negative_loo, bounds=(np.log(s * 1e-4), np.log(s * 10)),
                                   method="bounded", options={"xatol": 1e-7})
    np.savetxt(out, [np.exp(res.x)], fmt="%.17g")


if __name__ == "__main__":
    if sys.argv[1] == "logpdf":
        logpdf(*sys.argv[2:7])
    elif sys.argv[1] == "loo":
        loo(*sys.argv[2:5])
    else:
        sys.exit("usage: kde_oracle.py logpdf|loo ...")
