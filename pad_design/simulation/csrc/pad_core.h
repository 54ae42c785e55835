/*
 * pad_core.h - the simulator core's interface (pad_design.simulation.kernel binds it).
 *
 * The core integrates the PAD (pad_equations.h, printed from the derivation) over whole
 * control periods with the drive's sample each period, and the controller inside is the
 * firmware's own step: pad_controller.c, the file `--reference-c` ships, compiled here
 * with gains read at run time (pad_gains.h), or a user's pad_controller.c with its own
 * pad_gains.h (`simulate --firmware DIR`, see pad_sil.c).
 */
#ifndef PAD_CORE_H
#define PAD_CORE_H

#include <math.h>
#include <stdint.h>

/* the constants of pad_design.controller.float_step.step_f32, at run time */
typedef struct {
    float ki_ts, kp, vq_limit, v_limit, vd, speed_scale, angle_scale, advance_s,
        angle_offset, vd_vq_scale, hold_v, ref_max, stuck_vq, stuck_ref_min;
    int32_t cpr, gear_ratio, counter_bits, counter_modulus, direction, max_delta, stuck_samples,
        max_delta_change, stop_decel, stall_samples;
    float align_step, align_direction_step, align_low_v, align_inv_ratio, align_counts_per_rad;
    int32_t align_sweep, align_rest, align_timeout, align_direction, align_direction_counts;
    int32_t vd_speed_nodes, vd_vq_nodes, vd_speed_shift; /* shift < 0: no schedule */
    const float *vd_table;
} pad_rt_gains_t;

/* the constants of pad_design.controller.FixedPointController.step (QN), at run time */
typedef struct {
    int32_t q_bits, ki_ts, kp, vd, vq_limit, v_limit, speed_scale;
    int32_t hold_v, ref_max, stuck_vq, stuck_ref_min, stuck_samples, stall_samples;
    int32_t cpr, gear_ratio, counter_bits, counter_modulus, direction, max_delta, max_delta_change,
        stop_decel;
    uint32_t align_step_turns, align_direction_step_turns;
    int32_t align_low_v, align_inv_ratio_q30;
    int32_t align_sweep, align_rest, align_timeout, align_direction, align_direction_counts;
    int32_t delay, angle_compensation;
    int32_t vd_speed_nodes, vd_vq_nodes, vd_speed_shift, vd_vq_shift; /* shift < 0: none */
    const int32_t *vd_table;
} pad_rt_q_gains_t;

/* the controller's state as the simulator keeps it, whatever pad_ctrl_state_t looks like */
typedef struct {
    int32_t integrator_q; /* the fixed-point step's integrator (QN V) */
    float integrator_v;
    uint32_t last_counts;
    int32_t position_counts; /* shaft position mod CPR */
    int32_t offset_counts;
    int32_t hold_counts, hold_frac, hold_rate; /* the fault reaction's vector */
    int32_t stuck_samples, stall_samples;
    int32_t last_delta;
    uint16_t fault; /* PAD_FAULT_* bits */
} pad_core_ctrl_t;

/* the copies between pad_core_ctrl_t and the firmware's pad_ctrl_state_t (or its
   pad_ctrl_q_state_t: the same names), the integrators aside */
#define PAD_CORE_CTRL_IN(s, ctrl)                                                             \
    do {                                                                                      \
        (s).last_counts = (ctrl)->last_counts;                                                \
        (s).shaft_counts_mod = (ctrl)->position_counts;                                       \
        (s).offset_counts = (ctrl)->offset_counts;                                            \
        (s).hold_counts = (ctrl)->hold_counts;                                                \
        (s).hold_frac = (ctrl)->hold_frac;                                                    \
        (s).hold_rate = (ctrl)->hold_rate;                                                    \
        (s).stuck_samples = (ctrl)->stuck_samples;                                            \
        (s).stall_samples = (ctrl)->stall_samples;                                            \
        (s).last_delta = (ctrl)->last_delta;                                                  \
        (s).fault = (ctrl)->fault;                                                            \
    } while (0)
