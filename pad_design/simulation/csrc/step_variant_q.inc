/*
 * One variant of the firmware's fixed-point step (pad_controller_q.c) for pad_steps_q.c,
 * as step_variant.inc is for the float step; the adapter converts the reference to QN
 * (rounded half away from zero and saturated, as FixedPointController.to_q) and the
 * outputs to volts. Expects PAD_SIM_COUNTER, PAD_SIM_SCHEDULE, PAD_SIM_COMPENSATION and
 * PAD_SIM_SUFFIX; undefines them.
 */
#define pad_q_round_shift PAD_SIM_SUFFIX(pad_q_round_shift)
#define pad_q_clamp PAD_SIM_SUFFIX(pad_q_clamp)
#define pad_q_sat32 PAD_SIM_SUFFIX(pad_q_sat32)
#define pad_q_abs64 PAD_SIM_SUFFIX(pad_q_abs64)
#define pad_q_turns PAD_SIM_SUFFIX(pad_q_turns)
#define pad_q_count_delta PAD_SIM_SUFFIX(pad_q_count_delta)
#define pad_q_vd_schedule PAD_SIM_SUFFIX(pad_q_vd_schedule)
#define pad_q_mod_cpr PAD_SIM_SUFFIX(pad_q_mod_cpr)
#define pad_sincos_q30 PAD_SIM_SUFFIX(pad_sincos_q30)
#define pad_ctrl_q_init PAD_SIM_SUFFIX(pad_ctrl_q_init)
#define pad_ctrl_q_align_output PAD_SIM_SUFFIX(pad_ctrl_q_align_output)
#define pad_ctrl_q_align_finish PAD_SIM_SUFFIX(pad_ctrl_q_align_finish)
#define pad_ctrl_q_clear_fault PAD_SIM_SUFFIX(pad_ctrl_q_clear_fault)
#define pad_q_hold_advance PAD_SIM_SUFFIX(pad_q_hold_advance)
#define pad_q_ramp_advance PAD_SIM_SUFFIX(pad_q_ramp_advance)
#define pad_q_fault_checks PAD_SIM_SUFFIX(pad_q_fault_checks)
#define pad_q_align_output PAD_SIM_SUFFIX(pad_q_align_output)
#define pad_q_load_angle_counts PAD_SIM_SUFFIX(pad_q_load_angle_counts)
#define pad_q_atan2_turns PAD_SIM_SUFFIX(pad_q_atan2_turns)
#define pad_atan_turns_q32 PAD_SIM_SUFFIX(pad_atan_turns_q32)
#define pad_q_floor_div PAD_SIM_SUFFIX(pad_q_floor_div)
#define pad_q_floor_shift PAD_SIM_SUFFIX(pad_q_floor_shift)
#define pad_q_signed_mod_cpr PAD_SIM_SUFFIX(pad_q_signed_mod_cpr)
#define pad_ctrl_q_align_step PAD_SIM_SUFFIX(pad_ctrl_q_align_step)
#define pad_ctrl_q_align_start PAD_SIM_SUFFIX(pad_ctrl_q_align_start)
#define pad_ctrl_q_align_from_hold PAD_SIM_SUFFIX(pad_ctrl_q_align_from_hold)
#define pad_ctrl_q_step PAD_SIM_SUFFIX(pad_ctrl_q_step)

#include "pad_controller_q.c"

static void PAD_SIM_SUFFIX(pad_core_q_step)(pad_core_ctrl_t *ctrl, uint32_t counts,
                                            float omega_ref, float *out)
{
    pad_ctrl_q_state_t s;
    pad_ctrl_q_output_t o;
    double lsb = ldexp(1.0, -pad_rt_q->q_bits);
    PAD_CORE_CTRL_IN(s, ctrl);
    s.integrator_q = ctrl->integrator_q;
    pad_ctrl_q_step(&s, counts, pad_core_to_q(omega_ref, pad_rt_q->q_bits), &o);
    PAD_CORE_CTRL_OUT(s, ctrl);
    ctrl->integrator_q = s.integrator_q;
    out[0] = (float)((double)o.v_x_q * lsb); /* (QN to float32: exact for N >= 8) */
    out[1] = (float)((double)o.v_y_q * lsb);
    out[2] = (float)((double)o.v_q_q * lsb);
}

static int32_t PAD_SIM_SUFFIX(pad_core_q_align)(pad_core_ctrl_t *ctrl, pad_core_align_t *al,
                                                uint32_t counts, float *out)
{
    pad_ctrl_q_state_t s;
    pad_align_q_state_t a;
    pad_ctrl_q_output_t o;
    uint16_t status;
    double lsb = ldexp(1.0, -pad_rt_q->q_bits);
    PAD_CORE_CTRL_IN(s, ctrl);
    s.integrator_q = ctrl->integrator_q;
    PAD_CORE_ALIGN_IN(a, al);
    status = pad_ctrl_q_align_step(&s, &a, counts, &o);
    PAD_CORE_CTRL_OUT(s, ctrl);
    ctrl->integrator_q = s.integrator_q;
    PAD_CORE_ALIGN_OUT(a, al);
    out[0] = (float)((double)o.v_x_q * lsb);
    out[1] = (float)((double)o.v_y_q * lsb);
    return status;
}

#undef pad_q_round_shift
#undef pad_q_clamp
#undef pad_q_sat32
#undef pad_q_abs64
#undef pad_q_turns
#undef pad_q_count_delta
#undef pad_q_vd_schedule
#undef pad_vd_table_q
#undef pad_q_mod_cpr
#undef pad_sincos_q30
#undef pad_ctrl_q_init
#undef pad_ctrl_q_align_output
#undef pad_ctrl_q_align_finish
#undef pad_ctrl_q_clear_fault
#undef pad_q_hold_advance
#undef pad_q_ramp_advance
#undef pad_q_fault_checks
#undef pad_q_align_output
#undef pad_q_load_angle_counts
#undef pad_q_atan2_turns
#undef pad_atan_turns_q32
#undef pad_q_floor_div
#undef pad_q_floor_shift
#undef pad_q_signed_mod_cpr
#undef pad_ctrl_q_align_step
#undef pad_ctrl_q_align_start
#undef pad_ctrl_q_align_from_hold
#undef pad_ctrl_q_step
#undef PAD_SIM_COUNTER
#undef PAD_SIM_SCHEDULE
#undef PAD_SIM_COMPENSATION
#undef PAD_SIM_SUFFIX
