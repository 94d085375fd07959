# Reference portmanteau statistics for tests/analysis/test_stats.cpp (PortmanteauMatchesR):
#   Rscript tests/analysis/oracles/box_test_R.R > tests/analysis/oracles/box_test_R.txt
# The series are defined in closed form so the test rebuilds them exactly: "sine" (strongly
# autocorrelated) and "mod" (near white: p-values away from 0 and 1).
k <- 0:999
series <- list(sine = sin(0.3 * k) + 0.5 * ((k * 7919) %% 1000) / 1000, mod = ((k * k * 7919 + k * 104729) %% 1009) / 1009)
for (name in names(series)) {
  for (type in c("Ljung-Box", "Box-Pierce")) {
    for (cfg in list(c(20, 3), c(10, 0), c(5, 2), c(40, 3))) {
      b <- Box.test(series[[name]], lag = cfg[1], type = type, fitdf = cfg[2])
      cat(sprintf("%s %s lag %d fitdf %d statistic %.10g df %d p %.10g\n", name, type, cfg[1], cfg[2], b$statistic,
                  b$parameter, b$p.value))
    }
  }
}
