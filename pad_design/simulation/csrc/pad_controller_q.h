/*
 * pad_controller_q.h - reference speed controller step of pad-design (fixed point).
 *
 * GENERATED FILE - DO NOT EDIT (written by pad-design 0.1.0).
 *
 * Mirrors pad_design.controller.FixedPointController.step operation for
 * operation, in integers only (int32_t values, int64_t products); pad-design's
 * tests compile it and check V_x, V_y, V_q against the Python step over
 * 100 000 random steps (equal to the LSB). Needs a --format qN pad_gains.h.
 *
 * Number formats (N = PAD_GAINS_Q_BITS): speeds [rad/s], gains and voltages [V]
 * in QN (int32_t); the electric angle a binary angle (uint32_t, 2^32 = one
 * turn); sin, cos and the reduced angle in Q30. Every product is int64_t and
 * is brought back with round-half-up (pad_q_round_shift). Types are explicit
 * for the C2000 (int is 16 bits).
 */
#ifndef PAD_CONTROLLER_Q_H
#define PAD_CONTROLLER_Q_H

#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

/* the fault word's bits (pad_ctrl_q_state_t.fault; pad_design.controller.float_step) */
#define PAD_FAULT_REFERENCE 1U
#define PAD_FAULT_ENCODER_JUMP 2U
#define PAD_FAULT_ENCODER_STUCK 4U
#define PAD_FAULT_DIRECTION 8U
#define PAD_FAULT_ALIGNMENT 16U
#define PAD_FAULT_NEEDS_ALIGNMENT 32U
#define PAD_FAULT_STALL 64U
#define PAD_FAULT_ENCODER 30U /* clearing these asks for an alignment */
#define PAD_ALIGN_RUNNING 0U
#define PAD_ALIGN_DONE 1U
#define PAD_ALIGN_FAILED 2U
#define PAD_ALIGN_PHASE_DONE 0U
#define PAD_ALIGN_PHASE_SWEEP 1U
#define PAD_ALIGN_PHASE_SETTLE 2U
#define PAD_ALIGN_PHASE_MOVE 3U
#define PAD_ALIGN_PHASE_FAILED_AT_ZERO 4U
#define PAD_ALIGN_PHASE_FAILED_AT_TEST 5U
#define PAD_ALIGN_PHASE_SETTLE_LOW 6U
#define PAD_DELTA_UNKNOWN (-2147483647L - 1L) /* no last increment */

/** Controller state; initialise with pad_ctrl_q_init. */
typedef struct {
    int32_t integrator_q;      /**< integrator I [V, QN] */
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
} pad_ctrl_q_state_t;

/** The alignment's state (pad_ctrl_q_align_start, pad_ctrl_q_align_step). */
typedef struct {
    uint16_t phase; /**< PAD_ALIGN_PHASE_* */
    int32_t n;      /**< samples in the phase */
    int32_t rest;   /**< samples without a count */
    int32_t mark;   /**< the position of the first rest */
    int32_t base;   /**< the vector turns about the electric angle of this position */
} pad_align_q_state_t;

/** Outputs of one step, in QN volts. */
typedef struct {
    int32_t v_x_q;  /**< x-channel voltage [V, QN], clamped to +-PAD_V_LIMIT_V_Q */
    int32_t v_y_q;  /**< y-channel voltage [V, QN], clamped to +-PAD_V_LIMIT_V_Q */
    int32_t v_q_q;  /**< q-axis voltage [V, QN], limited to +-PAD_VQ_LIMIT_V_Q */
} pad_ctrl_q_output_t;

/**
 * Initialise the state: the counter read now, the shaft position [counts] (the
 * firmware's tracked position, not the raw counter), and an integrator value
 * [V, QN]. The offset is 0 and the fault clear.
 */
void pad_ctrl_q_init(pad_ctrl_q_state_t *state, uint32_t counts, int32_t position_counts,
                     int32_t integrator_q);

/** Alignment, step 1: the output for alignment sample n (as pad_ctrl_align_output). */
void pad_ctrl_q_align_output(uint32_t n, pad_ctrl_q_output_t *out);

/** Alignment, step 2: the shaft is still at electric angle 0; store the offset. */
void pad_ctrl_q_align_finish(pad_ctrl_q_state_t *state);

/** The alignment state machine in QN, as pad_ctrl_align_step (pad_controller.h). */
void pad_ctrl_q_align_start(pad_align_q_state_t *align);
/** A re-alignment after an encoder fault's clear: from the fault reaction's hold (no
    sweep: the rotor is in its detent, and a load stays held). */
void pad_ctrl_q_align_from_hold(const pad_ctrl_q_state_t *state, pad_align_q_state_t *align);
uint16_t pad_ctrl_q_align_step(pad_ctrl_q_state_t *state, pad_align_q_state_t *align,
                               uint32_t counts, pad_ctrl_q_output_t *out);

/**
 * Clear the latched faults; returns the fault word left: 0 after a reference fault (the
 * loop closes again, bumpless), PAD_FAULT_NEEDS_ALIGNMENT after an encoder fault (hold
 * until an alignment re-initialises the state), as pad_ctrl_clear_fault.
 */
uint16_t pad_ctrl_q_clear_fault(pad_ctrl_q_state_t *state);

/**
 * One control period: encoder counter and shaft speed reference [rad/s, QN]
 * in, V_x, V_y, V_q [V, QN] out. The counter may wrap at 32 bits.
 */
void pad_ctrl_q_step(pad_ctrl_q_state_t *state, uint32_t counts, int32_t omega_ref_q,
                     pad_ctrl_q_output_t *out);

/** Sine and cosine in Q30 of a binary angle (2^32 = one turn), as pad_design.controller.sincos_q30. */
void pad_sincos_q30(uint32_t turns, int32_t *sin_out, int32_t *cos_out);

#ifdef __cplusplus
}
#endif

#endif /* PAD_CONTROLLER_Q_H */
