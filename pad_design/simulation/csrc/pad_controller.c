/*
 * pad_controller.c - reference speed controller step of pad-design (float32).
 *
 * GENERATED FILE - DO NOT EDIT (written by pad-design 0.1.0).
 *
 * Each line mirrors pad_design.controller.SpeedController.step (same float32
 * constants from pad_gains.h, same operation order, same clamps). Build with
 * -ffp-contract=off (TI cl2000: --fp_mode=strict). Needs PAD_FIRMWARE_LOOP_HZ
 * defined (see pad_gains.h).
 */
#include <math.h> /* floorf, fabsf */

#include "pad_controller.h"
#include "pad_gains.h"

/* -ffast-math lets the compiler assume no NaN and no infinity, and reorders the float
   arithmetic the bit-exact check relies on. The finiteness check below reads the bits and
   survives it; define PAD_ALLOW_FAST_MATH to build so anyway. */
#if defined(__FAST_MATH__) && !defined(PAD_ALLOW_FAST_MATH)
#error "pad_controller.c: built with -ffast-math (define PAD_ALLOW_FAST_MATH to accept it)"
#endif

/* sincos_f32: two-term pi/2 reduction and Cephes single-precision polynomials */
#define PAD_TWO_OVER_PI 0.636619747f
#define PAD_PIO2_HI 1.57079637f
#define PAD_PIO2_LO (-4.37113883e-08f)
#define PAD_S1 (-0.166666552f)
#define PAD_S2 0.00833216123f
#define PAD_S3 (-0.000195152956f)
#define PAD_C1 0.0416666456f
#define PAD_C2 (-0.00138873165f)
#define PAD_C3 2.44331568e-05f
#define PAD_HALF 0.5f
#define PAD_ONE 1.0f
#define PAD_TAN_3PI_8 2.41421366f
#define PAD_TAN_PI_8 0.414213568f
#define PAD_PIO2_F 1.57079637f
#define PAD_PIO4_F 0.785398185f
#define PAD_AT1 0.0805374458f
#define PAD_AT2 0.138776854f
#define PAD_AT3 0.199777111f
#define PAD_AT4 0.333329499f

/* numpy's maximum/minimum: the second argument when equal (signed zeros match) */
static float pad_maxf(float a, float b) { return (a > b) ? a : b; }
static float pad_minf(float a, float b) { return (a < b) ? a : b; }
static float pad_clampf(float x, float lo, float hi) { return pad_minf(pad_maxf(x, lo), hi); }

/* x is finite: its exponent bits are not all ones (an integer test -ffast-math keeps) */
static int pad_is_finite(float x)
{
    union {
        float f;
        uint32_t u;
    } bits;
    bits.f = x;
    return (bits.u & 0x7F800000UL) != 0x7F800000UL;
}

/* the shaft's count increment from two counter readings: the counter's modulus
   (PAD_COUNTER_MODULUS > 0: it counts 0 .. MODULUS-1) or width (16 or 32 bits, free
   running), times PAD_ENCODER_DIRECTION; no implementation-defined conversion */
static int32_t pad_count_delta(uint32_t now, uint32_t last)
{
    int32_t s;
#if PAD_COUNTER_MODULUS > 0
    uint32_t d = (now >= last) ? (now - last) : (now + (uint32_t)PAD_COUNTER_MODULUS - last);
    s = (d >= ((uint32_t)PAD_COUNTER_MODULUS + 1UL) / 2UL)
            ? (int32_t)d - (int32_t)PAD_COUNTER_MODULUS
            : (int32_t)d;
#elif PAD_COUNTER_BITS == 16
    uint32_t d = (now - last) & 0xFFFFUL;
    s = (d <= 0x7FFFUL) ? (int32_t)d : (int32_t)d - (int32_t)0x10000L;
#else
    uint32_t d = now - last;
    s = (d <= 0x7FFFFFFFUL) ? (int32_t)d : -(int32_t)(~d) - 1;
#endif
    return (PAD_ENCODER_DIRECTION > 0) ? s : -s;
}

