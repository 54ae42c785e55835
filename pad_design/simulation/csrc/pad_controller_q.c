/*
 * pad_controller_q.c - reference speed controller step of pad-design (fixed point).
 *
 * GENERATED FILE - DO NOT EDIT (written by pad-design 0.1.0).
 *
 * Each line mirrors pad_design.controller.FixedPointController.step (same
 * integer constants from a --format qN pad_gains.h, same operation order, same
 * rounding and clamps). Integers only: no float, no plain int (16 bits on the
 * C28x), no right shift of a negative value (implementation-defined in C99).
 * Needs PAD_FIRMWARE_LOOP_HZ and PAD_FIRMWARE_Q_BITS defined (see pad_gains.h).
 */
#include "pad_controller_q.h"
#include "pad_gains.h"

#if !defined(PAD_GAINS_Q_BITS)
#error "pad_controller_q.c needs a fixed-point pad_gains.h (pad-design tune --format qN)"
#endif

/* sincos_q30: the sincos_f32 polynomial in Q30, 2*pi in Q28 */
#define PAD_Q30_S1 (-178956848L)
#define PAD_Q30_S2 8946590L
#define PAD_Q30_S3 (-209544L)
#define PAD_Q30_C1 44739220L
#define PAD_Q30_C2 (-1491139L)
#define PAD_Q30_C3 26235L
#define PAD_Q28_TWO_PI 1686629713L
#define PAD_CORDIC_STEPS 24
#define PAD_ATAN_TURNS_Q32 { 536870912LL, 316933406LL, 167458907LL, 85004756LL, 42667331LL, 21354465LL, 10679838LL, 5340245LL, 2670163LL, 1335087LL, 667544LL, 333772LL, 166886LL, 83443LL, 41722LL, 20861LL, 10430LL, 5215LL, 2608LL, 1304LL, 652LL, 326LL, 163LL, 81LL }

#define PAD_Q30_ONE ((int64_t)1 << 30)

/* floor((x + 2^(s-1)) / 2^s): divide by 2^s rounding half up, for 1 <= s <= 62 */
static int64_t pad_q_round_shift(int64_t x, int32_t s)
{
    int64_t y = x + ((int64_t)1 << (s - 1));
    if (y >= 0) {
        return y >> s;
    }
    return -((-y + ((int64_t)1 << s) - 1) >> s);
}

static int64_t pad_q_clamp(int64_t x, int64_t lo, int64_t hi)
{
    int64_t y = (x > lo) ? x : lo;
    return (y < hi) ? y : hi;
}

static int64_t pad_q_abs64(int64_t x) { return (x < 0) ? -x : x; }

static int32_t pad_q_sat32(int64_t x)
{
    return (int32_t)pad_q_clamp(x, -(int64_t)0x7FFFFFFF - 1, (int64_t)0x7FFFFFFF);
}

/* the shaft's count increment from two counter readings: the counter's modulus
   (PAD_COUNTER_MODULUS > 0: it counts 0 .. MODULUS-1) or width (16 or 32 bits, free
   running), times PAD_ENCODER_DIRECTION; no implementation-defined conversion */
static int32_t pad_q_count_delta(uint32_t now, uint32_t last)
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

#if PAD_VD_SCHEDULE
#ifdef PAD_VD_SCHEDULE_TABLE_Q_PTR /* gains set at run time (pad-design's simulator core) */
#define pad_vd_table_q PAD_VD_SCHEDULE_TABLE_Q_PTR
#else
static const int32_t pad_vd_table_q[PAD_VD_SCHEDULE_SPEED_NODES * PAD_VD_SCHEDULE_VQ_NODES] =
    PAD_VD_SCHEDULE_TABLE_V_Q;
#endif

/* V_d in QN from the schedule: bilinear on the node grid (speed 2^shift counts per sample,
   |V_q| 2^PAD_VD_SCHEDULE_VQ_SHIFT_Q LSB), the fractions brought back by rounding shifts */
