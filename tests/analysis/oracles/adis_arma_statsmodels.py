#!/usr/bin/python3
"""Reference ARMA(2,1) fits of the ADIS16405 static record by statsmodels (exact ML, state space),
several starts per axis, for tests/analysis/test_arma_adis.cpp. Series: each gyro column with its
mean removed, deg/s. Run from the repository root with Debian's python:
  /usr/bin/python3 tests/analysis/oracles/adis_arma_statsmodels.py \
    ../shared/data/adis16405-static-100hz.csv > tests/analysis/oracles/adis_arma_statsmodels.txt
"""
import sys
import warnings

import numpy as np
import statsmodels
from statsmodels.tsa.arima.model import ARIMA

warnings.simplefilter("ignore")
path = sys.argv[1]
data = np.genfromtxt(path, delimiter=",", names=True)
print(f"# {path}, n = {len(data)}, statsmodels {statsmodels.__version__}, numpy {np.__version__}")


def fit(axis, x, label, start=None):
    model = ARIMA(x, order=(2, 0, 1), trend="n")
    kw = dict(low_memory=True)
    if start is not None:
        kw["start_params"] = np.array(list(start) + [np.var(x)])
    try:
        res = model.fit(method_kwargs={"maxiter": 500, "pgtol": 1e-10, "factr": 10.0}, **kw)
    except Exception as e:  # noqa: BLE001 - report and go on
        print(f"{axis} ARMA(2,1) {label:<22} error {e}")
        return
    p = res.params
    conv = res.mle_retvals.get("converged", None) if res.mle_retvals else None
    print(f"{axis} ARMA(2,1) {label:<22} loglik {res.llf:.3f} conv {conv} "
          f"coef {p[0]:.6f} {p[1]:.6f} {p[2]:.6f}", flush=True)


for axis in ("gyro_x_dps", "gyro_y_dps", "gyro_z_dps"):
    x = data[axis] - data[axis].mean()
    fit(axis, x, "default")
    fit(axis, x, "zero", (0.0, 0.0, 0.0))
    r1 = np.dot(x[1:], x[:-1]) / np.dot(x, x)  # lag-1 autocorrelation: an AR(1) start
    for ra, rm in ((0.9999, 0.999), (0.99998, 0.9996)):  # the near-cancellation ridge
        fit(axis, x, f"ridge {ra:g}/{rm:g}", (r1 + ra, -r1 * ra, -rm))