/* x mod CPR in [0, CPR) for any int32 x */
static int32_t pad_mod_cpr(int32_t x)
{
    int32_t m = x % PAD_ENCODER_COUNTS_PER_REV;
    return (m < 0) ? (int32_t)(m + PAD_ENCODER_COUNTS_PER_REV) : m;
}

#if PAD_VD_SCHEDULE
#ifdef PAD_VD_SCHEDULE_TABLE_PTR /* gains set at run time (pad-design's simulator core) */
#define pad_vd_table PAD_VD_SCHEDULE_TABLE_PTR
#else
static const float pad_vd_table[PAD_VD_SCHEDULE_SPEED_NODES * PAD_VD_SCHEDULE_VQ_NODES] =
    PAD_VD_SCHEDULE_TABLE_V;
#endif

/* V_d from the schedule: bilinear on the node grid (speed 2^shift counts per sample,
   |V_q| 1/PAD_VD_SCHEDULE_VQ_SCALE volts), the edge value past the last node */
static float pad_vd_schedule(int32_t delta, float v_q)
{
    const int32_t node = (int32_t)1 << PAD_VD_SCHEDULE_SPEED_SHIFT;
    int32_t a = (delta < 0) ? -delta : delta;
    int32_t i_s = a >> PAD_VD_SCHEDULE_SPEED_SHIFT;
    int32_t i_q, base;
    float f_s, x, f_q, lo, hi;
    if (i_s > PAD_VD_SCHEDULE_SPEED_NODES - 2) {
        i_s = PAD_VD_SCHEDULE_SPEED_NODES - 2;
    }
    f_s = pad_minf((float)(a - i_s * node) * (1.0f / (float)node), 1.0f);
    x = fabsf(v_q) * PAD_VD_SCHEDULE_VQ_SCALE;
    i_q = (int32_t)pad_minf(floorf(x), (float)(PAD_VD_SCHEDULE_VQ_NODES - 2));
    f_q = pad_minf(x - (float)i_q, 1.0f);
    base = i_s * PAD_VD_SCHEDULE_VQ_NODES + i_q;
    lo = pad_vd_table[base] + (pad_vd_table[base + 1] - pad_vd_table[base]) * f_q;
    hi = pad_vd_table[base + PAD_VD_SCHEDULE_VQ_NODES] +
         (pad_vd_table[base + PAD_VD_SCHEDULE_VQ_NODES + 1] -
          pad_vd_table[base + PAD_VD_SCHEDULE_VQ_NODES]) *
             f_q;
    return lo + (hi - lo) * f_s;
}
#endif

void pad_sincosf(float angle_rad, float *sin_out, float *cos_out)
{
    float x = angle_rad;
    float n = floorf(x * PAD_TWO_OVER_PI + PAD_HALF);
    float r = (x - n * PAD_PIO2_HI) - n * PAD_PIO2_LO;
    float z = r * r;
    float s = ((PAD_S3 * z + PAD_S2) * z + PAD_S1) * z * r + r;
    float c = ((PAD_C3 * z + PAD_C2) * z + PAD_C1) * z * z - PAD_HALF * z + PAD_ONE;
    uint32_t q = ((uint32_t)(int32_t)n) & 3UL;
    if (q == 0UL) {
        *sin_out = s;
        *cos_out = c;
    } else if (q == 1UL) {
        *sin_out = c;
        *cos_out = -s;
    } else if (q == 2UL) {
        *sin_out = -s;
        *cos_out = -c;
    } else {
        *sin_out = -c;
        *cos_out = s;
    }
}

void pad_ctrl_init(pad_ctrl_state_t *state, uint32_t counts, int32_t position_counts,
                   float integrator_v)
{
    state->integrator_v = integrator_v;
    state->last_counts = counts;
    state->shaft_counts_mod = pad_mod_cpr(position_counts);
    state->offset_counts = 0;
    state->hold_counts = 0;
    state->hold_frac = 0;
    state->hold_rate = 0;
    state->stuck_samples = 0;
    state->stall_samples = 0;
    state->last_delta = PAD_DELTA_UNKNOWN;
    state->fault = 0U;
}

