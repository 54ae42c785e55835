/*
 * pad_sil.c - a firmware directory's step in the simulator's loop (`simulate --firmware
 * DIR`): the adapter from the core's controller state to the directory's own
 * pad_ctrl_state_t and pad_ctrl_step. Compiled with DIR first on the include path (the
 * angle brackets skip this directory), beside DIR/pad_controller.c and its pad_gains.h.
 */
#include <pad_controller.h>

#include "pad_core.h"

void pad_sil_step(pad_core_ctrl_t *ctrl, uint32_t counts, float omega_ref, float *out)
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

int32_t pad_sil_align(pad_core_ctrl_t *ctrl, pad_core_align_t *al, uint32_t counts, float *out)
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
