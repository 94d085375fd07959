#!/usr/bin/python3
# Oracle for tests/core/test_replay_static.cpp (the fit_fallback path on a real record): the
# ADIS16405 record's gyro_z_dps, samples 40000..40399 (the 400-sample calibration segment of the
# test's scenario: offset 40000, [calibration] samples = 400, trend_degree = 0), mean removed,
# fitted by statsmodels' exact ML for ARMA(4,2) (the stated order) and the paper's five
# candidate orders. Run with Debian's python (statsmodels installed):
#   /usr/bin/python3 tests/core/oracles/fallback_segment_statsmodels.py ../shared/data/adis16405-static-100hz.csv \
#     > tests/core/oracles/fallback_segment_statsmodels.txt
# The record itself is CC BY-NC-SA and is never copied into the repository.
import sys
import warnings

import numpy as np
import statsmodels
from statsmodels.tsa.arima.model import ARIMA

path = sys.argv[1]
x = np.loadtxt(path, delimiter=",", skiprows=1, usecols=2, max_rows=40400)[40000:40400]
x = x - x.mean()
print(f"# statsmodels {statsmodels.__version__}, n = {len(x)}, ARIMA(p,0,q) trend='n', default optimizer")
print("# order converged loglik bic params(ar..., ma..., sigma2)")
for name, (p, q) in [("ARMA(4,2)", (4, 2)), ("AR(1)", (1, 0)), ("AR(2)", (2, 0)), ("AR(3)", (3, 0)),
                     ("ARMA(1,1)", (1, 1)), ("ARMA(2,1)", (2, 1))]:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        r = ARIMA(x, order=(p, 0, q), trend="n").fit()
    converged = bool(r.mle_retvals.get("converged", False))
    params = " ".join(f"{v:.6f}" for v in r.params)
    print(f"{name} {str(converged).lower()} {r.llf:.4f} {r.bic:.4f} {params}")