#define PAD_CORE_CTRL_OUT(s, ctrl)                                                            \
    do {                                                                                      \
        (ctrl)->last_counts = (s).last_counts;                                                \
        (ctrl)->position_counts = (s).shaft_counts_mod;                                       \
        (ctrl)->offset_counts = (s).offset_counts;                                            \
        (ctrl)->hold_counts = (s).hold_counts;                                                \
        (ctrl)->hold_frac = (s).hold_frac;                                                    \
        (ctrl)->hold_rate = (s).hold_rate;                                                    \
        (ctrl)->stuck_samples = (s).stuck_samples;                                            \
        (ctrl)->stall_samples = (s).stall_samples;                                            \
        (ctrl)->last_delta = (s).last_delta;                                                  \
        (ctrl)->fault = (s).fault;                                                            \
    } while (0)

/* one controller step through pad_ctrl_step: out = (V_x, V_y, V_q) */
typedef void (*pad_core_step_fn)(pad_core_ctrl_t *ctrl, uint32_t counts, float omega_ref,
                                 float *out);

/* the alignment's state (pad_align_state_t) as the simulator keeps it */
typedef struct {
    int64_t phase, n, rest, mark, base;
} pad_core_align_t;

/* one alignment sample through pad_ctrl_align_step: out = (V_x, V_y); its status */
typedef int32_t (*pad_core_align_fn)(pad_core_ctrl_t *ctrl, pad_core_align_t *align,
                                     uint32_t counts, float *out);

/* the alignment's state copies (pad_align_state_t or pad_align_q_state_t) */
#define PAD_CORE_ALIGN_IN(a, al)                                                              \
    do {                                                                                      \
        (a).phase = (uint16_t)(al)->phase;                                                    \
        (a).n = (int32_t)(al)->n;                                                             \
        (a).rest = (int32_t)(al)->rest;                                                       \
        (a).mark = (int32_t)(al)->mark;                                                       \
        (a).base = (int32_t)(al)->base;                                                       \
    } while (0)
#define PAD_CORE_ALIGN_OUT(a, al)                                                             \
    do {                                                                                      \
        (al)->phase = (a).phase;                                                              \
        (al)->n = (a).n;                                                                      \
        (al)->rest = (a).rest;                                                                \
        (al)->mark = (a).mark;                                                                \
        (al)->base = (a).base;                                                                \
    } while (0)

/* the gains the built-in steps read (pad_gains.h), per thread: members run in parallel */
extern _Thread_local const pad_rt_gains_t *pad_rt;
extern _Thread_local const pad_rt_q_gains_t *pad_rt_q;
extern _Thread_local int32_t pad_rt_modulus_less_1;

/* the built-in step for these gains (its counter and V_d-schedule variant) */
pad_core_step_fn pad_core_builtin_step(const pad_rt_gains_t *gains);
/* the built-in fixed-point step (pad_controller_q.c): Omega_ref in rad/s rounded to QN,
   out = (V_x, V_y, V_q) in volts (QN times 2^-N, exact) */
pad_core_step_fn pad_core_builtin_q_step(const pad_rt_q_gains_t *gains);
/* the built-in alignments for these gains' counter (float and fixed point) */
pad_core_align_fn pad_core_builtin_align(const pad_rt_gains_t *gains);
pad_core_align_fn pad_core_builtin_q_align(const pad_rt_q_gains_t *gains);

/* Omega_ref [rad/s] in QN for the fixed-point step: rounded half away from zero, saturated
   to int32 (NaN: the most negative, as numpy's cast in FixedPointController.to_q) */
static inline int32_t pad_core_to_q(float omega_ref, int32_t q_bits)
{
    double y = round(ldexp((double)omega_ref, q_bits));
    if (!(y > -2147483648.0)) {
        return INT32_MIN;
    }
    return (y >= 2147483647.0) ? INT32_MAX : (int32_t)y;
}

