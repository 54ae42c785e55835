"""The C comparator of the simulator: the same engaged model, printed by sympy's C printer.

Why a hand-assembled C program: the issue asks for our throughput against a plain scalar
C RK4 of *the same model* on one core. The right-hand side is printed from the same
symbolic derivation (:func:`pad_design.symbolic.codegen.generated_functions`, the
engaged shaft acceleration and normal force with a transmission error; the mesh
A(θ) = kθ + ε sin(kθ + φ) and its derivatives printed from sympy too), the controller
is the firmware's own reference C (``pad_controller.c`` with the tuned ``pad_gains.h``),
and the loop mirrors :mod:`pad_design.simulation.kernel` for an engaged run: per 250 µs
period the encoder floor, the float32 step, the output delay, then ``substeps`` RK4
steps with the ring projected back on its orbit and F_N monitored at each stage 1.
What the C leaves out is the switching to the free ring (the runs it is given stay
engaged; :func:`run_c` reports F_N so that the caller can check it).

Used by ``benchmarks/bench_simulation.py`` and ``tests/test_compiled_loop.py``.
"""

from __future__ import annotations

import math
import shutil
import subprocess
import tempfile
from pathlib import Path

import numpy as np
import sympy as sp
from sympy.printing.c import C99CodePrinter

from pad_design.firmware.header import HeaderInputs, render_header
from pad_design.firmware.reference import reference_sources
from pad_design.model import STANDARD_GRAVITY_M_S2
from pad_design.symbolic.codegen import ARG_NAMES, generated_functions

C_FLAGS = ["-O2", "-std=c99", "-ffp-contract=off"]


def _c_function(name: str, c_name: str) -> str:
    """One generated function of ``_equations.py`` as a C function (double arguments)."""
    fn = next(f for f in generated_functions() if f.name == name)
    printer = C99CodePrinter()
    names = [ARG_NAMES.get(a, a.lower()) for a in fn.args]
    (expr,) = fn.exprs
    subs = {
        s: sp.Symbol(ARG_NAMES.get(s.name, s.name.lower()), real=True) for s in expr.free_symbols
    }
    body = printer.doprint(expr.xreplace(subs))
    signature = ", ".join("double " + n for n in names)
    return f"static double {c_name}({signature}) {{\n    return {body};\n}}\n"


def _mesh_function() -> str:
    """A(θ), A'(θ), A''(θ) for A = kθ + ε sin(kθ + φ) (:func:`pad_design.model.gear_angle`)."""
    k, th, eps, phi = sp.symbols("k theta te_amp te_phase", real=True)
    a = k * th + eps * sp.sin(k * th + phi)
    printer = C99CodePrinter()
    lines = [printer.doprint(e) for e in (a, sp.diff(a, th), sp.diff(a, th, 2))]
    return (
        "static void mesh(double k, double theta, double te_amp, double te_phase,\n"
        "                 double *alpha, double *kappa, double *kappa_p) {\n"
        f"    *alpha = {lines[0]};\n    *kappa = {lines[1]};\n    *kappa_p = {lines[2]};\n}}\n"
    )