void pad_ctrl_align_output(uint32_t n, pad_ctrl_output_t *out)
{
    /* the open-loop sweep at the amplifier limit, then the hold at electric angle 0 */
    float psi = (n < (uint32_t)PAD_ALIGN_SWEEP_SAMPLES) ? (float)n * PAD_ALIGN_STEP_RAD : 0.0f;
    float s, co;
    pad_sincosf(psi, &s, &co);
    out->v_x_v = PAD_V_LIMIT_V * co;
    out->v_y_v = PAD_V_LIMIT_V * s;
    out->v_q_v = 0.0f;
}

void pad_ctrl_align_finish(pad_ctrl_state_t *state)
{
    state->offset_counts = pad_mod_cpr(-state->shaft_counts_mod);
}

/* arctan(t) for t >= 0, Cephes single-precision (alignment.atan_f32) */
static float pad_atanf(float t)
{
    float y0 = 0.0f, x = t, z;
    if (t > PAD_TAN_3PI_8) {
        y0 = PAD_PIO2_F;
        x = -1.0f / t;
    } else if (t > PAD_TAN_PI_8) {
        y0 = PAD_PIO4_F;
        x = (t - 1.0f) / (t + 1.0f);
    }
    z = x * x;
    return y0 + ((((PAD_AT1 * z - PAD_AT2) * z + PAD_AT3) * z - PAD_AT4) * z * x + x);
}

/* the load angle e1 in shaft counts from the fall-back d (counts) between the rests at the
   limit and at PAD_ALIGN_LOW_V: tan e1 = sin d / (1/r - cos d), rounded half up */
static int32_t pad_load_angle_counts(int32_t d)
{
    float s, co, e1;
    pad_sincosf((float)(d * PAD_GEAR_RATIO) * PAD_ANGLE_SCALE_RAD_PER_COUNT, &s, &co);
    e1 = pad_atanf(fabsf(s) / (PAD_ALIGN_INV_RATIO - co));
    if (s < 0.0f) {
        e1 = -e1;
    }
    return (int32_t)floorf(e1 * PAD_ALIGN_COUNTS_PER_ELECTRIC_RAD + 0.5f);
}

/* the alignment's output: the limit (PAD_ALIGN_LOW_V in the second rest) along the
   base's electric angle plus steps of the sweep's (which 0) or the direction test's angle */
static void pad_align_output(const pad_align_state_t *align, int32_t steps, int which,
                             pad_ctrl_output_t *out)
{
    float psi, s, co, amp, start;
    uint32_t e_counts = ((uint32_t)pad_mod_cpr(align->base) * (uint32_t)PAD_GEAR_RATIO) %
                        (uint32_t)PAD_ENCODER_COUNTS_PER_REV;
    start = (float)e_counts * PAD_ANGLE_SCALE_RAD_PER_COUNT + PAD_ANGLE_OFFSET_RAD;
    psi = (float)steps * ((which != 0) ? PAD_ALIGN_DIRECTION_STEP_RAD : PAD_ALIGN_STEP_RAD);
    pad_sincosf(start + psi, &s, &co);
    amp = (align->phase == PAD_ALIGN_PHASE_SETTLE_LOW) ? PAD_ALIGN_LOW_V : PAD_V_LIMIT_V;
    out->v_x_v = amp * co;
    out->v_y_v = amp * s;
    out->v_q_v = 0.0f;
}

/* The alignment state machine and the fault clear, shared by the float and the
   fixed-point controller (reference.py renders pad, pad_ctrl and the types for each; each
   file defines pad_align_output, pad_load_angle_counts and its helpers first). One source
   for the integer logic that pad_design.controller.alignment mirrors. */
/* x mod CPR into [-CPR/2, CPR/2) for |x| < CPR */
static int32_t pad_signed_mod_cpr(int32_t x)
{
    return pad_mod_cpr(x + PAD_ENCODER_COUNTS_PER_REV / 2) - PAD_ENCODER_COUNTS_PER_REV / 2;
}

void pad_ctrl_align_start(pad_align_state_t *align)
{
    align->phase = PAD_ALIGN_PHASE_SWEEP;
    align->n = 0;
    align->rest = 0;
    align->mark = 0;
    align->base = 0;
}

