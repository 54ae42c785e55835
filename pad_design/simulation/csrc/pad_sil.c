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
    s.integrator_v = ctrl->integrator_v;
    s.last_counts = ctrl->last_counts;
    s.shaft_counts_mod = ctrl->position_counts;
    s.offset_counts = ctrl->offset_counts;
    s.hold_counts = ctrl->hold_counts;
    s.stuck_samples = ctrl->stuck_samples;
    s.fault = ctrl->fault;
    pad_ctrl_step(&s, counts, omega_ref, &o);
    ctrl->integrator_v = s.integrator_v;
    ctrl->position_counts = s.shaft_counts_mod;
    ctrl->hold_counts = s.hold_counts;
    ctrl->stuck_samples = s.stuck_samples;
    ctrl->fault = s.fault;
    out[0] = o.v_x_v;
    out[1] = o.v_y_v;
    out[2] = o.v_q_v;
}