_MAIN = r"""
#define _POSIX_C_SOURCE 199309L
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <time.h>
#include "pad_controller.h"

@FUNCTIONS@
#define DELAY @DELAY@
/* the motor's constants, read at run time (as the simulator reads its parameter rows:
   no constant folding that the simulator, with a motor per member, could not do) */
static double K_GEAR, RHO, M_T, K_X, K_Y, N_FORCE,
    D_MEAN, TE_AMP, TE_PHASE, J_SHAFT, B_VISC, T_COUL,
    OMEGA_S, T_LOAD, LEVER_MGL, LEVER_ZERO, TS, CPR_OVER_2PI,
    V_X0, V_Y0;
static double *const CONSTANTS[] = {
    &K_GEAR, &RHO, &M_T, &K_X, &K_Y, &N_FORCE,
    &D_MEAN, &TE_AMP, &TE_PHASE, &J_SHAFT, &B_VISC, &T_COUL,
    &OMEGA_S, &T_LOAD, &LEVER_MGL, &LEVER_ZERO, &TS, &CPR_OVER_2PI,
    &V_X0, &V_Y0,
};

/* dx/dt of the engaged model (kernel._engaged); returns F_N */
static double deriv(const double *x, double vx, double vy, double *dx) {
    double theta = x[4], omega = x[5];
    double t_load = LEVER_MGL == 0.0 ? T_LOAD : T_LOAD + (-LEVER_MGL * cos(theta - LEVER_ZERO));
    double t_loss = -B_VISC * omega - T_COUL * tanh(omega / OMEGA_S);
    double a, kp, kpp;
    mesh(K_GEAR, theta, TE_AMP, TE_PHASE, &a, &kp, &kpp);
    double od = shaft_acc(omega, a, kp, kpp, vx, vy, t_load + t_loss, RHO, M_T, J_SHAFT,
                          K_X, K_Y, N_FORCE, D_MEAN);
    double fn = normal_force(omega, a, kp, kpp, vx, vy, RHO, M_T, K_X, K_Y, N_FORCE);
    double c = cos(a), s = sin(a), w = kp * omega, wd = kp * od + kpp * omega * omega;
    dx[0] = -RHO * w * s;
    dx[1] = RHO * w * c;
    dx[2] = RHO * (-w * w * c - wd * s);
    dx[3] = RHO * (-w * w * s + wd * c);
    dx[4] = omega;
    dx[5] = od;
    return fn;
}

static void project(double *x) {
    double a, kp, kpp;
    mesh(K_GEAR, x[4], TE_AMP, TE_PHASE, &a, &kp, &kpp);
    double c = cos(a), s = sin(a), w = kp * x[5];
    x[0] = RHO * c; x[1] = RHO * s; x[2] = -RHO * w * s; x[3] = RHO * w * c;
}

int main(int argc, char **argv) {
    int batch = atoi(argv[1]);
    long n_total = atol(argv[2]);
    int substeps = atoi(argv[3]);
    double ramp_s = atof(argv[4]);
    for (unsigned i = 0; i < sizeof CONSTANTS / sizeof CONSTANTS[0]; i++)
        if (scanf("%lf", CONSTANTS[i]) != 1) return 2;
    double *ref = malloc(sizeof(double) * batch);
    for (int b = 0; b < batch; b++) if (scanf("%lf", &ref[b]) != 1) return 2;
    double h = TS / substeps;
    struct timespec t0, t1;
    clock_gettime(CLOCK_MONOTONIC, &t0);
    for (int b = 0; b < batch; b++) {
        double x[6] = {0, 0, 0, 0, 0, 0}, k1[6], k2[6], k3[6], tmp[6], xn[6];
        project(x);
        pad_ctrl_state_t st;
        pad_ctrl_init(&st, 0u, 0, 0.0f);
        double qx[DELAY + 1], qy[DELAY + 1];
        for (int i = 0; i < DELAY; i++) { qx[i] = V_X0; qy[i] = V_Y0; }
        double fn_min = INFINITY, vx = 0, vy = 0;
        for (long n = 0; n < n_total; n++) {
            double t = n * TS;
            double f = fmin(fmax(t / ramp_s, 0.0), 1.0);
            long long counts = (long long)floor(x[4] * CPR_OVER_2PI);
            pad_ctrl_output_t out;
            pad_ctrl_step(&st, (uint32_t)counts, (float)(ref[b] * f), &out);
            if (DELAY > 0) {
                int slot = n % DELAY;
                vx = qx[slot]; vy = qy[slot];
                qx[slot] = (double)out.v_x_v; qy[slot] = (double)out.v_y_v;
            } else { vx = (double)out.v_x_v; vy = (double)out.v_y_v; }
            double fn = deriv(x, vx, vy, k1);
            for (int s = 0; s < substeps; s++) {
                fn_min = fmin(fn_min, fn);
                for (int i = 0; i < 6; i++) tmp[i] = x[i] + 0.5 * h * k1[i];
                deriv(tmp, vx, vy, k2);
                for (int i = 0; i < 6; i++) tmp[i] = x[i] + 0.5 * h * k2[i];
                deriv(tmp, vx, vy, k3);
                for (int i = 0; i < 6; i++) {
                    tmp[i] = x[i] + h * k3[i];
                    k2[i] = k1[i] + 2.0 * (k2[i] + k3[i]);
                }
                deriv(tmp, vx, vy, k3);
                for (int i = 0; i < 6; i++) xn[i] = x[i] + (h / 6.0) * (k2[i] + k3[i]);
                project(xn);
                for (int i = 0; i < 6; i++) x[i] = xn[i];
                fn = deriv(x, vx, vy, k1);
            }
            fn_min = fmin(fn_min, fn);
        }
        printf("%.17g %.17g %.17g\n", x[4], x[5], fn_min);
    }
    clock_gettime(CLOCK_MONOTONIC, &t1);
    fprintf(stderr, "%.9f\n", (t1.tv_sec - t0.tv_sec) + 1e-9 * (t1.tv_nsec - t0.tv_nsec));
    return 0;
}
"""