static int64_t pad_q_vd_schedule(int32_t delta, int64_t v_q)
{
    const int32_t s = PAD_VD_SCHEDULE_SPEED_SHIFT;
    const int32_t sq = PAD_VD_SCHEDULE_VQ_SHIFT_Q;
    int64_t a = (delta < 0) ? -(int64_t)delta : (int64_t)delta;
    int64_t b = (v_q < 0) ? -v_q : v_q;
    int64_t i_s = a >> s;
    int64_t i_q = b >> sq;
    int64_t r_s, r_q, base, lo, hi, d;
    if (i_s > PAD_VD_SCHEDULE_SPEED_NODES - 2) {
        i_s = PAD_VD_SCHEDULE_SPEED_NODES - 2;
    }
    if (i_q > PAD_VD_SCHEDULE_VQ_NODES - 2) {
        i_q = PAD_VD_SCHEDULE_VQ_NODES - 2;
    }
    r_s = pad_q_clamp(a - (i_s << s), 0, (int64_t)1 << s);
    r_q = pad_q_clamp(b - (i_q << sq), 0, (int64_t)1 << sq);
    base = i_s * PAD_VD_SCHEDULE_VQ_NODES + i_q;
    lo = (int64_t)pad_vd_table_q[base] +
         pad_q_round_shift(((int64_t)pad_vd_table_q[base + 1] - pad_vd_table_q[base]) * r_q, sq);
    hi = (int64_t)pad_vd_table_q[base + PAD_VD_SCHEDULE_VQ_NODES] +
         pad_q_round_shift(((int64_t)pad_vd_table_q[base + PAD_VD_SCHEDULE_VQ_NODES + 1] -
                            pad_vd_table_q[base + PAD_VD_SCHEDULE_VQ_NODES]) *
                               r_q,
                           sq);
    d = (hi - lo) * r_s;
    return lo + ((s == 0) ? d : pad_q_round_shift(d, s));
}
#endif

/* x mod CPR in [0, CPR) for any int32 x */
static int32_t pad_q_mod_cpr(int32_t x)
{
    int32_t m = x % PAD_ENCODER_COUNTS_PER_REV;
    return (m < 0) ? (int32_t)(m + PAD_ENCODER_COUNTS_PER_REV) : m;
}

void pad_sincos_q30(uint32_t turns, int32_t *sin_out, int32_t *cos_out)
{
    uint32_t u = turns + 0x20000000UL; /* + 1/8 turn: quadrant = floor(4*turns + 1/2) */
    uint32_t q = u >> 30;
    int64_t r32 = (int64_t)(u & 0x3FFFFFFFUL) - (int64_t)0x20000000L; /* [-1/8, 1/8) turn */
    int64_t r = pad_q_round_shift(r32 * PAD_Q28_TWO_PI, 30);          /* Q30 rad */
    int64_t z = pad_q_round_shift(r * r, 30);
    int64_t t, s, c;

    t = pad_q_round_shift(PAD_Q30_S3 * z, 30) + PAD_Q30_S2;
    t = pad_q_round_shift(t * z, 30) + PAD_Q30_S1;
    t = pad_q_round_shift(t * z, 30);
    s = pad_q_round_shift(t * r, 30) + r;
    t = pad_q_round_shift(PAD_Q30_C3 * z, 30) + PAD_Q30_C2;
    t = pad_q_round_shift(t * z, 30) + PAD_Q30_C1;
    t = pad_q_round_shift(t * z, 30);
    t = pad_q_round_shift(t * z, 30);
    c = t - pad_q_round_shift(z, 1) + PAD_Q30_ONE;
    if (q == 0UL) {
        *sin_out = (int32_t)s;
        *cos_out = (int32_t)c;
    } else if (q == 1UL) {
        *sin_out = (int32_t)c;
        *cos_out = (int32_t)-s;
    } else if (q == 2UL) {
        *sin_out = (int32_t)-s;
        *cos_out = (int32_t)-c;
    } else {
        *sin_out = (int32_t)-c;
        *cos_out = (int32_t)s;
    }
}

