/*
 * pad_gains.h of the simulator core: the names pad_controller.c reads, as gains set at
 * run time (pad_rt, one controller's pad_design.controller.SpeedController.step_constants)
 * instead of the constants a header from `pad-design tune --header` fixes.
 *
 * Included once per variant by step_variant.inc (no include guard): the counter kind and
 * the V_d schedule are chosen by the preprocessor in pad_controller.c, so they come from
 * PAD_SIM_COUNTER (0 modular, 16 or 32 bits) and PAD_SIM_SCHEDULE (0 or 1); the
 * fixed-point step (pad_controller_q.c, PAD_SIM_Q, pad_steps_q.c) reads pad_rt_q and
 * chooses the angle compensation the same way (PAD_SIM_COMPENSATION).
 */
#include "pad_core.h"

#undef PAD_COUNTER_MODULUS
#undef PAD_COUNTER_BITS
#undef PAD_VD_SCHEDULE
#if PAD_SIM_COUNTER == 0
/* `#if PAD_COUNTER_MODULUS > 0` must hold: the preprocessor reads the variable's name as
   0, so (0 + 1) > 0; the C reads the run's modulus */
#define PAD_COUNTER_MODULUS (pad_rt_modulus_less_1 + 1)
#define PAD_COUNTER_BITS 32
#else
#define PAD_COUNTER_MODULUS 0
#define PAD_COUNTER_BITS PAD_SIM_COUNTER
#endif
#define PAD_VD_SCHEDULE PAD_SIM_SCHEDULE

#undef PAD_ANGLE_COMPENSATION
#ifdef PAD_SIM_COMPENSATION
#define PAD_ANGLE_COMPENSATION PAD_SIM_COMPENSATION
#endif

#if defined(PAD_SIM_Q) && !defined(PAD_CORE_GAINS_DEFINED)
#define PAD_CORE_GAINS_DEFINED
/* the fixed-point step's names (pad_controller_q.c), read from pad_rt_q */
#define PAD_FIRMWARE_LOOP_HZ 0
#define PAD_GAINS_Q_BITS (pad_rt_q->q_bits)
#define PAD_KI_TS_V_S_PER_RAD_Q (pad_rt_q->ki_ts)
#define PAD_KP_V_S_PER_RAD_Q (pad_rt_q->kp)
#define PAD_VQ_LIMIT_V_Q (pad_rt_q->vq_limit)
#define PAD_V_LIMIT_V_Q (pad_rt_q->v_limit)
#define PAD_VD_V_Q (pad_rt_q->vd)
#define PAD_SPEED_SCALE_RAD_S_PER_COUNT_Q (pad_rt_q->speed_scale)
#define PAD_ENCODER_COUNTS_PER_REV (pad_rt_q->cpr)
#define PAD_GEAR_RATIO (pad_rt_q->gear_ratio)
#define PAD_ENCODER_DIRECTION (pad_rt_q->direction)
#define PAD_MAX_DELTA_COUNTS (pad_rt_q->max_delta)
#define PAD_MAX_DELTA_CHANGE_COUNTS (pad_rt_q->max_delta_change)
#define PAD_FAULT_STOP_DECEL_Q16 (pad_rt_q->stop_decel)
#define PAD_FAULT_HOLD_V_Q (pad_rt_q->hold_v)
#define PAD_OMEGA_REF_MAX_RAD_S_Q (pad_rt_q->ref_max)
#define PAD_STUCK_VQ_V_Q (pad_rt_q->stuck_vq)
#define PAD_STUCK_REF_MIN_RAD_S_Q (pad_rt_q->stuck_ref_min)
#define PAD_STUCK_SAMPLES (pad_rt_q->stuck_samples)
#define PAD_STALL_SAMPLES (pad_rt_q->stall_samples)
#define PAD_DELAY_SAMPLES (pad_rt_q->delay)
#define PAD_VD_SCHEDULE_SPEED_NODES (pad_rt_q->vd_speed_nodes)
#define PAD_VD_SCHEDULE_VQ_NODES (pad_rt_q->vd_vq_nodes)
#define PAD_VD_SCHEDULE_SPEED_SHIFT (pad_rt_q->vd_speed_shift)
#define PAD_VD_SCHEDULE_VQ_SHIFT_Q (pad_rt_q->vd_vq_shift)
#define PAD_VD_SCHEDULE_TABLE_Q_PTR (pad_rt_q->vd_table)
#define PAD_ALIGN_SWEEP_SAMPLES (pad_rt_q->align_sweep)
#define PAD_ALIGN_STEP_TURNS (pad_rt_q->align_step_turns)
#define PAD_ALIGN_REST_SAMPLES (pad_rt_q->align_rest)
#define PAD_ALIGN_TIMEOUT_SAMPLES (pad_rt_q->align_timeout)
#define PAD_ALIGN_DIRECTION_SAMPLES (pad_rt_q->align_direction)
#define PAD_ALIGN_DIRECTION_COUNTS (pad_rt_q->align_direction_counts)
#define PAD_ALIGN_DIRECTION_STEP_TURNS (pad_rt_q->align_direction_step_turns)
#define PAD_ALIGN_LOW_V_Q (pad_rt_q->align_low_v)
#define PAD_ALIGN_INV_RATIO_Q30 (pad_rt_q->align_inv_ratio_q30)
#endif

