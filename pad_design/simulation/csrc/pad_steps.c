/*
 * pad_steps.c - the firmware's own step inside the simulator core.
 *
 * pad_controller.c is the file `pad-design tune --reference-c` ships (generated here from
 * the same template, tests/test_generated.py checks it), compiled six times: for each
 * counter kind (modular, 16-bit, 32-bit) with and without the V_d schedule, which the
 * file chooses with the preprocessor; every other gain is read at run time (pad_gains.h).
 * Compiled with -ffp-contract=off, it gives the Python float32 step's outputs bit for bit.
 */
#include "pad_controller.h"
#include "pad_core.h"

_Thread_local const pad_rt_gains_t *pad_rt;
_Thread_local int32_t pad_rt_modulus_less_1;

#define PAD_SIM_COUNTER 0
#define PAD_SIM_SCHEDULE 0
#define PAD_SIM_SUFFIX(name) name##_modular
#include "step_variant.inc"
#define PAD_SIM_COUNTER 0
#define PAD_SIM_SCHEDULE 1
#define PAD_SIM_SUFFIX(name) name##_modular_schedule
#include "step_variant.inc"
#define PAD_SIM_COUNTER 16
#define PAD_SIM_SCHEDULE 0
#define PAD_SIM_SUFFIX(name) name##_16
#include "step_variant.inc"
#define PAD_SIM_COUNTER 16
#define PAD_SIM_SCHEDULE 1
#define PAD_SIM_SUFFIX(name) name##_16_schedule
#include "step_variant.inc"
#define PAD_SIM_COUNTER 32
#define PAD_SIM_SCHEDULE 0
#define PAD_SIM_SUFFIX(name) name##_32
#include "step_variant.inc"
#define PAD_SIM_COUNTER 32
#define PAD_SIM_SCHEDULE 1
#define PAD_SIM_SUFFIX(name) name##_32_schedule
#include "step_variant.inc"

pad_core_step_fn pad_core_builtin_step(const pad_rt_gains_t *gains)
{
    static const pad_core_step_fn variants[3][2] = {
        {pad_core_step_modular, pad_core_step_modular_schedule},
        {pad_core_step_16, pad_core_step_16_schedule},
        {pad_core_step_32, pad_core_step_32_schedule},
    };
    int kind = (gains->counter_modulus > 0) ? 0 : (gains->counter_bits == 16) ? 1 : 2;
    return variants[kind][gains->vd_speed_shift >= 0 ? 1 : 0];
}

pad_core_align_fn pad_core_builtin_align(const pad_rt_gains_t *gains)
{
    static const pad_core_align_fn variants[3] = {pad_core_align_modular, pad_core_align_16,
                                                  pad_core_align_32};
    return variants[(gains->counter_modulus > 0) ? 0 : (gains->counter_bits == 16) ? 1 : 2];
}