void pad_ctrl_align_from_hold(const pad_ctrl_state_t *state, pad_align_state_t *align)
{
    /* the rotor sits in the fault reaction's detent: no sweep, the vector stays there */
    align->phase = PAD_ALIGN_PHASE_SETTLE;
    align->n = 0;
    align->rest = 0;
    align->mark = 0;
    align->base = state->hold_counts;
}

uint16_t pad_ctrl_align_step(pad_ctrl_state_t *state, pad_align_state_t *align, uint32_t counts,
                             pad_ctrl_output_t *out)
{
    int32_t delta, m, e1;
    int32_t steps = 0;
    int which = 0; /* 0: the sweep's angle step, 1: the direction test's */
    uint16_t status = PAD_ALIGN_RUNNING;
    int at_rest;

    /* the tracked position, as in pad_ctrl_step */
    delta = pad_count_delta(counts, state->last_counts);
    state->last_counts = counts;
    state->last_delta = delta;
    m = state->shaft_counts_mod + pad_mod_cpr(delta);
    if (m >= PAD_ENCODER_COUNTS_PER_REV) {
        m -= PAD_ENCODER_COUNTS_PER_REV;
    }
    state->shaft_counts_mod = m;

    /* this sample's vector, from the phase as it stands */
    if (align->phase == PAD_ALIGN_PHASE_SWEEP) {
        steps = align->n;
    } else if (align->phase == PAD_ALIGN_PHASE_MOVE) {
        steps = (align->n < PAD_ALIGN_DIRECTION_SAMPLES) ? align->n : PAD_ALIGN_DIRECTION_SAMPLES;
        which = 1;
    } else if (align->phase == PAD_ALIGN_PHASE_FAILED_AT_TEST) {
        steps = PAD_ALIGN_DIRECTION_SAMPLES;
        which = 1;
    }
    if (align->phase == PAD_ALIGN_PHASE_FAILED_AT_ZERO ||
        align->phase == PAD_ALIGN_PHASE_FAILED_AT_TEST) {
        status = PAD_ALIGN_FAILED;
    } else if (align->phase == PAD_ALIGN_PHASE_DONE) {
        status = PAD_ALIGN_DONE;
    }
    pad_align_output(align, steps, which, out);

    /* the phase's next state */
    if (align->phase == PAD_ALIGN_PHASE_SWEEP) {
        if (align->n + 1 >= PAD_ALIGN_SWEEP_SAMPLES) {
            align->phase = PAD_ALIGN_PHASE_SETTLE;
            align->n = 0;
            align->rest = 0;
        } else {
            align->n += 1;
        }
    } else if (align->phase == PAD_ALIGN_PHASE_SETTLE ||
               align->phase == PAD_ALIGN_PHASE_SETTLE_LOW) {
        align->rest = (delta == 0) ? align->rest + 1 : 0;
        if (align->phase == PAD_ALIGN_PHASE_SETTLE_LOW && align->rest >= PAD_ALIGN_REST_SAMPLES) {
            /* the second rest: the rotor, the load angle e1 behind the vector, is zero */
            e1 = pad_load_angle_counts(pad_signed_mod_cpr(align->mark - state->shaft_counts_mod));
            state->offset_counts = pad_mod_cpr(align->base - align->mark - e1);
            align->phase = PAD_ALIGN_PHASE_MOVE;
            align->n = 0;
            align->rest = 0;
        } else if (align->rest >= PAD_ALIGN_REST_SAMPLES) { /* at rest: marked */
            align->mark = state->shaft_counts_mod;
            align->phase = PAD_ALIGN_PHASE_SETTLE_LOW;
            align->n = 0;
            align->rest = 0;
        } else if (align->n + 1 >= PAD_ALIGN_TIMEOUT_SAMPLES) {
            state->fault |= (uint16_t)PAD_FAULT_ALIGNMENT;
            align->phase = PAD_ALIGN_PHASE_FAILED_AT_ZERO;
            align->n = 0;
            align->rest = 0;
            status = PAD_ALIGN_FAILED;
        } else {
            align->n += 1;
        }
    } else if (align->phase == PAD_ALIGN_PHASE_MOVE) {
        at_rest = 0;
        if (align->n >= PAD_ALIGN_DIRECTION_SAMPLES) {
            align->rest = (delta == 0) ? align->rest + 1 : 0;
            at_rest = align->rest >= PAD_ALIGN_REST_SAMPLES;
        }
        if (at_rest) { /* the quarter turn must have moved the counter forward */
            if (2 * pad_signed_mod_cpr(state->shaft_counts_mod - align->mark) >=
                PAD_ALIGN_DIRECTION_COUNTS) {
                state->fault = 0U;
                state->integrator_v = 0.0f;
                state->stuck_samples = 0;
                state->stall_samples = 0;
                align->phase = PAD_ALIGN_PHASE_DONE;
                status = PAD_ALIGN_DONE;
            } else {
                state->fault |= (uint16_t)PAD_FAULT_DIRECTION;
                align->phase = PAD_ALIGN_PHASE_FAILED_AT_TEST;
                status = PAD_ALIGN_FAILED;
            }
            align->n = 0;
            align->rest = 0;
        } else if (align->n + 1 >= PAD_ALIGN_DIRECTION_SAMPLES + PAD_ALIGN_TIMEOUT_SAMPLES) {
            state->fault |= (uint16_t)PAD_FAULT_ALIGNMENT;
            align->phase = PAD_ALIGN_PHASE_FAILED_AT_TEST;
            align->n = 0;
            align->rest = 0;
            status = PAD_ALIGN_FAILED;
        } else {
            align->n += 1;
        }
    }
    return status;
}

