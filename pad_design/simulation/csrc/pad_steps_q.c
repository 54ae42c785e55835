/*
 * pad_steps_q.c - the firmware's fixed-point step inside the simulator core.
 *
 * pad_controller_q.c is the file `pad-design tune --format qN --reference-c` ships
 * (generated here from the same template; tests/test_generated.py checks it), compiled
 * for each counter kind, with and without the V_d schedule and the angle compensation
 * (its preprocessor choices), the other constants read at run time (pad_rt_q).
 */
#include "pad_controller_q.h"
#include "pad_core.h"

#define PAD_SIM_Q 1

_Thread_local const pad_rt_q_gains_t *pad_rt_q;

#define PAD_SIM_COUNTER 0
#define PAD_SIM_SCHEDULE 0
#define PAD_SIM_COMPENSATION 0
#define PAD_SIM_SUFFIX(name) name##_q_modular
#include "step_variant_q.inc"

#define PAD_SIM_COUNTER 0
#define PAD_SIM_SCHEDULE 0
#define PAD_SIM_COMPENSATION 1
#define PAD_SIM_SUFFIX(name) name##_q_modular_compensated
#include "step_variant_q.inc"

#define PAD_SIM_COUNTER 0
#define PAD_SIM_SCHEDULE 1
#define PAD_SIM_COMPENSATION 0
#define PAD_SIM_SUFFIX(name) name##_q_modular_schedule
#include "step_variant_q.inc"

#define PAD_SIM_COUNTER 0
#define PAD_SIM_SCHEDULE 1
#define PAD_SIM_COMPENSATION 1
#define PAD_SIM_SUFFIX(name) name##_q_modular_schedule_compensated
#include "step_variant_q.inc"

#define PAD_SIM_COUNTER 16
#define PAD_SIM_SCHEDULE 0
#define PAD_SIM_COMPENSATION 0
#define PAD_SIM_SUFFIX(name) name##_q_16
#include "step_variant_q.inc"

#define PAD_SIM_COUNTER 16
#define PAD_SIM_SCHEDULE 0
#define PAD_SIM_COMPENSATION 1
#define PAD_SIM_SUFFIX(name) name##_q_16_compensated
#include "step_variant_q.inc"

#define PAD_SIM_COUNTER 16
#define PAD_SIM_SCHEDULE 1
#define PAD_SIM_COMPENSATION 0
#define PAD_SIM_SUFFIX(name) name##_q_16_schedule
#include "step_variant_q.inc"

#define PAD_SIM_COUNTER 16
#define PAD_SIM_SCHEDULE 1
#define PAD_SIM_COMPENSATION 1
#define PAD_SIM_SUFFIX(name) name##_q_16_schedule_compensated
#include "step_variant_q.inc"

#define PAD_SIM_COUNTER 32
#define PAD_SIM_SCHEDULE 0
#define PAD_SIM_COMPENSATION 0
#define PAD_SIM_SUFFIX(name) name##_q_32
#include "step_variant_q.inc"

#define PAD_SIM_COUNTER 32
#define PAD_SIM_SCHEDULE 0
#define PAD_SIM_COMPENSATION 1
#define PAD_SIM_SUFFIX(name) name##_q_32_compensated
#include "step_variant_q.inc"

#define PAD_SIM_COUNTER 32
#define PAD_SIM_SCHEDULE 1
#define PAD_SIM_COMPENSATION 0
#define PAD_SIM_SUFFIX(name) name##_q_32_schedule
#include "step_variant_q.inc"

#define PAD_SIM_COUNTER 32
#define PAD_SIM_SCHEDULE 1
#define PAD_SIM_COMPENSATION 1
#define PAD_SIM_SUFFIX(name) name##_q_32_schedule_compensated
#include "step_variant_q.inc"

pad_core_step_fn pad_core_builtin_q_step(const pad_rt_q_gains_t *gains)
{
    static const pad_core_step_fn variants[3][2][2] = {
        {{pad_core_q_step_q_modular, pad_core_q_step_q_modular_compensated},
         {pad_core_q_step_q_modular_schedule, pad_core_q_step_q_modular_schedule_compensated}},
        {{pad_core_q_step_q_16, pad_core_q_step_q_16_compensated},
         {pad_core_q_step_q_16_schedule, pad_core_q_step_q_16_schedule_compensated}},
        {{pad_core_q_step_q_32, pad_core_q_step_q_32_compensated},
         {pad_core_q_step_q_32_schedule, pad_core_q_step_q_32_schedule_compensated}},
    };
    int kind = (gains->counter_modulus > 0) ? 0 : (gains->counter_bits == 16) ? 1 : 2;
    return variants[kind][gains->vd_speed_shift >= 0][gains->angle_compensation != 0];
}

pad_core_align_fn pad_core_builtin_q_align(const pad_rt_q_gains_t *gains)
{
    static const pad_core_align_fn variants[3] = {pad_core_q_align_q_modular, pad_core_q_align_q_16,
                                                  pad_core_q_align_q_32};
    return variants[(gains->counter_modulus > 0) ? 0 : (gains->counter_bits == 16) ? 1 : 2];
}
