# Standard errors of R's ARMA(2,1) fits of the ADIS16405 record (sqrt(diag(var.coef)), the
# inverse of optim's numerical Hessian), beside the rig's (tests/analysis/test_arma_adis.cpp):
#   Rscript tests/analysis/oracles/adis_arma_se_R.R ../shared/data/adis16405-static-100hz.csv \
#     > tests/analysis/oracles/adis_arma_se_R.txt
args <- commandArgs(trailingOnly = TRUE)
d <- read.csv(args[1])
for (axis in c("gyro_x_dps", "gyro_z_dps")) {
  x <- d[[axis]] - mean(d[[axis]])
  f <- arima(x, order = c(2, 0, 1), include.mean = FALSE, method = "ML", optim.control = list(reltol = 1e-14, maxit = 2000))
  cat(sprintf("%s ARMA(2,1) loglik %.3f coef %s se %s\n", axis, f$loglik, paste(sprintf("%.6f", coef(f)), collapse = " "),
              paste(sprintf("%.3g", sqrt(diag(f$var.coef))), collapse = " ")))
}