void pad_ctrl_q_init(pad_ctrl_q_state_t *state, uint32_t counts, int32_t position_counts,
                     int32_t integrator_q)
{
    state->integrator_q = integrator_q;
    state->last_counts = counts;
    state->shaft_counts_mod = pad_q_mod_cpr(position_counts);
    state->offset_counts = 0;
    state->hold_counts = 0;
    state->hold_frac = 0;
    state->hold_rate = 0;
    state->stuck_samples = 0;
    state->stall_samples = 0;
    state->last_delta = PAD_DELTA_UNKNOWN;
    state->fault = 0U;
}

void pad_ctrl_q_align_output(uint32_t n, pad_ctrl_q_output_t *out)
{
    /* the open-loop sweep at the amplifier limit (binary angle, wraps), then angle 0 */
    uint32_t turns = (n < (uint32_t)PAD_ALIGN_SWEEP_SAMPLES) ? n * PAD_ALIGN_STEP_TURNS : 0UL;
    int32_t s, co;
    pad_sincos_q30(turns, &s, &co);
    out->v_x_q = (int32_t)pad_q_round_shift((int64_t)co * PAD_V_LIMIT_V_Q, 30);
    out->v_y_q = (int32_t)pad_q_round_shift((int64_t)s * PAD_V_LIMIT_V_Q, 30);
    out->v_q_q = 0;
}

void pad_ctrl_q_align_finish(pad_ctrl_q_state_t *state)
{
    state->offset_counts = pad_q_mod_cpr(-state->shaft_counts_mod);
}

/* the binary angle (2^32 = one turn) of a = 2*e + k + adv half counts of 2*pi/(2*CPR) */
static uint32_t pad_q_turns(int64_t a)
{
    const int64_t cpr = PAD_ENCODER_COUNTS_PER_REV;
    a %= 2 * cpr;
    if (a < 0) {
        a += 2 * cpr;
    }
    /* round(a * 2^32 / (2 CPR)); 2^32 wraps to 0 */
    return (uint32_t)((((uint64_t)a << 32) + (uint64_t)cpr) / (uint64_t)(2 * cpr));
}

/* floor(v / 2^s) (the shift of a negative value is not portable C) */
static int64_t pad_q_floor_shift(int64_t v, int s)
{
    return (v >= 0) ? (v >> s) : -((-v + ((int64_t)1 << s) - 1) >> s);
}

/* floor(a / b) for b > 0 */
static int64_t pad_q_floor_div(int64_t a, int64_t b)
{
    int64_t q = a / b;
    return (a % b != 0 && a < 0) ? q - 1 : q;
}

static const int64_t pad_atan_turns_q32[PAD_CORDIC_STEPS] = PAD_ATAN_TURNS_Q32;

/* atan2(y, x), x > 0, as a signed binary angle (2^32 = one turn), by CORDIC */
static int64_t pad_q_atan2_turns(int64_t y, int64_t x)
{
    int64_t ang = 0, xs, ys;
    int i;
    for (i = 0; i < PAD_CORDIC_STEPS; i++) {
        xs = pad_q_floor_shift(x, i);
        ys = pad_q_floor_shift(y, i);
        if (y >= 0) {
            x += ys;
            y -= xs;
            ang += pad_atan_turns_q32[i];
        } else {
            x -= ys;
            y += xs;
            ang -= pad_atan_turns_q32[i];
        }
    }
    return ang;
}

/* the load angle e1 in shaft counts from the fall-back d (counts), as the float step's:
   the Q30 sine and cosine of d, the CORDIC arctangent, turns*CPR/(k*2^32) rounded */
static int32_t pad_q_load_angle_counts(int32_t d)
{
    int32_t s, co;
    uint32_t e_counts = ((uint32_t)pad_q_mod_cpr(d) * (uint32_t)PAD_GEAR_RATIO) %
                        (uint32_t)PAD_ENCODER_COUNTS_PER_REV;
    int64_t e1, den;
    pad_sincos_q30(pad_q_turns(2 * (int64_t)e_counts), &s, &co);
    e1 = pad_q_atan2_turns(s, (int64_t)PAD_ALIGN_INV_RATIO_Q30 - co);
    den = (int64_t)PAD_GEAR_RATIO << 32;
    return (int32_t)pad_q_floor_div(2 * e1 * PAD_ENCODER_COUNTS_PER_REV + den, 2 * den);
}

