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

/* the fault word's bits (pad_ctrl_state_t.fault; pad_design.controller.float_step) */
@FAULT_DEFINES@

/** Controller state; initialise with pad_ctrl_init. */
typedef struct {
    float integrator_v;        /**< integrator I [V] */
    uint32_t last_counts;      /**< counter reading at the previous step */
    int32_t shaft_counts_mod;  /**< shaft position mod CPR, tracked through wraps and faults */
    int32_t offset_counts;     /**< electric offset [counts] set by the alignment */
    int32_t hold_counts;       /**< the fault reaction's vector position from the electric zero */
    int32_t hold_frac;         /**< its fraction of a count, x 2^16 */
    int32_t hold_rate;         /**< its rate, counts per sample x 2^16 (the loop running: the reference's) */
    int32_t stuck_samples;     /**< samples without a count while the loop pushes */
    int32_t stall_samples;     /**< samples without a count forward while the loop pushes */
    int32_t last_delta;        /**< the last count increment (PAD_DELTA_UNKNOWN after init) */
    uint16_t fault;            /**< PAD_FAULT_* bits; 0: closed loop */
} pad_ctrl_state_t;

/** The alignment's state (pad_ctrl_align_start, pad_ctrl_align_step). */
typedef struct {
    uint16_t phase; /**< PAD_ALIGN_PHASE_* */
    int32_t n;      /**< samples in the phase */
    int32_t rest;   /**< samples without a count */
    int32_t mark;   /**< the position of the first rest */
    int32_t base;   /**< the vector turns about the electric angle of this position */
} pad_align_state_t;

/** Outputs of one step. */
typedef struct {
    float v_x_v;  /**< x-channel voltage [V], clipped to +-PAD_V_LIMIT_V */
    float v_y_v;  /**< y-channel voltage [V], clipped to +-PAD_V_LIMIT_V */
    float v_q_v;  /**< q-axis voltage [V], limited to +-PAD_VQ_LIMIT_V */
} pad_ctrl_output_t;

/**
 * Initialise the state: the counter read now, the shaft position [counts] (the
 * firmware's tracked position, not the raw counter: after a counter wrap they
 * differ), and an integrator value. The offset is 0 and the fault clear.
 */
void pad_ctrl_init(pad_ctrl_state_t *state, uint32_t counts, int32_t position_counts,
                   float integrator_v);

/**
 * Alignment, step 1: the output for alignment sample n = 0 .. PAD_ALIGN_SAMPLES-1
 * (an open-loop sweep of PAD_ALIGN_SWEEP_SAMPLES at the amplifier limit, then a hold
 * at electric angle 0). Write it instead of pad_ctrl_step's output each sample.
 */
void pad_ctrl_align_output(uint32_t n, pad_ctrl_output_t *out);

/**
 * Alignment, step 2: after PAD_ALIGN_SAMPLES, re-initialise with pad_ctrl_init
 * (counter now, tracked position) and call this: the offset that makes the position
 * read electric zero. Verify it: a positive V_q must turn the shaft forward.
 */
void pad_ctrl_align_finish(pad_ctrl_state_t *state);

/**
 * The alignment as a state machine, one call per sample instead of pad_ctrl_step: the
 * open-loop sweep, the hold at electric 0 until the counter has not moved for
 * PAD_ALIGN_REST_SAMPLES (then the offset is read), a quarter electric turn forward in
 * PAD_ALIGN_DIRECTION_SAMPLES and, at rest again, the check that the counter moved
 * forward by at least PAD_ALIGN_DIRECTION_COUNTS / 2. Returns PAD_ALIGN_RUNNING,
 * PAD_ALIGN_DONE (fault, integrator and stuck count cleared: call pad_ctrl_step from the
 * next sample) or PAD_ALIGN_FAILED (PAD_FAULT_DIRECTION, or PAD_FAULT_ALIGNMENT after
 * PAD_ALIGN_TIMEOUT_SAMPLES without rest; the vector stays where it failed). Start with
 * pad_ctrl_init (the counter now, the tracked position) and pad_ctrl_align_start.
 */
void pad_ctrl_align_start(pad_align_state_t *align);
/** A re-alignment after an encoder fault's clear: from the fault reaction's hold (no
    sweep: the rotor is in its detent, and a load stays held). */
void pad_ctrl_align_from_hold(const pad_ctrl_state_t *state, pad_align_state_t *align);
uint16_t pad_ctrl_align_step(pad_ctrl_state_t *state, pad_align_state_t *align, uint32_t counts,
                             pad_ctrl_output_t *out);

/**
 * Clear the latched faults (after the cause is understood); returns the fault word left.
 * After a reference fault it is 0: the angle was tracked throughout and the loop closes
 * again at the next step, the integrator as it was (bumpless). After an encoder fault
 * (PAD_FAULT_ENCODER) it is PAD_FAULT_NEEDS_ALIGNMENT: the step keeps holding until an
 * alignment ends (pad_ctrl_align_from_hold, then pad_ctrl_align_step each sample). While
 * the reaction's stop still turns the vector (hold_rate != 0) the clear is refused: the
 * word comes back unchanged; try again later.
 */
uint16_t pad_ctrl_clear_fault(pad_ctrl_state_t *state);

/**
 * One control period: encoder counter and shaft speed reference [rad/s] in,
 * V_x, V_y, V_q out. The counter may wrap at 32 bits. The reference is clamped to
 * +-PAD_OMEGA_REF_MAX_RAD_S (the verified range). A count jump beyond
 * PAD_MAX_DELTA_COUNTS, a non-finite reference, or PAD_STUCK_SAMPLES without a count
 * while |I| > PAD_STUCK_VQ_V and |reference| >= PAD_STUCK_REF_MIN_RAD_S latch a fault
 * bit; while faulted the output is V_d = PAD_FAULT_HOLD_V along the angle of the last
 * trusted sample with V_q = 0 (the ring holds the gear as a detent), the integrator
 * holds and the position keeps being tracked.
 */
void pad_ctrl_step(pad_ctrl_state_t *state, uint32_t counts, float omega_ref_rad_s,
                   pad_ctrl_output_t *out);

/** Sine and cosine in float32, the same polynomial as pad_design.controller.sincos_f32. */
void pad_sincosf(float angle_rad, float *sin_out, float *cos_out);

#ifdef __cplusplus
}
#endif

#endif /* PAD_CONTROLLER_H */