/* one run's arrays, laid out as pad_design/simulation/layout.py says (row-major) */
typedef struct {
    int64_t batch, n_state, substeps, kind, drive_kind, delay, n_rec, record_every;
    double h;              /* the RK4 step; the period is substeps * h */
    double tolerance;      /* > 0: the error-controlled step at this tolerance instead */
    double *x;             /* (n_state, batch) */
    const double *p;       /* (batch, P_COUNT) */
    const double *pm;      /* (M_COUNT, batch) */
    int64_t *mode;         /* (batch): 1 engaged, 0 free */
    double *work;          /* (batch, W_ROWS, n_state) scratch */
    double *summary;       /* (S_COUNT, batch) */
    int64_t *counts;       /* (C_COUNT, batch) */
    double *rec;           /* (R_COUNT, batch) */
    /* the whole-trajectory loop only */
    const double *dc;      /* (D_COUNT) */
    const pad_rt_gains_t *gains, *gains_vd;
    const pad_rt_q_gains_t *q_gains; /* not NULL: the fixed-point step with these gains */
    pad_core_step_fn step; /* NULL: the built-in step for `gains` (or `q_gains`) */
    int64_t *cstate;       /* (CS_COUNT, batch) */
    float *integrator;     /* (batch) */
    int32_t *q_integrator; /* (batch): the fixed-point step's, with q_gains */
    uint8_t *fault;        /* (batch): the fault word */
    const double *table[3];
    const double *scale[3];
    int64_t table_rows[3], table_cols[3];
    double *queue;         /* (Q_COUNT, delay, batch) */
    double *channels;      /* (channels, n_rec, batch) */
    double *envelope;      /* (E_COUNT, batch) */
    int64_t *limit_steps;  /* (batch) */
} pad_run_t;

const char *pad_core_source_hash(void);
int64_t pad_core_struct_size(int which); /* 0 pad_run_t, 1 pad_rt_gains_t, 2 the Q gains */
void pad_core_advance_period(const pad_run_t *run, const double *v_x, const double *v_y,
                             int64_t b0, int64_t b1);
void pad_core_run_periods(const pad_run_t *run, int64_t n0, int64_t n1, int64_t b0, int64_t b1);
void pad_core_derivatives(const pad_run_t *run, const double *v_x, const double *v_y,
                          double *out);
void pad_core_contact(const pad_run_t *run, const double *v_x, const double *v_y, double *out);
/* the steps over a batch: ints (PAD_CS_COUNT, batch) the controller's integer state as
   cstate (last, position, offset, hold, stuck rows; position, hold, stuck updated) */
void pad_core_step_q_batch(const pad_rt_q_gains_t *gains, int64_t batch, int32_t *integrator,
                           int64_t *ints, uint8_t *fault, const int64_t *counts,
                           const float *omega_ref, float *v_x, float *v_y, float *v_q,
                           pad_core_step_fn step);
/* the alignment over a batch: q_gains not NULL: the fixed-point one (q_integrator);
   align (5, batch): phase, n, rest, mark, base rows; status (batch) */
void pad_core_align_batch(const pad_rt_gains_t *gains, const pad_rt_q_gains_t *q_gains,
                          int64_t batch, float *integrator, int32_t *q_integrator,
                          int64_t *ints, uint8_t *fault, int64_t *align, const int64_t *counts,
                          float *v_x, float *v_y, int32_t *status, pad_core_align_fn fn);
void pad_core_step_batch(const pad_rt_gains_t *gains, const float *vd, int64_t batch,
                         float *integrator, int64_t *ints, uint8_t *fault,
                         const int64_t *counts, const float *omega_ref, float *v_x, float *v_y,
                         float *v_q, pad_core_step_fn step);

#endif /* PAD_CORE_H */