/* the alignment's output in QN, as pad_align_output in pad_controller.c */
static void pad_q_align_output(const pad_align_q_state_t *align, int32_t steps, int which,
                               pad_ctrl_q_output_t *out)
{
    uint32_t turns, e_counts;
    int32_t s, co;
    int64_t amp;
    e_counts = ((uint32_t)pad_q_mod_cpr(align->base) * (uint32_t)PAD_GEAR_RATIO) %
               (uint32_t)PAD_ENCODER_COUNTS_PER_REV;
    turns = pad_q_turns(2 * (int64_t)e_counts + PAD_GEAR_RATIO) +
            (uint32_t)steps *
                ((which != 0) ? (uint32_t)PAD_ALIGN_DIRECTION_STEP_TURNS : (uint32_t)PAD_ALIGN_STEP_TURNS);
    pad_sincos_q30(turns, &s, &co);
    amp = (align->phase == PAD_ALIGN_PHASE_SETTLE_LOW) ? PAD_ALIGN_LOW_V_Q : PAD_V_LIMIT_V_Q;
    out->v_x_q = (int32_t)pad_q_round_shift((int64_t)co * amp, 30);
    out->v_y_q = (int32_t)pad_q_round_shift((int64_t)s * amp, 30);
    out->v_q_q = 0;
}

/* The alignment state machine and the fault clear, shared by the float and the
   fixed-point controller (reference.py renders pad_q, pad_ctrl_q and the types for each; each
   file defines pad_q_align_output, pad_q_load_angle_counts and its helpers first). One source
   for the integer logic that pad_design.controller.alignment mirrors. */
/* x mod CPR into [-CPR/2, CPR/2) for |x| < CPR */
static int32_t pad_q_signed_mod_cpr(int32_t x)
{
    return pad_q_mod_cpr(x + PAD_ENCODER_COUNTS_PER_REV / 2) - PAD_ENCODER_COUNTS_PER_REV / 2;
}

void pad_ctrl_q_align_start(pad_align_q_state_t *align)
{
    align->phase = PAD_ALIGN_PHASE_SWEEP;
    align->n = 0;
    align->rest = 0;
    align->mark = 0;
    align->base = 0;
}

void pad_ctrl_q_align_from_hold(const pad_ctrl_q_state_t *state, pad_align_q_state_t *align)
{
    /* the rotor sits in the fault reaction's detent: no sweep, the vector stays there */
    align->phase = PAD_ALIGN_PHASE_SETTLE;
    align->n = 0;
    align->rest = 0;
    align->mark = 0;
    align->base = state->hold_counts;
}