uint16_t pad_ctrl_clear_fault(pad_ctrl_state_t *state)
{
    if (state->fault != 0U && state->hold_rate != 0) {
        return state->fault; /* the reaction's stop still turns the vector: not at rest */
    }
    /* the angle was tracked throughout; after an encoder fault it is not trusted */
    state->fault = ((state->fault & (PAD_FAULT_ENCODER | PAD_FAULT_NEEDS_ALIGNMENT)) != 0U)
                       ? (uint16_t)PAD_FAULT_NEEDS_ALIGNMENT
                       : (uint16_t)0U;
    state->stuck_samples = 0;
    state->stall_samples = 0;
    return state->fault;
}

/* The fault checks of one sample and the reaction's stop, shared by the float and the
   fixed-point step (reference.py renders pad and the state type for each): the rules of
   pad_design.controller.float_step.fault_f32 and hold_update, in the same order. */

/* this sample's checks on the increment delta: the jump (the rate, its change), the stuck
   and the stall counts (push: the loop pushes and the reference asks for motion;
   forward: the reference is positive), ref_bad the caller's reference check; the bits
   latch, and a first fault starts the reaction at the last trusted sample */
static void pad_fault_checks(pad_ctrl_state_t *state, int32_t delta, int ref_bad, int push, int forward)
{
    uint16_t bits = 0U;
    int32_t prev_delta, rate, m;
    int64_t change = (int64_t)delta - (int64_t)state->last_delta;
    change = (change < 0) ? -change : change;
    if (delta > PAD_MAX_DELTA_COUNTS || delta < -PAD_MAX_DELTA_COUNTS ||
        (state->last_delta != PAD_DELTA_UNKNOWN && change > PAD_MAX_DELTA_CHANGE_COUNTS)) {
        bits |= (uint16_t)PAD_FAULT_ENCODER_JUMP;
    }
    prev_delta = state->last_delta;
    state->last_delta = delta;
    if (ref_bad) {
        bits |= (uint16_t)PAD_FAULT_REFERENCE;
    }
    if (push && delta == 0) { /* no count */
        if (state->stuck_samples < PAD_STUCK_SAMPLES) {
            state->stuck_samples += 1;
        }
    } else {
        state->stuck_samples = 0;
    }
    if (state->stuck_samples >= PAD_STUCK_SAMPLES) {
        bits |= (uint16_t)PAD_FAULT_ENCODER_STUCK;
    }
    if (push && (forward ? (delta <= 0) : (delta >= 0))) { /* no count forward */
        if (state->stall_samples < PAD_STALL_SAMPLES) {
            state->stall_samples += 1;
        }
    } else {
        state->stall_samples = 0;
    }
    if (state->stall_samples >= PAD_STALL_SAMPLES) {
        bits |= (uint16_t)PAD_FAULT_STALL;
    }
    if (state->fault == 0U && bits != 0U) {
        /* the reaction starts at the last trusted sample: its position and count rate */
        m = state->shaft_counts_mod + state->offset_counts;
        state->hold_counts = (m >= PAD_ENCODER_COUNTS_PER_REV) ? m - PAD_ENCODER_COUNTS_PER_REV : m;
        state->hold_frac = 0;
        rate = (prev_delta == PAD_DELTA_UNKNOWN) ? 0
               : (prev_delta > PAD_MAX_DELTA_COUNTS) ? PAD_MAX_DELTA_COUNTS
               : (prev_delta < -PAD_MAX_DELTA_COUNTS) ? -PAD_MAX_DELTA_COUNTS : prev_delta;
        if (bits != (uint16_t)PAD_FAULT_REFERENCE) {
            /* a reference fault alone keeps the last good reference's rate: its stop
               starts there, the loop closed on it */
            state->hold_rate = rate * 65536;
        }
    }
    state->fault |= bits;
}

