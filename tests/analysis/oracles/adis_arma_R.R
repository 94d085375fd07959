# Reference ARMA fits of the ADIS16405 static record by R's arima (exact ML, Kalman filter),
# several starts per axis, for tests/analysis/test_arma_adis.cpp. Series: each gyro column with
# its mean removed, deg/s. Run from the repository root:
#   Rscript tests/analysis/oracles/adis_arma_R.R ../shared/data/adis16405-static-100hz.csv \
#     > tests/analysis/oracles/adis_arma_R.txt
# Output: one line per (axis, model, start): coefficients, loglik, optim convergence code.
args <- commandArgs(trailingOnly = TRUE)
d <- read.csv(args[1])
ctl <- list(reltol = 1e-14, maxit = 2000)
line <- function(axis, model, start, f) {
  cf <- paste(sprintf("%.6f", coef(f)), collapse = " ")
  cat(sprintf("%s %s %-22s loglik %.3f conv %d coef %s\n", axis, model, start, f$loglik, f$code, cf))
  flush(stdout())
}
try_fit <- function(axis, model, start, ...) {
  f <- tryCatch(arima(x, include.mean = FALSE, method = "ML", ...), error = function(e) conditionMessage(e))
  if (is.character(f)) {
    cat(sprintf("%s %s %-22s error %s\n", axis, model, start, f))
    return(NULL)
  }
  line(axis, model, start, f)
  f
}
cat(sprintf("# %s, n = %d, R %s\n", args[1], nrow(d), paste(R.version$major, R.version$minor, sep = ".")))
for (axis in c("gyro_x_dps", "gyro_y_dps", "gyro_z_dps")) {
  x <- d[[axis]] - mean(d[[axis]])
  # Nested models first (their optima bound ARMA(2,1) from below).
  ar1 <- try_fit(axis, "AR(1)", "default", order = c(1, 0, 0), optim.control = ctl)
  ar2 <- try_fit(axis, "AR(2)", "default", order = c(2, 0, 0), optim.control = ctl)
  a11 <- try_fit(axis, "ARMA(1,1)", "default", order = c(1, 0, 1), optim.control = ctl)
  try_fit(axis, "ARMA(2,1)", "default", order = c(2, 0, 1))
  try_fit(axis, "ARMA(2,1)", "default-reltol", order = c(2, 0, 1), optim.control = ctl)
  try_fit(axis, "ARMA(2,1)", "zero", order = c(2, 0, 1), init = c(0, 0, 0), optim.control = ctl)
  try_fit(axis, "ARMA(2,1)", "AR(2)+theta0", order = c(2, 0, 1), init = c(coef(ar2), 0), optim.control = ctl)
  try_fit(axis, "ARMA(2,1)", "ARMA(1,1)+phi2=0", order = c(2, 0, 1),
          init = c(coef(a11)[1], 0, coef(a11)[2]), optim.control = ctl)
  # The near-cancellation ridge: AR(1) times (1 - ra B) on the AR side, MA root rm just below.
  a <- coef(ar1)[1]
  for (r in list(c(0.9999, 0.999), c(0.99998, 0.9996))) {
    try_fit(axis, "ARMA(2,1)", sprintf("ridge %g/%g", r[1], r[2]), order = c(2, 0, 1),
            init = c(a + r[1], -a * r[1], -r[2]), optim.control = ctl)
  }
  # R's evaluator at given points (no optimisation): the likelihood the rig reports there.
  for (pt in list(c(1.167521, -0.167538, -0.999632))) {
    f <- arima(x, order = c(2, 0, 1), include.mean = FALSE, method = "ML", fixed = pt, transform.pars = FALSE)
    cat(sprintf("%s ARMA(2,1) %-22s loglik %.3f at %s\n", axis, "fixed", f$loglik, paste(pt, collapse = " ")))
  }
}
