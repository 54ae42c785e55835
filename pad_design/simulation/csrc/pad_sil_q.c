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
    PAD_CORE_CTRL_IN(s, ctrl);
    s.integrator_q = ctrl->integrator_q;
    pad_ctrl_q_step(&s, counts, pad_core_to_q(omega_ref, PAD_GAINS_Q_BITS), &o);
    PAD_CORE_CTRL_OUT(s, ctrl);
    ctrl->integrator_q = s.integrator_q;
    out[0] = (float)((double)o.v_x_q * lsb);
    out[1] = (float)((double)o.v_y_q * lsb);
    out[2] = (float)((double)o.v_q_q * lsb);
}

int32_t pad_sil_align(pad_core_ctrl_t *ctrl, pad_core_align_t *al, uint32_t counts, float *out)
{
    pad_ctrl_q_state_t s;
    pad_align_q_state_t a;
    pad_ctrl_q_output_t o;
    uint16_t status;
    double lsb = ldexp(1.0, -(int)PAD_GAINS_Q_BITS);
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