uint16_t pad_ctrl_q_align_step(pad_ctrl_q_state_t *state, pad_align_q_state_t *align, uint32_t counts,
                             pad_ctrl_q_output_t *out)
{
    int32_t delta, m, e1;
    int32_t steps = 0;
    int which = 0; /* 0: the sweep's angle step, 1: the direction test's */
    uint16_t status = PAD_ALIGN_RUNNING;
    int at_rest;

    /* the tracked position, as in pad_ctrl_q_step */
    delta = pad_q_count_delta(counts, state->last_counts);
    state->last_counts = counts;
    state->last_delta = delta;
    m = state->shaft_counts_mod + pad_q_mod_cpr(delta);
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
    pad_q_align_output(align, steps, which, out);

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
            e1 = pad_q_load_angle_counts(pad_q_signed_mod_cpr(align->mark - state->shaft_counts_mod));
            state->offset_counts = pad_q_mod_cpr(align->base - align->mark - e1);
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
            if (2 * pad_q_signed_mod_cpr(state->shaft_counts_mod - align->mark) >=
                PAD_ALIGN_DIRECTION_COUNTS) {
                state->fault = 0U;
                state->integrator_q = 0;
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

uint16_t pad_ctrl_q_clear_fault(pad_ctrl_q_state_t *state)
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
   fixed-point step (reference.py renders pad_q and the state type for each): the rules of
   pad_design.controller.float_step.fault_f32 and hold_update, in the same order. */

/* this sample's checks on the increment delta: the jump (the rate, its change), the stuck
   and the stall counts (push: the loop pushes and the reference asks for motion;
   forward: the reference is positive), ref_bad the caller's reference check; the bits
   latch, and a first fault starts the reaction at the last trusted sample */
static void pad_q_fault_checks(pad_ctrl_q_state_t *state, int32_t delta, int ref_bad, int push, int forward)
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
static uint32_t pad_q_hold_advance(pad_ctrl_q_state_t *state)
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
    state->hold_counts = pad_q_mod_cpr(state->hold_counts + (int32_t)whole);
    return ((uint32_t)state->hold_counts * (uint32_t)PAD_GEAR_RATIO) %
           (uint32_t)PAD_ENCODER_COUNTS_PER_REV;
}

/* a reference fault's stop (the counter trusted, the loop closed on it): the rate brought
   to 0 as the open-loop stop's, the hold kept on the tracked position, where an encoder
   fault's stop would start */
static void pad_q_ramp_advance(pad_ctrl_q_state_t *state)
{
    int32_t m;
    (void)pad_q_hold_advance(state);
    m = state->shaft_counts_mod + state->offset_counts;
    state->hold_counts = (m >= PAD_ENCODER_COUNTS_PER_REV) ? m - PAD_ENCODER_COUNTS_PER_REV : m;
    state->hold_frac = 0;
}

void pad_ctrl_q_step(pad_ctrl_q_state_t *state, uint32_t counts, int32_t omega_ref_q,
                     pad_ctrl_q_output_t *out)
{
    const int64_t lim = PAD_VQ_LIMIT_V_Q;
    const int64_t vlim = PAD_V_LIMIT_V_Q;
    int64_t v_d = PAD_VD_V_Q;
    const int64_t i32_min = -(int64_t)0x7FFFFFFF - 1;
    const int64_t i32_max = (int64_t)0x7FFFFFFF;
    int32_t delta, m, err, p, s, co;
    uint32_t e_counts, turns;
    int64_t integ, v_q, a, v_x, v_y, ref;

    /* 1. speed error from counts: backward difference, wrap-safe; QN rad/s. The position
       is tracked through every increment, faulted or not. A jump beyond the verified top
       speed, a saturated reference (the float-to-QN conversion of NaN, +-inf or a value
       out of range) or a stuck counter latches a fault bit */
    delta = pad_q_count_delta(counts, state->last_counts);
    state->last_counts = counts;
    pad_q_fault_checks(state, delta,
                       (int64_t)omega_ref_q <= i32_min || (int64_t)omega_ref_q >= i32_max,
                       pad_q_abs64(state->integrator_q) > PAD_STUCK_VQ_V_Q &&
                           pad_q_abs64(omega_ref_q) >= PAD_STUCK_REF_MIN_RAD_S_Q,
                       omega_ref_q > 0);
    m = pad_q_mod_cpr(delta);
    m = state->shaft_counts_mod + m; /* both in [0, CPR): no overflow */
    if (m >= PAD_ENCODER_COUNTS_PER_REV) {
        m -= PAD_ENCODER_COUNTS_PER_REV;
    }
    state->shaft_counts_mod = m;
    ref = omega_ref_q;
    if (state->fault == (uint16_t)PAD_FAULT_REFERENCE) {
        /* a reference fault leaves the counter trusted: the loop stays closed on the
           stop's ramp (damped), the hold follows the shaft (an encoder fault's start) */
        pad_q_ramp_advance(state);
        ref = pad_q_round_shift((int64_t)state->hold_rate * PAD_SPEED_SCALE_RAD_S_PER_COUNT_Q, 16);
    } else if (state->fault != 0U) {
        /* the reaction: the vector turns on in open loop from the last trusted position,
           its rate brought to 0 by PAD_FAULT_STOP_DECEL_Q16 a sample (the PAD follows it:
           the shaft is stopped, then held as by a detent), V_d = the hold voltage along
           it and V_q = 0 (a hold voltage of 0: every output 0) */
        e_counts = pad_q_hold_advance(state);
        pad_sincos_q30(pad_q_turns(2 * (int64_t)e_counts + PAD_GEAR_RATIO), &s, &co);
        out->v_x_q = (int32_t)pad_q_clamp(
            pad_q_round_shift((int64_t)co * PAD_FAULT_HOLD_V_Q, 30), -vlim, vlim);
        out->v_y_q = (int32_t)pad_q_clamp(
            pad_q_round_shift((int64_t)s * PAD_FAULT_HOLD_V_Q, 30), -vlim, vlim);
        out->v_q_q = 0;
        return;
    }
    ref = pad_q_clamp(ref, -(int64_t)PAD_OMEGA_REF_MAX_RAD_S_Q,
                      (int64_t)PAD_OMEGA_REF_MAX_RAD_S_Q); /* the verified range */
    if (state->fault == 0U) {
        /* the reference's count rate x 2^16: where a reference fault's stop starts */
        state->hold_rate = (int32_t)((ref * 65536) / PAD_SPEED_SCALE_RAD_S_PER_COUNT_Q);
    }
    err = pad_q_sat32(ref - (int64_t)delta * PAD_SPEED_SCALE_RAD_S_PER_COUNT_Q);

    /* 2. speed law with clamping anti-windup; QN V */
    p = pad_q_sat32(pad_q_round_shift((int64_t)PAD_KP_V_S_PER_RAD_Q * err, PAD_GAINS_Q_BITS));
    integ = (int64_t)state->integrator_q +
            pad_q_round_shift((int64_t)PAD_KI_TS_V_S_PER_RAD_Q * err, PAD_GAINS_Q_BITS);
    integ = pad_q_clamp(integ, pad_q_clamp(-lim - p, i32_min, i32_max),
                        pad_q_clamp(lim - p, i32_min, i32_max));
    integ = pad_q_clamp(integ, -lim, lim); /* the integrator itself bounded */
    state->integrator_q = (int32_t)integ;
    v_q = pad_q_clamp((int64_t)p + integ, -lim, lim);
#if PAD_VD_SCHEDULE
    v_d = pad_q_vd_schedule(delta, v_q); /* 2b. V_d for this speed and torque demand */
#endif

    /* 3. electric angle exactly, in half counts of 2*pi/(2*CPR), at the middle of the count:
       a = 2*((theta mod CPR)*k mod CPR) + k + clamp(delta*k*(2d + 1), +-CPR) */
    m = state->shaft_counts_mod + state->offset_counts; /* both in [0, CPR) */
    if (m >= PAD_ENCODER_COUNTS_PER_REV) {
        m -= PAD_ENCODER_COUNTS_PER_REV;
    }
    e_counts = ((uint32_t)m * (uint32_t)PAD_GEAR_RATIO) % (uint32_t)PAD_ENCODER_COUNTS_PER_REV;
    a = 2 * (int64_t)e_counts + PAD_GEAR_RATIO;
#if PAD_ANGLE_COMPENSATION
    a += pad_q_clamp((int64_t)delta * ((int64_t)PAD_GEAR_RATIO * (2 * PAD_DELAY_SAMPLES + 1)),
                     -(int64_t)PAD_ENCODER_COUNTS_PER_REV, (int64_t)PAD_ENCODER_COUNTS_PER_REV);
#endif
    turns = pad_q_turns(a);

    /* 4. inverse transform (12) (corrected) in Q30 x QN, and the per-channel limit */
    pad_sincos_q30(turns, &s, &co);
    v_x = pad_q_round_shift((int64_t)co * v_d - (int64_t)s * v_q, 30);
    v_y = pad_q_round_shift((int64_t)s * v_d + (int64_t)co * v_q, 30);
    out->v_x_q = (int32_t)pad_q_clamp(v_x, -vlim, vlim);
    out->v_y_q = (int32_t)pad_q_clamp(v_y, -vlim, vlim);
    out->v_q_q = (int32_t)v_q;
}
