/* kf_c3x.c - kf_core.c built in the KF_ARITH_C3X arithmetic (prefix kf_c3x_), host build. */
#define KF_ARITH KF_ARITH_C3X
#define KF_HOST_FAST 1 /* fixed-gain phase of kf_c3x_run in kf_fast.cpp */
#include "kf_core.c"