def build(tuning, directory: Path | None = None) -> Path:
    """Write and compile the comparator for the tuned design ``tuning``
    (:class:`~pad_design.tuning.TuningResult`); returns the executable."""
    if shutil.which("gcc") is None:
        raise RuntimeError("the C comparator needs gcc")
    directory = Path(directory or tempfile.mkdtemp(prefix="pad-c-comparator-"))
    params, ctl = tuning.params, tuning.controller
    (directory / "pad_gains.h").write_text(
        render_header(HeaderInputs.from_tuning(tuning, "benchmarks/c_comparator.py"))
    )
    for name, text in reference_sources().items():
        (directory / name).write_text(text)
    from pad_design.simulation import layout as lay
    from pad_design.simulation.model import PadModel  # the constants as the simulator sees them

    model = PadModel(params)
    p, pm = model.p[0], model.pm[:, 0]
    from pad_design import _equations as eq

    # the held V_d vector before t = 0 at the measured electric angle (VectorDrive.start)
    state = ctl.init_state(1)
    alpha0 = ctl.electric_angle(state.position + state.offset, np.zeros(1, np.float32))
    v_x0, v_y0 = eq.dq_to_xy(ctl.vd_v, 0.0, alpha0.astype(float))
    values = {  # in the order of CONSTANTS in the C
        "K": p[lay.P_K], "RHO": p[lay.P_RHO], "M_T": p[lay.P_M_T], "K_X": p[lay.P_K_X],
        "K_Y": p[lay.P_K_Y], "N": p[lay.P_N], "D": p[lay.P_D_MEAN], "TE_AMP": p[lay.P_TE_AMP],
        "TE_PHASE": p[lay.P_TE_PHASE], "J": pm[lay.M_J_SHAFT], "B": pm[lay.M_B_VISC],
        "T_COUL": pm[lay.M_T_COUL], "OMEGA_S": p[lay.P_OMEGA_S], "T_LOAD": pm[lay.M_TORQUE],
        "LEVER_MGL": pm[lay.M_LEVER_MASS] * STANDARD_GRAVITY_M_S2 * pm[lay.M_LEVER_LENGTH],
        "LEVER_ZERO": pm[lay.M_LEVER_ZERO], "TS": ctl.ts_s,
        "CPR_OVER_2PI": ctl.counts_per_rev / (2 * math.pi), "V_X0": float(v_x0[0]),
        "V_Y0": float(v_y0[0]),
    }  # fmt: skip
    src = _MAIN.replace(
        "@FUNCTIONS@",
        _c_function("engaged_shaft_acceleration", "shaft_acc")
        + _c_function("engaged_normal_force", "normal_force")
        + _mesh_function(),
    ).replace("@DELAY@", str(int(ctl.delay_samples)))
    (directory / "comparator.c").write_text(src)
    (directory / "constants.txt").write_text(" ".join(repr(float(v)) for v in values.values()))
    exe = directory / "comparator"
    firmware = [  # what a firmware defines before including pad_gains.h (the header checks)
        f"-DPAD_FIRMWARE_LOOP_HZ={round(1 / ctl.ts_s)}",
        f"-DPAD_FIRMWARE_ENCODER_CPR={ctl.counts_per_rev}",
        f"-DPAD_FIRMWARE_COUNTER_BITS={ctl.counter_bits}",
        f"-DPAD_FIRMWARE_DELAY_SAMPLES={ctl.delay_samples}",
    ]
    subprocess.run(
        ["gcc", *C_FLAGS, *firmware, "-o", str(exe), "comparator.c", "pad_controller.c", "-lm"],
        cwd=directory,
        check=True,
        capture_output=True,
        text=True,
    )
    return exe


def run_c(exe: Path, refs_rad_s: np.ndarray, duration_s: float, ts_s: float, *,
          substeps: int = 10, ramp_s: float = 0.1) -> tuple[np.ndarray, float]:  # fmt: skip
    """Run the comparator on one core: per member (final θ, final Ω, min F_N), and the
    seconds its loop took (measured inside the C program)."""
    n_total = max(round(duration_s / ts_s), 1)
    res = subprocess.run(
        [str(exe), str(len(refs_rad_s)), str(n_total), str(substeps), repr(float(ramp_s))],
        input=(exe.parent / "constants.txt").read_text()
        + "\n"
        + "\n".join(repr(float(r)) for r in refs_rad_s),
        capture_output=True,
        text=True,
        check=True,
    )
    out = np.array([[float(v) for v in line.split()] for line in res.stdout.splitlines()])
    return out, float(res.stderr.strip())
