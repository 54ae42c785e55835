/*
 * One variant of the firmware's step (pad_controller.c) for pad_steps.c: every name the
 * file defines is suffixed by PAD_SIM_SUFFIX, so that the six variants live in one
 * translation unit; then the adapter pad_core_step##suffix, a pad_core_step_fn.
 * Expects PAD_SIM_COUNTER, PAD_SIM_SCHEDULE and PAD_SIM_SUFFIX; undefines them.
 */
#define pad_maxf PAD_SIM_SUFFIX(pad_maxf)
#define pad_minf PAD_SIM_SUFFIX(pad_minf)
#define pad_clampf PAD_SIM_SUFFIX(pad_clampf)
#define pad_is_finite PAD_SIM_SUFFIX(pad_is_finite)
#define pad_count_delta PAD_SIM_SUFFIX(pad_count_delta)
#define pad_mod_cpr PAD_SIM_SUFFIX(pad_mod_cpr)
#define pad_vd_schedule PAD_SIM_SUFFIX(pad_vd_schedule)
#define pad_sincosf PAD_SIM_SUFFIX(pad_sincosf)
#define pad_ctrl_init PAD_SIM_SUFFIX(pad_ctrl_init)
#define pad_ctrl_align_output PAD_SIM_SUFFIX(pad_ctrl_align_output)
#define pad_ctrl_align_finish PAD_SIM_SUFFIX(pad_ctrl_align_finish)
#define pad_ctrl_clear_fault PAD_SIM_SUFFIX(pad_ctrl_clear_fault)
#define pad_hold_advance PAD_SIM_SUFFIX(pad_hold_advance)
#define pad_ramp_advance PAD_SIM_SUFFIX(pad_ramp_advance)
#define pad_fault_checks PAD_SIM_SUFFIX(pad_fault_checks)
#define pad_align_output PAD_SIM_SUFFIX(pad_align_output)
#define pad_load_angle_counts PAD_SIM_SUFFIX(pad_load_angle_counts)
#define pad_atanf PAD_SIM_SUFFIX(pad_atanf)
#define pad_signed_mod_cpr PAD_SIM_SUFFIX(pad_signed_mod_cpr)
#define pad_ctrl_align_step PAD_SIM_SUFFIX(pad_ctrl_align_step)
#define pad_ctrl_align_start PAD_SIM_SUFFIX(pad_ctrl_align_start)
#define pad_ctrl_align_from_hold PAD_SIM_SUFFIX(pad_ctrl_align_from_hold)
#define pad_ctrl_step PAD_SIM_SUFFIX(pad_ctrl_step)

#include "pad_controller.c"

static void PAD_SIM_SUFFIX(pad_core_step)(pad_core_ctrl_t *ctrl, uint32_t counts,
                                          float omega_ref, float *out)
{
    pad_ctrl_state_t s;
    pad_ctrl_output_t o;
    PAD_CORE_CTRL_IN(s, ctrl);
    s.integrator_v = ctrl->integrator_v;
    pad_ctrl_step(&s, counts, omega_ref, &o);
    PAD_CORE_CTRL_OUT(s, ctrl);
    ctrl->integrator_v = s.integrator_v;
    out[0] = o.v_x_v;
    out[1] = o.v_y_v;
    out[2] = o.v_q_v;
}

static int32_t PAD_SIM_SUFFIX(pad_core_align)(pad_core_ctrl_t *ctrl, pad_core_align_t *al,
                                              uint32_t counts, float *out)
{
    pad_ctrl_state_t s;
    pad_align_state_t a;
    pad_ctrl_output_t o;
    uint16_t status;
    PAD_CORE_CTRL_IN(s, ctrl);
    s.integrator_v = ctrl->integrator_v;
    PAD_CORE_ALIGN_IN(a, al);
    status = pad_ctrl_align_step(&s, &a, counts, &o);
    PAD_CORE_CTRL_OUT(s, ctrl);
    ctrl->integrator_v = s.integrator_v;
    PAD_CORE_ALIGN_OUT(a, al);
    out[0] = o.v_x_v;
    out[1] = o.v_y_v;
    return status;
}

#undef pad_maxf
#undef pad_minf
#undef pad_clampf
#undef pad_is_finite
#undef pad_count_delta
#undef pad_mod_cpr
#undef pad_vd_schedule
#undef pad_vd_table
#undef pad_sincosf
#undef pad_ctrl_init
#undef pad_ctrl_align_output
#undef pad_ctrl_align_finish
#undef pad_ctrl_clear_fault
#undef pad_hold_advance
#undef pad_ramp_advance
#undef pad_fault_checks
#undef pad_align_output
#undef pad_load_angle_counts
#undef pad_atanf
#undef pad_signed_mod_cpr
#undef pad_ctrl_align_step
#undef pad_ctrl_align_start
#undef pad_ctrl_align_from_hold
#undef pad_ctrl_step
#undef PAD_SIM_COUNTER
#undef PAD_SIM_SCHEDULE
#undef PAD_SIM_SUFFIX