/* the reaction's vector, one sample on: its rate brought to 0 by PAD_FAULT_STOP_DECEL_Q16
   (the PAD follows it: the shaft is stopped, then held as by a detent); returns the
   electric counts of its angle */
static uint32_t pad_hold_advance(pad_ctrl_state_t *state)
{
    int64_t acc, whole;
    if (state->hold_rate > 0) {
        state->hold_rate = (state->hold_rate > PAD_FAULT_STOP_DECEL_Q16)
                               ? state->hold_rate - PAD_FAULT_STOP_DECEL_Q16 : 0;
    } else {
        state->hold_rate = (state->hold_rate < -PAD_FAULT_STOP_DECEL_Q16)
                               ? state->hold_rate + PAD_FAULT_STOP_DECEL_Q16 : 0;
    }
    acc = (int64_t)state->hold_frac + state->hold_rate;
    whole = acc / 65536; /* floor division: C rounds towards zero */
    acc -= whole * 65536;
    if (acc < 0) {
        acc += 65536;
        whole -= 1;
    }
    state->hold_frac = (int32_t)acc;
    state->hold_counts = pad_mod_cpr(state->hold_counts + (int32_t)whole);
    return ((uint32_t)state->hold_counts * (uint32_t)PAD_GEAR_RATIO) %
           (uint32_t)PAD_ENCODER_COUNTS_PER_REV;
}

/* a reference fault's stop (the counter trusted, the loop closed on it): the rate brought
   to 0 as the open-loop stop's, the hold kept on the tracked position, where an encoder
   fault's stop would start */
static void pad_ramp_advance(pad_ctrl_state_t *state)
{
    int32_t m;
    (void)pad_hold_advance(state);
    m = state->shaft_counts_mod + state->offset_counts;
    state->hold_counts = (m >= PAD_ENCODER_COUNTS_PER_REV) ? m - PAD_ENCODER_COUNTS_PER_REV : m;
    state->hold_frac = 0;
}

