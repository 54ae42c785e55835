/*
 * pad_sil_q.c - a fixed-point firmware directory's step in the simulator's loop
 * (`simulate --firmware DIR` with a --format qN directory): as pad_sil.c, with the
 * reference rounded to QN and the outputs given back in volts. The directory's
 * pad_gains.h states N (PAD_GAINS_Q_BITS).
 */
#include <pad_controller_q.h>
#include <pad_gains.h>

#include "pad_core.h"

void pad_sil_step(pad_core_ctrl_t *ctrl, uint32_t counts, float omega_ref, float *out)
{
    pad_ctrl_q_state_t s;
    pad_ctrl_q_output_t o;
    double lsb = ldexp(1.0, -(int)PAD_GAINS_Q_BITS);
    s.integrator_q = ctrl->integrator_q;
    s.last_counts = ctrl->last_counts;
    s.shaft_counts_mod = ctrl->position_counts;
    s.offset_counts = ctrl->offset_counts;
    s.hold_counts = ctrl->hold_counts;
    s.stuck_samples = ctrl->stuck_samples;
    s.fault = ctrl->fault;
    pad_ctrl_q_step(&s, counts, pad_core_to_q(omega_ref, PAD_GAINS_Q_BITS), &o);
    ctrl->integrator_q = s.integrator_q;
    ctrl->position_counts = s.shaft_counts_mod;
    ctrl->hold_counts = s.hold_counts;
    ctrl->stuck_samples = s.stuck_samples;
    ctrl->fault = s.fault;
    out[0] = (float)((double)o.v_x_q * lsb);
    out[1] = (float)((double)o.v_y_q * lsb);
    out[2] = (float)((double)o.v_q_q * lsb);
}