#ifndef PAD_CORE_GAINS_DEFINED
#define PAD_CORE_GAINS_DEFINED
#define PAD_FIRMWARE_LOOP_HZ 0 /* the simulator's own T_s */
#define PAD_KI_TS_V_S_PER_RAD (pad_rt->ki_ts)
#define PAD_KP_V_S_PER_RAD (pad_rt->kp)
#define PAD_VQ_LIMIT_V (pad_rt->vq_limit)
#define PAD_V_LIMIT_V (pad_rt->v_limit)
#define PAD_VD_V (pad_rt->vd)
#define PAD_SPEED_SCALE_RAD_S_PER_COUNT (pad_rt->speed_scale)
#define PAD_ANGLE_SCALE_RAD_PER_COUNT (pad_rt->angle_scale)
#define PAD_ANGLE_ADVANCE_S (pad_rt->advance_s)
#define PAD_ANGLE_ADVANCE_LIMIT_RAD 3.14159274f /* float32(pi), as float_step._PI */
#define PAD_ANGLE_OFFSET_RAD (pad_rt->angle_offset)
#define PAD_ENCODER_COUNTS_PER_REV (pad_rt->cpr)
#define PAD_GEAR_RATIO (pad_rt->gear_ratio)
#define PAD_ENCODER_DIRECTION (pad_rt->direction)
#define PAD_MAX_DELTA_COUNTS (pad_rt->max_delta)
#define PAD_MAX_DELTA_CHANGE_COUNTS (pad_rt->max_delta_change)
#define PAD_FAULT_STOP_DECEL_Q16 (pad_rt->stop_decel)
#define PAD_FAULT_HOLD_V (pad_rt->hold_v)
#define PAD_OMEGA_REF_MAX_RAD_S (pad_rt->ref_max)
#define PAD_STUCK_VQ_V (pad_rt->stuck_vq)
#define PAD_STUCK_REF_MIN_RAD_S (pad_rt->stuck_ref_min)
#define PAD_STUCK_SAMPLES (pad_rt->stuck_samples)
#define PAD_STALL_SAMPLES (pad_rt->stall_samples)
#define PAD_VD_SCHEDULE_SPEED_NODES (pad_rt->vd_speed_nodes)
#define PAD_VD_SCHEDULE_VQ_NODES (pad_rt->vd_vq_nodes)
#define PAD_VD_SCHEDULE_SPEED_SHIFT (pad_rt->vd_speed_shift)
#define PAD_VD_SCHEDULE_VQ_SCALE (pad_rt->vd_vq_scale)
#define PAD_VD_SCHEDULE_TABLE_PTR (pad_rt->vd_table)
#define PAD_ALIGN_SWEEP_SAMPLES (pad_rt->align_sweep)
#define PAD_ALIGN_STEP_RAD (pad_rt->align_step)
#define PAD_ALIGN_REST_SAMPLES (pad_rt->align_rest)
#define PAD_ALIGN_TIMEOUT_SAMPLES (pad_rt->align_timeout)
#define PAD_ALIGN_DIRECTION_SAMPLES (pad_rt->align_direction)
#define PAD_ALIGN_DIRECTION_COUNTS (pad_rt->align_direction_counts)
#define PAD_ALIGN_DIRECTION_STEP_RAD (pad_rt->align_direction_step)
#define PAD_ALIGN_LOW_V (pad_rt->align_low_v)
#define PAD_ALIGN_INV_RATIO (pad_rt->align_inv_ratio)
#define PAD_ALIGN_COUNTS_PER_ELECTRIC_RAD (pad_rt->align_counts_per_rad)
#endif