void pad_ctrl_step(pad_ctrl_state_t *state, uint32_t counts, float omega_ref_rad_s,
                   pad_ctrl_output_t *out)
{
    const float lim = PAD_VQ_LIMIT_V;
    const float vlim = PAD_V_LIMIT_V;
    float v_d = PAD_VD_V;
    int32_t delta;
    int32_t m;
    uint32_t e_counts;
    float omega_meas, ref, err, p, integ, v_q, angle, adv, s, co, v_x, v_y;

    /* 1. speed from counts: backward difference, wrap-safe; the position is tracked
       through every increment, faulted or not. A jump beyond the verified top speed, a
       non-finite reference or a stuck counter latches a fault bit */
    delta = pad_count_delta(counts, state->last_counts);
    state->last_counts = counts;
    pad_fault_checks(state, delta, !pad_is_finite(omega_ref_rad_s),
                     fabsf(state->integrator_v) > PAD_STUCK_VQ_V &&
                         fabsf(omega_ref_rad_s) >= PAD_STUCK_REF_MIN_RAD_S,
                     omega_ref_rad_s > 0);
    m = pad_mod_cpr(delta);
    m = state->shaft_counts_mod + m; /* both in [0, CPR): no overflow */
    if (m >= PAD_ENCODER_COUNTS_PER_REV) {
        m -= PAD_ENCODER_COUNTS_PER_REV;
    }
    state->shaft_counts_mod = m;
    if (state->fault == (uint16_t)PAD_FAULT_REFERENCE) {
        /* a reference fault leaves the counter trusted: the loop stays closed on the
           stop's ramp (damped), the hold follows the shaft (an encoder fault's start) */
        pad_ramp_advance(state);
        omega_ref_rad_s =
            ((float)state->hold_rate * PAD_SPEED_SCALE_RAD_S_PER_COUNT) * (1.0f / 65536.0f);
    } else if (state->fault != 0U) {
        /* the reaction: the vector turns on in open loop from the last trusted position,
           its rate brought to 0 by PAD_FAULT_STOP_DECEL_Q16 a sample (the PAD follows it:
           the shaft is stopped, then held as by a detent), V_d = the hold voltage along
           it and V_q = 0 (a hold voltage of 0: every output 0) */
        e_counts = pad_hold_advance(state);
        pad_sincosf((float)e_counts * PAD_ANGLE_SCALE_RAD_PER_COUNT + PAD_ANGLE_OFFSET_RAD, &s,
                    &co);
        out->v_x_v = pad_clampf(co * PAD_FAULT_HOLD_V, -vlim, vlim);
        out->v_y_v = pad_clampf(s * PAD_FAULT_HOLD_V, -vlim, vlim);
        out->v_q_v = 0.0f;
        return;
    }
    omega_meas = (float)delta * PAD_SPEED_SCALE_RAD_S_PER_COUNT;

    /* 2. speed law with clamping anti-windup; the reference clamped to the verified range */
    ref = pad_clampf(omega_ref_rad_s, -PAD_OMEGA_REF_MAX_RAD_S, PAD_OMEGA_REF_MAX_RAD_S);
    if (state->fault == 0U) {
        /* the reference's count rate x 2^16: where a reference fault's stop starts */
        state->hold_rate = (int32_t)(ref * (65536.0f / PAD_SPEED_SCALE_RAD_S_PER_COUNT));
    }
    err = ref - omega_meas;
    p = PAD_KP_V_S_PER_RAD * err;
    integ = state->integrator_v + PAD_KI_TS_V_S_PER_RAD * err;
    integ = pad_clampf(integ, -lim - p, lim - p);
    integ = pad_clampf(integ, -lim, lim); /* the integrator itself bounded */
    state->integrator_v = integ;
    v_q = p + integ;
    v_q = pad_clampf(v_q, -lim, lim);
#if PAD_VD_SCHEDULE
    v_d = pad_vd_schedule(delta, v_q); /* 2b. V_d for this speed and torque demand */
#endif

    /* 3. electric angle alpha = k*theta mod 2*pi in integers, then the advance */
    m = state->shaft_counts_mod;
    m = m + state->offset_counts; /* the alignment's electric offset, both in [0, CPR) */
    if (m >= PAD_ENCODER_COUNTS_PER_REV) {
        m -= PAD_ENCODER_COUNTS_PER_REV;
    }
    e_counts = ((uint32_t)m * (uint32_t)PAD_GEAR_RATIO) % (uint32_t)PAD_ENCODER_COUNTS_PER_REV;
    angle = (float)e_counts * PAD_ANGLE_SCALE_RAD_PER_COUNT;
    adv = omega_meas * PAD_ANGLE_ADVANCE_S;
    adv = pad_clampf(adv, -PAD_ANGLE_ADVANCE_LIMIT_RAD, PAD_ANGLE_ADVANCE_LIMIT_RAD);
    angle = angle + adv;
    angle = angle + PAD_ANGLE_OFFSET_RAD; /* the middle of the count */

    /* 4. inverse transform (12) (corrected) and the per-channel limit */
    pad_sincosf(angle, &s, &co);
    v_x = co * v_d - s * v_q;
    v_y = s * v_d + co * v_q;
    out->v_x_v = pad_clampf(v_x, -vlim, vlim);
    out->v_y_v = pad_clampf(v_y, -vlim, vlim);
    out->v_q_v = v_q;
}
