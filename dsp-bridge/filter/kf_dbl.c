/* kf_dbl.c - kf_core.c built in the KF_ARITH_DOUBLE arithmetic (prefix kf_dbl_), host build. */
#define KF_ARITH KF_ARITH_DOUBLE
#define KF_HOST_FAST 1 /* fixed-gain phase of kf_dbl_run in kf_fast.cpp */
#include "kf_core.c"
