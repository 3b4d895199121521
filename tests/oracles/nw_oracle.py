#!/usr/bin/python3
"""Oracle for plugins/nadaraya_watson: statsmodels' local-constant kernel regression
with least-squares cross-validated bandwidths (KernelReg(reg_type='lc', bw='cv_ls')).

Usage: nw_oracle.py TRAIN.csv QUERY.csv OUT.csv
  TRAIN.csv: one row per sample, d input columns then one target column (no header).
  QUERY.csv: one row per query, d input columns.
  OUT.csv:   first line the d bandwidths (statsmodels `bw`: the standard deviation of
             the Gaussian kernel per input dimension), then one prediction per query.
Exits non-zero (and says why) when statsmodels is missing, so the C++ test fails
rather than skips.
"""
import sys

import numpy as np

try:
    from statsmodels.nonparametric.kernel_regression import KernelReg
except ImportError as e:  # the test must fail, not skip, when the oracle is missing
    sys.stderr.write("nw_oracle.py: statsmodels is not importable (%s); install python3-statsmodels\n" % e)
    sys.exit(2)


def main(argv):
    if len(argv) != 4:
        sys.stderr.write(__doc__)
        return 2
    train = np.loadtxt(argv[1], delimiter=",", ndmin=2)
    query = np.loadtxt(argv[2], delimiter=",", ndmin=2)
    exog, endog = train[:, :-1], train[:, -1]
    d = exog.shape[1]
    # statsmodels' fmin search is unconstrained and the Gaussian kernel only sees bw^2,
    # so it may report a negative bandwidth: the kernel std is |bw|. Its marginal-effect
    # computation (unused here) divides 0/0 during the search; silence that.
    with np.errstate(divide="ignore", invalid="ignore"):
        model = KernelReg(endog, exog, var_type="c" * d, reg_type="lc", bw="cv_ls")
        mean, _ = model.fit(query)
    bw = np.abs(np.atleast_1d(model.bw))
    with open(argv[3], "w") as out:
        out.write(",".join("%.17g" % b for b in bw) + "\n")
        for v in mean:
            out.write("%.17g\n" % v)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
