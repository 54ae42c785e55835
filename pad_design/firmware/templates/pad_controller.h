/*
 * pad_controller.h - reference speed controller step of pad-design (float32).
 *
 * GENERATED FILE - DO NOT EDIT (written by pad-design @VERSION@).
 *
 * Mirrors pad_design.controller.SpeedController.step operation for operation;
 * pad-design's tests compile it and check V_x, V_y, V_q bit for bit against the
 * Python step over 100 000 random steps. Build with floating-point contraction
 * off (gcc: -ffp-contract=off; TI cl2000: --fp_mode=strict) so that no
 * multiply-add is fused, or the last bit may differ.
 *
 * Types are explicit for the C2000 (int is 16 bits): counts uint32_t/int32_t.
 */
#ifndef PAD_CONTROLLER_H
#define PAD_CONTROLLER_H

#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

/** Controller state; initialise with pad_ctrl_init. */
typedef struct {
    float integrator_v;        /**< integrator I [V] */
    uint32_t last_counts;      /**< encoder counter at the previous step (32-bit, wraps) */
    int32_t shaft_counts_mod;  /**< shaft position mod CPR, tracked through counter wraps */
} pad_ctrl_state_t;

/** Outputs of one step. */
typedef struct {
    float v_x_v;  /**< x-channel voltage [V], clipped to +-PAD_V_LIMIT_V */
    float v_y_v;  /**< y-channel voltage [V], clipped to +-PAD_V_LIMIT_V */
    float v_q_v;  /**< q-axis voltage [V], limited to +-PAD_VQ_LIMIT_V */
} pad_ctrl_output_t;

/**
 * Initialise the state with the encoder counter read now and an integrator value.
 * The counter value is taken as the signed position since power-up (int32 range).
 */
void pad_ctrl_init(pad_ctrl_state_t *state, uint32_t counts, float integrator_v);

/**
 * One control period: encoder counter and shaft speed reference [rad/s] in,
 * V_x, V_y, V_q out. The counter may wrap at 32 bits.
 */
void pad_ctrl_step(pad_ctrl_state_t *state, uint32_t counts, float omega_ref_rad_s,
                   pad_ctrl_output_t *out);

/** Sine and cosine in float32, the same polynomial as pad_design.controller.sincos_f32. */
void pad_sincosf(float angle_rad, float *sin_out, float *cos_out);

#ifdef __cplusplus
}
#endif

#endif /* PAD_CONTROLLER_H */
