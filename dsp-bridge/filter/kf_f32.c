/* kf_f32.c - kf_core.c built in the KF_ARITH_IEEE32 arithmetic (prefix kf_f32_), host build. */
#define KF_ARITH KF_ARITH_IEEE32
#define KF_HOST_FAST 1 /* fixed-gain phase of kf_f32_run in kf_fast.cpp */
#include "kf_core.c"
