/*
 * fw_kf_ops.h - the filter core (kf_core.h) bound to the firmware's fw_filter_ops, one table per
 * arithmetic (C89). The board links only the native table; the host builds the other three, and
 * the native one too when FW_KF_OPS_NATIVE is defined (CMake's dsp_firmware_kf does: kf_nat on
 * the host computes in IEEE single, not in the C3x's float, so the emulator does not offer it).
 *
 * fw_filter_ops.configure returns KF_OK (0) or the negative KF_E_* code (sent as ERROR BAD_CONFIG
 * detail, as a u32); step_batch returns the sum of kf's modelled C3x cycles (0 for the non-C3x variants,
 * whose kf_<v>_cycles is 0). Faults are kf's KF_FAULT_* bits (bit 0/1 = C3X_FLAG_V/UF).
 */
#ifndef FW_KF_OPS_H
#define FW_KF_OPS_H

#include "fw_main.h"
#include "kf_core.h"

#ifdef __cplusplus
extern "C" {
#endif

/* Storage large enough for any variant's filter state (pass its address to fw_init). */
typedef union fw_kf_storage {
    kf_dbl_state dbl;
    kf_f32_state f32;
    kf_c3x_state c3x;
    kf_nat_state nat;
} fw_kf_storage;

/* CONFIGURE's fields into the filter core's configuration (the same fields, copied by a loop
 * generated from wire.h's field table). */
void fw_kf_config_from_wire(const wire_configure *w, kf_config *k);

#if defined(FW_BOARD_MAIN) || defined(FW_KF_OPS_NATIVE)
extern const fw_filter_ops fw_kf_ops_nat;   /* TI compiler's float = the C3x itself */
#endif
#ifndef FW_BOARD_MAIN
extern const fw_filter_ops fw_kf_ops_c3x;   /* C3x arithmetic model (bit-exact board numerics) */
extern const fw_filter_ops fw_kf_ops_f32;   /* IEEE-754 single */
extern const fw_filter_ops fw_kf_ops_dbl;   /* host double */
#endif

#ifdef __cplusplus
}
#endif
#endif /* FW_KF_OPS_H */
