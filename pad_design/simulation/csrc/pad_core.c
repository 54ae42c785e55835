/*
 * pad_core.c - the simulator's core: the PAD's switching model, RK4 over a control
 * period, the drive's sample and the recorded channels, for a batch of members.
 *
 * Why C, written by hand around printed equations: every equation comes from the
 * derivation (pad_equations.h, printed by sympy; the layout from layout.py), and what
 * is written here is the logic no derivation prints: the switching between the engaged
 * and the free ring at located events (pad_design/simulation/model.py documents it), the
 * classical RK4, the drive (encoder floor, output delay, limits, open-loop phase, V_d and
 * V_q overrides, given voltages), the loads and the recording. The controller is the
 * firmware's step (pad_steps.c). Built at install (setup.py), loaded with ctypes by
 * pad_design.simulation.kernel, which runs members on several threads (b0 .. b1).
 *
 * Arithmetic mirrors the Python reference where one exists (np.mod, Python's min/max
 * and round): the per-period loop of pad_design.simulation.integrate calls the same
 * core one period at a time, and tests/test_compiled_loop.py compares the two.
 */
#include <math.h>
#include <stddef.h>

#include "pad_core.h"
#include "pad_equations.h"
#include "pad_layout.h"

/* math.pi (M_PI is not standard C) */
#define PAD_PI 3.141592653589793

#ifndef PAD_CORE_SOURCE_HASH
#define PAD_CORE_SOURCE_HASH "unknown"
#endif

const char *pad_core_source_hash(void) { return PAD_CORE_SOURCE_HASH; }

/* the sizes of the structures Python lays out (pad_design.simulation.kernel checks them) */
int64_t pad_core_struct_size(int which)
{
    return which == 0   ? (int64_t)sizeof(pad_run_t)
           : which == 1 ? (int64_t)sizeof(pad_rt_gains_t)
                        : (int64_t)sizeof(pad_rt_q_gains_t);
}

/* Python's min(a, b) and max(a, b): the first unless the second is strictly beyond it */
static double py_min(double a, double b) { return (b < a) ? b : a; }
static double py_max(double a, double b) { return (b > a) ? b : a; }

/* numpy's float modulus: the sign of the divisor */
static double np_mod(double a, double b)
{
    double m = fmod(a, b);
    if (m != 0.0) {
        if ((b < 0.0) != (m < 0.0)) {
            m += b;
        }
    } else {
        m = copysign(0.0, b);
    }
    return m;
}

/* layout.wrap_angle: to (-pi, pi] */
static double wrap(double x) { return PAD_PI - np_mod(PAD_PI - x, 2.0 * PAD_PI); }

/* one member's view of the run's arrays */
typedef struct {
    const double *p; /* its row of constants */
    const double *pm;
    int64_t batch, b, n;
    int switching;
    double *summary;
    int64_t *counts;
    double *rec;
} member_t;

#define PM(m, row) ((m)->pm[(row) * (m)->batch + (m)->b])
#define SUM(m, row) ((m)->summary[(row) * (m)->batch + (m)->b])
#define CNT(m, row) ((m)->counts[(row) * (m)->batch + (m)->b])
#define REC(m, row) ((m)->rec[(row) * (m)->batch + (m)->b])

/* the load torque (constant + lever, printed: pad_eq_load_torque) and the shaft losses */
static void shaft_torques(const member_t *m, double theta, double omega, double *t_load,
                          double *t_loss)
{
    double lever_mass = PM(m, PAD_M_LEVER_MASS);
    if (lever_mass == 0.0) {
        *t_load = PM(m, PAD_M_TORQUE) + PM(m, PAD_M_USER);
    } else {
        *t_load = pad_eq_load_torque(theta, PM(m, PAD_M_TORQUE), lever_mass,
                                     PM(m, PAD_M_LEVER_LENGTH), PM(m, PAD_M_LEVER_ZERO),
                                     PAD_STANDARD_GRAVITY_M_S2) +
                  PM(m, PAD_M_USER);
    }
    double t_coulomb = PM(m, PAD_M_T_COUL);
    *t_loss = -PM(m, PAD_M_B_VISC) * omega -
              (t_coulomb == 0.0 ? 0.0 : t_coulomb * tanh(omega / m->p[PAD_P_OMEGA_S]));
}

static void gear_angle(const double *p, double theta, double *mesh)
{
    pad_eq_gear_angle(theta, p[PAD_P_K], p[PAD_P_TE_AMP], p[PAD_P_TE_PHASE], mesh);
}

/* The mesh at theta, mesh = (alpha, kappa, kappa'), with sin alpha and cos alpha, for one
   sine and cosine instead of two (they are most of the derivative's cost): alpha = u + dl
   with u = k theta + phi, the mesh error's argument, and dl = alpha - u (exact: Sterbenz);
   while |dl| <= 1/16 (with phi = 0, dl = eps sin u) the sine and cosine of dl are their
   Taylor series to dl^10 (the rest below 1e-20), and alpha's follow by the angle sum. */
static void mesh_at(const double *p, double theta, double *mesh, double *s_a, double *c_a)
{
    double u = p[PAD_P_K] * theta + p[PAD_P_TE_PHASE];
    double s_u = sin(u), c_u = cos(u);
    pad_eq_gear_angle_sc(theta, p[PAD_P_K], p[PAD_P_TE_AMP], s_u, c_u, mesh);
    double dl = mesh[0] - u;
    if (fabs(dl) <= 0.0625) {
        double d2 = dl * dl;
        /* (multiplications by the reciprocals: a division costs as much as ten) */
        double sd = dl * (1.0 - d2 * (1.0 / 6) * (1.0 - d2 * (1.0 / 20) *
                                                   (1.0 - d2 * (1.0 / 42) *
                                                              (1.0 - d2 * (1.0 / 72)))));
        double cd = 1.0 - d2 * 0.5 * (1.0 - d2 * (1.0 / 12) *
                                     (1.0 - d2 * (1.0 / 30) *
                                                (1.0 - d2 * (1.0 / 56) *
                                                           (1.0 - d2 * (1.0 / 90)))));
        *s_a = s_u * cd + c_u * sd;
        *c_a = c_u * cd - s_u * sd;
    } else {
        *s_a = sin(mesh[0]);
        *c_a = cos(mesh[0]);
    }
}

/* dx/dt of an engaged member (rigid model (13), mesh alpha = A(theta)); F_N, F_t out.
   The ring rows are its locked motion differentiated; re-projected after each step. */
static void engaged(const member_t *m, const double *x, double v_x, double v_y, double *out,
                    double *f_n, double *f_t)
{
    const double *p = m->p;
    double rho = p[PAD_P_RHO], m_t = p[PAD_P_M_T];
    double theta = x[4], omega = x[5];
    double t_load, t_loss, mesh[3], s, c;
    shaft_torques(m, theta, omega, &t_load, &t_loss);
    mesh_at(p, theta, mesh, &s, &c);
    double kappa = mesh[1], kappa_p = mesh[2];
    double k_x = p[PAD_P_K_X], k_y = p[PAD_P_K_Y], n = p[PAD_P_N], d = p[PAD_P_D_MEAN];
    double j = PM(m, PAD_M_J_SHAFT);
    double omega_dot = pad_eq_engaged_shaft_acceleration_sc(
        omega, kappa, kappa_p, v_x, v_y, t_load + t_loss, rho, m_t, j, k_x, k_y, n, d, s, c);
    if (f_n != NULL) { /* (an inner stage of the error-controlled step needs neither) */
        *f_n = pad_eq_engaged_normal_force_sc(omega, kappa, v_x, v_y, rho, m_t, k_x, k_y, n,
                                              s, c);
        *f_t = pad_eq_engaged_tooth_torque_sc(omega, kappa, kappa_p, v_x, v_y, omega_dot, rho,
                                              m_t, k_x, k_y, n, d, s, c) /
               rho;
    }
    double w = kappa * omega, wd = kappa * omega_dot + kappa_p * omega * omega;
    out[0] = -rho * w * s;
    out[1] = rho * w * c;
    out[2] = rho * (-w * w * c - wd * s);
    out[3] = rho * (-w * w * s + wd * c);
    out[4] = omega;
    out[5] = omega_dot;
    if (m->n > 6) { /* work integrals for the energy balance */
        out[6] = n * (v_x * out[0] + v_y * out[1]); /* electromechanical power N V.u' */
        out[7] = t_load * omega;
        out[8] = d * (rho * w) * (rho * w) - t_loss * omega;
    }
}

/* dx/dt of a member out of contact: the free ring (3) and the shaft with its load */
static void free_ring(const member_t *m, const double *x, double v_x, double v_y, double *out)
{
    const double *p = m->p;
    double omega = x[5], t_load, t_loss, acc[2];
    shaft_torques(m, x[4], omega, &t_load, &t_loss);
    pad_eq_ring_acceleration(x[0], x[1], x[2], x[3], v_x, v_y, 0.0, 0.0, p[PAD_P_M_T],
                             p[PAD_P_K_X], p[PAD_P_K_Y], p[PAD_P_N], p[PAD_P_D_X],
                             p[PAD_P_D_Y], acc);
    out[0] = x[2];
    out[1] = x[3];
    out[2] = acc[0];
    out[3] = acc[1];
    out[4] = omega;
    out[5] = (t_load + t_loss) / PM(m, PAD_M_J_SHAFT);
    if (m->n > 6) {
        out[6] = p[PAD_P_N] * (v_x * x[2] + v_y * x[3]);
        out[7] = t_load * omega;
        out[8] = p[PAD_P_D_X] * x[2] * x[2] + p[PAD_P_D_Y] * x[3] * x[3] - t_loss * omega;
    }
}

/* dx/dt in the member's mode; F_N, F_t (zero out of contact) unless f_n is NULL */
static void deriv(int is_engaged, const member_t *m, const double *x, double v_x, double v_y,
                  double *out, double *f_n, double *f_t)
{
    if (is_engaged) {
        engaged(m, x, v_x, v_y, out, f_n, f_t);
    } else {
        free_ring(m, x, v_x, v_y, out);
        if (f_n != NULL) {
            *f_n = 0.0;
            *f_t = 0.0;
        }
    }
}

/* put the ring of an engaged state on its orbit: u = rho(cos, sin)(alpha), u' = rho kappa W */
static void project(const double *p, double *x)
{
    double rho = p[PAD_P_RHO], mesh[3], s, c;
    mesh_at(p, x[4], mesh, &s, &c);
    double w = mesh[1] * x[5];
    x[0] = rho * c;
    x[1] = rho * s;
    x[2] = -rho * w * s;
    x[3] = rho * w * c;
}

#define W(row) (w + (row) * n_state)

/* one RK4 step of size h from x into xn in one mode; F_N, F_t at x. reuse: the first
   stage at x is already in W(7) with its (f_n, f_t) (the previous step's end state). */
static void rk4(int is_engaged, const member_t *m, const double *x, double v_x, double v_y,
                double h, double *w, double *xn, int reuse, double *f_n, double *f_t)
{
    int64_t n_state = m->n, i;
    double *k1 = W(1), *k2 = W(2), *k3 = W(3), *tmp = W(4), fn_, ft_;
    if (reuse) {
        for (i = 0; i < n_state; i++) {
            k1[i] = W(7)[i];
        }
    } else {
        deriv(is_engaged, m, x, v_x, v_y, k1, f_n, f_t);
    }
    for (i = 0; i < n_state; i++) {
        tmp[i] = x[i] + 0.5 * h * k1[i];
    }
    deriv(is_engaged, m, tmp, v_x, v_y, k2, &fn_, &ft_);
    for (i = 0; i < n_state; i++) {
        tmp[i] = x[i] + 0.5 * h * k2[i];
    }
    deriv(is_engaged, m, tmp, v_x, v_y, k3, &fn_, &ft_);
    for (i = 0; i < n_state; i++) {
        tmp[i] = x[i] + h * k3[i];
        k2[i] = k1[i] + 2.0 * (k2[i] + k3[i]); /* k2 is free once k3 is known */
    }
    deriv(is_engaged, m, tmp, v_x, v_y, k3, &fn_, &ft_); /* k3 now holds the last stage */
    for (i = 0; i < n_state; i++) {
        xn[i] = x[i] + (h / 6.0) * (k2[i] + k3[i]);
    }
    if (is_engaged) {
        project(m->p, xn);
    }
}

/* the engagement margin (N): the unilateral radial constraint holds while F_N >= 0 */
static double margin(double f_n) { return f_n; }

/* the free ring's unwrapped angle relative to the mesh A(theta) (electric rad) */
static void track(member_t *m, const double *x)
{
    double mesh[3];
    gear_angle(m->p, x[4], mesh);
    double e = wrap(atan2(x[1], x[0]) - mesh[0]);
    SUM(m, PAD_S_REL_ANGLE) += wrap(e - SUM(m, PAD_S_LAST_E));
    SUM(m, PAD_S_LAST_E) = e;
}

static double ring_energy(const double *p, double j, const double *x)
{
    return 0.5 * p[PAD_P_M_T] * (x[2] * x[2] + x[3] * x[3]) + 0.5 * j * x[5] * x[5] +
           0.5 * (p[PAD_P_K_X] * x[0] * x[0] + p[PAD_P_K_Y] * x[1] * x[1]);
}

/* re-engage at r = rho on the nearest tooth (plastic impact): the momentum along the
   constraint is conserved, (J + M_T kappa^2 rho^2) W+ = J W- + kappa M_T (u x u');
   returns the kinetic energy the impact dissipates (J) */
static double engage(member_t *m, double *x)
{
    const double *p = m->p;
    double rho = p[PAD_P_RHO], m_t = p[PAD_P_M_T], mesh[3];
    gear_angle(p, x[4], mesh);
    double kappa = mesh[1], j = PM(m, PAD_M_J_SHAFT);
    double teeth = nearbyint(SUM(m, PAD_S_REL_ANGLE) / (2.0 * PAD_PI)); /* half to even */
    if (teeth != 0.0) {
        CNT(m, PAD_C_NET_TEETH) += (int64_t)teeth;
        CNT(m, PAD_C_ALL_TEETH) += (int64_t)fabs(teeth);
        if (isnan(SUM(m, PAD_S_THETA_SLIP))) {
            SUM(m, PAD_S_THETA_SLIP) = x[4];
        }
    }
    /* the drop into the gap moves the ring on its orbit (theta kept), which changes the
       benders' energy when K_x != K_y: booked with the impact's loss */
    double e0 = ring_energy(p, j, x);
    double l_ring = m_t * (x[0] * x[3] - x[1] * x[2]);
    x[5] = (j * x[5] + kappa * l_ring) / (j + m_t * (kappa * rho) * (kappa * rho));
    project(p, x);
    return e0 - ring_energy(p, j, x);
}

static void separate(member_t *m)
{
    CNT(m, PAD_C_LOSSES) += 1;
    SUM(m, PAD_S_REL_ANGLE) = 0.0;
    SUM(m, PAD_S_LAST_E) = 0.0;
}

/* advance by h from xb into W(5), switching modes at located events. *reuse, *f_r, *t_r:
   the engaged derivative at xb is in W(7) (in), at the end state (out). Returns whether
   engaged after the step; *f_n0: F_N at the step's start. */
static int substep(member_t *m, int is_engaged, const double *xb, double vx, double vy,
                   double h, double *w, int *reuse, double *f_r, double *t_r, double *f_n0)
{
    int64_t n_state = m->n;
    double *xn = W(5), *xs = W(6), rho = m->p[PAD_P_RHO], f_t0, f_n1, f_t1, dummy_n, dummy_t;
    if (is_engaged) {
        *f_n0 = *f_r;
        f_t0 = *t_r;
        rk4(1, m, xb, vx, vy, h, w, xn, *reuse, f_n0, &f_t0);
        double m0 = margin(*f_n0);
        if (!m->switching || m0 >= 0.0) {
            deriv(1, m, xn, vx, vy, W(7), &f_n1, &f_t1); /* the next step's stage 1 */
            if (!m->switching || margin(f_n1) >= 0.0) {
                *reuse = 1;
                *f_r = f_n1;
                *t_r = f_t1;
                return 1;
            }
            double m1 = margin(f_n1);
            double frac = m0 / (m0 - m1); /* separation inside the step, located linearly */
            rk4(1, m, xb, vx, vy, frac * h, w, xs, 0, &dummy_n, &dummy_t);
            separate(m);
            rk4(0, m, xs, vx, vy, (1.0 - frac) * h, w, xn, 0, &dummy_n, &dummy_t);
            track(m, xn);
            SUM(m, PAD_S_FREE_TIME) += (1.0 - frac) * h;
            *reuse = 0;
            return 0;
        }
        separate(m); /* out of contact from the start of the step */
    }
    *f_n0 = 0.0;
    *reuse = 0;
    rk4(0, m, xb, vx, vy, h, w, xn, 0, &dummy_n, &dummy_t);
    if (m->switching) {
        double r0 = hypot(xb[0], xb[1]), r1 = hypot(xn[0], xn[1]);
        if (r1 >= rho) { /* back in contact inside the step: locate r = rho, engage */
            double frac = (r1 > r0) ? py_min(py_max((rho - r0) / (r1 - r0), 0.0), 1.0) : 0.0;
            SUM(m, PAD_S_FREE_TIME) += frac * h;
            rk4(0, m, xb, vx, vy, frac * h, w, xs, 0, &dummy_n, &dummy_t);
            track(m, xs);
            double loss = engage(m, xs);
            if (n_state > 6) {
                xs[8] += loss; /* the impact's loss joins the dissipated work */
            }
            rk4(1, m, xs, vx, vy, (1.0 - frac) * h, w, xn, 0, &dummy_n, &dummy_t);
            return 1;
        }
        SUM(m, PAD_S_FREE_TIME) += h;
        track(m, xn);
    }
    return 0;
}

/* RK4 over one control period for the member, its state in W(0) (updated in place);
   returns whether engaged at the end. rec gets the period's F_N minimum and trapezoidal
   mean (0 while free) and the relative angle and ring radius at its start. */
static int advance_member(member_t *m, double *w, int64_t substeps, double h, double vx,
                          double vy, int is_engaged)
{
    int64_t n_state = m->n, s, i;
    double *xb = W(0), *xn = W(5);
    REC(m, PAD_R_REL_ANGLE) = is_engaged ? 0.0 : SUM(m, PAD_S_REL_ANGLE);
    REC(m, PAD_R_RADIUS) = hypot(xb[0], xb[1]);
    double fn_min = INFINITY, fn_sum = 0.0, f_r = 0.0, t_r = 0.0, f_n0;
    int reuse = 0;
    for (s = 0; s < substeps; s++) {
        is_engaged = substep(m, is_engaged, xb, vx, vy, h, w, &reuse, &f_r, &t_r, &f_n0);
        fn_sum += (s == 0) ? 0.5 * f_n0 : f_n0;
        fn_min = py_min(fn_min, f_n0);
        for (i = 0; i < n_state; i++) {
            xb[i] = xn[i];
        }
    }
    if (is_engaged && !reuse) {
        deriv(1, m, xb, vx, vy, W(7), &f_r, &t_r);
    }
    /* switching, a negative multiplier means the ring leaves at once: no contact force */
    double f_end = is_engaged ? (m->switching ? py_max(f_r, 0.0) : f_r) : 0.0;
    fn_min = py_min(fn_min, f_end);
    REC(m, PAD_R_FN_MIN) = fn_min;
    REC(m, PAD_R_FN_MEAN) = (fn_sum + 0.5 * f_end) / (double)substeps;
    SUM(m, PAD_S_MIN_FN) = py_min(SUM(m, PAD_S_MIN_FN), fn_min);
    return is_engaged;
}

/* ---- the error-controlled step: Dormand-Prince 5(4), the contact's events located ---- */

/* Dormand & Prince (1980): the stages (nodes 0, 1/5, 3/10, 4/5, 8/9, 1, 1), 5th-order
   weights and the error weights (5th - 4th order); the last stage is the derivative at
   the new state (FSAL) */
static const double DP_A[7][6] = {
    {0},
    {1.0 / 5},
    {3.0 / 40, 9.0 / 40},
    {44.0 / 45, -56.0 / 15, 32.0 / 9},
    {19372.0 / 6561, -25360.0 / 2187, 64448.0 / 6561, -212.0 / 729},
    {9017.0 / 3168, -355.0 / 33, 46732.0 / 5247, 49.0 / 176, -5103.0 / 18656},
    {35.0 / 384, 0.0, 500.0 / 1113, 125.0 / 192, -2187.0 / 6784, 11.0 / 84},
};
static const double DP_E[7] = {71.0 / 57600,      0.0,         -71.0 / 16695, 71.0 / 1920,
                               -17253.0 / 339200, 22.0 / 525, -1.0 / 40};

/* one Dormand-Prince step of size h from x (its derivative in W(1)) in one mode: the new
   state in W(9), its derivative in W(8) with F_N at it; returns the error norm: the
   largest component error times scale[i], 1 / (tol times the component's scale): an
   electric radian for theta, 1 rad/s for Omega, rho and rho*omega_x for the free ring
   (the engaged ring rows follow theta; the work integrals are not controlled) */
static double dp_step(int is_engaged, const member_t *m, const double *x, double v_x,
                      double v_y, double h, double *w, const double *scale, double *f_n1)
{
    int64_t n_state = m->n, i, s, j;
    /* engaged, the ring rows follow theta: they are left as they are (put on the orbit
       at the period's end and at events) */
    int64_t i0 = is_engaged ? 4 : 0;
    double *k[7], *tmp = W(10), *xn = W(9), f_n, f_t;
    k[0] = W(1);
    for (s = 1; s < 7; s++) {
        k[s] = W(1 + s); /* k[6] is W(7) ... the derivative at xn goes to W(8) below */
    }
    for (i = 0; i < i0; i++) {
        tmp[i] = x[i];
        xn[i] = x[i];
    }
    for (s = 1; s < 7; s++) {
        for (i = i0; i < n_state; i++) {
            double acc = 0.0;
            for (j = 0; j < s; j++) {
                acc += DP_A[s][j] * k[j][i];
            }
            tmp[i] = x[i] + h * acc;
        }
        if (s == 6) {
            for (i = i0; i < n_state; i++) {
                xn[i] = tmp[i];
            }
        }
        deriv(is_engaged, m, tmp, v_x, v_y, k[s], s == 6 ? &f_n : NULL, &f_t);
    }
    *f_n1 = f_n;
    for (i = 0; i < n_state; i++) {
        W(8)[i] = k[6][i];
    }
    double err = 0.0;
    for (i = i0; i < 6; i++) {
        double e = 0.0;
        for (s = 0; s < 7; s++) {
            e += DP_E[s] * k[s][i];
        }
        e = fabs(h * e) * scale[i];
        if (!(e <= err)) { /* (a NaN is kept: the step is rejected) */
            err = e;
        }
    }
    /* (the engaged ring rows are put on the orbit at the period's end and at events:
       nothing engaged depends on them, only the work integrals) */
    return err;
}

/* Dormand-Prince's own continuous extension (Hairer, Norsett & Wanner, dopri5): the state
   at fraction tau of the last dp_step from x0 to x1 (its stages in W(1) .. W(7)), of 4th
   order like the step's error estimate */
static const double DP_D[7] = {-12715105075.0 / 11282082432.0, 0.0,
                               87487479700.0 / 32700410799.0,  -10690763975.0 / 1880347072.0,
                               701980252875.0 / 199316789632.0, -1453857185.0 / 822651844.0,
                               69997945.0 / 29380423.0};

static void dense(int64_t n_state, const double *x0, const double *x1, const double *w,
                  double h, double tau, double *out)
{
    double t1 = 1.0 - tau;
    for (int64_t i = 0; i < n_state; i++) {
        double r2 = x1[i] - x0[i], r3 = h * W(1)[i] - r2;
        double r4 = r2 - h * W(7)[i] - r3, r5 = 0.0;
        for (int s = 0; s < 7; s++) {
            r5 += DP_D[s] * W(1 + s)[i];
        }
        out[i] = x0[i] + tau * (r2 + t1 * (r3 + tau * (r4 + t1 * h * r5)));
    }
}

/* the event's fraction of the step: g(0) and g(1) of opposite signs; Illinois on the
   continuous extension. which: 0 the normal force (engaged), 1 r - rho (free) */
static double locate(const member_t *m, int which, const double *x0, const double *x1,
                     double h, double g0, double g1, double v_x, double v_y, double *w)
{
    int64_t n_state = m->n;
    double *probe = W(11), *scratch = W(12), a = 0.0, b = 1.0, ga = g0, gb = g1, tau = 1.0;
    int side = 0;
    for (int it = 0; it < 60 && (b - a) * h > 1e-13; it++) {
        tau = (a * gb - b * ga) / (gb - ga);
        if (!(tau > a && tau < b)) {
            tau = 0.5 * (a + b);
        }
        dense(n_state, x0, x1, w, h, tau, probe);
        double g, f_n, f_t;
        if (which == 0) {
            deriv(1, m, probe, v_x, v_y, scratch, &f_n, &f_t);
            g = margin(f_n);
        } else {
            g = hypot(probe[0], probe[1]) - m->p[PAD_P_RHO];
        }
        if ((g < 0.0) == (gb < 0.0)) {
            b = tau;
            gb = g;
            if (side == -1) {
                ga *= 0.5;
            }
            side = -1;
        } else {
            a = tau;
            ga = g;
            if (side == 1) {
                gb *= 0.5;
            }
            side = 1;
        }
    }
    return b; /* the first point past the event (within 1e-13 s) */
}

/* one control period of member b (state in W(0)) by the error-controlled step; the step
   size carries over from period to period (S_STEP). Records as advance_member: F_N's
   minimum (0 once the ring has left) and its trapezoidal mean over the accepted steps. A
   separation (F_N < 0 at a step's end, or at its start after an impact) and a
   re-engagement (r = rho) are located on the continuous extension, the step retaken to
   them; at most MAX_EVENTS per period (a chattering contact), after which the period
   ends in the mode it is in. */
#define MAX_EVENTS 100
static int adaptive_member(member_t *m, double *w, double ts, double vx, double vy,
                           int is_engaged, double tol)
{
    int64_t n_state = m->n, i;
    double *x = W(0), *f0 = W(1), *x1 = W(9), *f1 = W(8), *xs = W(13);
    const double *p = m->p;
    double rho = p[PAD_P_RHO], f_t, fn0, fn1, t = 0.0;
    double ring_v = rho * sqrt(p[PAD_P_K_X] / p[PAD_P_M_T]);
    double scale[6] = {1.0 / (tol * rho),    1.0 / (tol * rho), 1.0 / (tol * ring_v),
                       1.0 / (tol * ring_v), p[PAD_P_K] / tol,  1.0 / tol};
    double h = SUM(m, PAD_S_STEP) > 0.0 ? SUM(m, PAD_S_STEP) : 0.25 * ts;
    REC(m, PAD_R_REL_ANGLE) = is_engaged ? 0.0 : SUM(m, PAD_S_REL_ANGLE);
    REC(m, PAD_R_RADIUS) = hypot(x[0], x[1]);
    deriv(is_engaged, m, x, vx, vy, f0, &fn0, &f_t);
    if (is_engaged && m->switching && margin(fn0) < 0.0) {
        separate(m); /* out of contact from the start of the period */
        is_engaged = 0;
        deriv(0, m, x, vx, vy, f0, &fn0, &f_t);
    }
    if (!is_engaged) {
        fn0 = 0.0;
    }
    double fn_min = fn0, fn_int = 0.0;
    int events = 0; /* switches this period: at most MAX_EVENTS, then it ends as it is */
    while (t < ts) {
        if (is_engaged && m->switching && margin(fn0) < 0.0 && events < MAX_EVENTS) {
            separate(m); /* the contact cannot hold here (after an impact): it leaves now */
            events++;
            is_engaged = 0;
            deriv(0, m, x, vx, vy, f0, &fn0, &f_t);
            fn0 = 0.0;
            fn_min = py_min(fn_min, 0.0);
        }
        /* the rest of the period in equal steps no longer than h (no sliver at its end) */
        double rest = ts - t, step = rest / ceil(rest / h * (1.0 - 1e-9));
        double err = dp_step(is_engaged, m, x, vx, vy, step, w, scale, &fn1);
        if (isnan(err)) { /* a non-finite state or voltage: the period ends with it (the */
            for (i = 0; i < n_state; i++) { /* caller reports a non-finite state) */
                x[i] = x1[i];
            }
            break;
        }
        if (!(err <= 1.0) && step > 1e-9 * ts) { /* rejected, until the step is tiny */
            h = step * py_max(0.2, 0.9 * pow(err, -0.2));
            continue;
        }
        double grow = (err > 0.0) ? py_min(5.0, 0.9 * pow(err, -0.2)) : 5.0;
        h = py_min(py_max(step * grow, h), ts); /* (a step shortened to fit keeps h) */
        if (err > 0.5) {
            h = py_min(h, step * grow);
        }
        double tau = -1.0;
        if (m->switching && events < MAX_EVENTS) {
            if (is_engaged && margin(fn1) < 0.0) {
                tau = locate(m, 0, x, x1, step, margin(fn0), margin(fn1), vx, vy, w);
            } else if (!is_engaged && hypot(x1[0], x1[1]) >= rho) {
                double g0 = hypot(x[0], x[1]) - rho, g1 = hypot(x1[0], x1[1]) - rho;
                if (g0 >= 0.0 && x[0] * x[2] + x[1] * x[3] > 1e-6 * rho * hypot(x[2], x[3])) {
                    tau = 0.0; /* on the orbit and moving out: back in contact at once */
                } else { /* (on the orbit moving in, it dipped inside and came back) */
                    tau = locate(m, 1, x, x1, step, py_min(g0, -1e-300), g1, vx, vy, w);
                }
            }
        }
        if (tau < 0.0) { /* no event: accept the step */
            fn1 = is_engaged ? fn1 : 0.0;
            fn_int += 0.5 * (fn0 + fn1) * step;
            fn_min = py_min(fn_min, is_engaged && m->switching ? py_max(fn1, 0.0) : fn1);
            for (i = 0; i < n_state; i++) {
                x[i] = x1[i];
                f0[i] = f1[i];
            }
            if (!is_engaged) {
                SUM(m, PAD_S_FREE_TIME) += step;
                track(m, x);
            }
            fn0 = fn1;
            t += step;
            continue;
        }
        /* an event at tau*step: step there in the old mode, switch, go on from it */
        double part = tau * step, fn_part;
        if (part > 0.0) {
            dp_step(is_engaged, m, x, vx, vy, part, w, scale, &fn_part);
            for (i = 0; i < n_state; i++) {
                xs[i] = x1[i];
            }
        } else {
            for (i = 0; i < n_state; i++) {
                xs[i] = x[i];
            }
        }
        if (is_engaged) { /* separation: F_N falls to 0 here */
            project(m->p, xs);
            fn_int += 0.5 * fn0 * part;
            fn_min = py_min(fn_min, 0.0);
            separate(m);
            is_engaged = 0;
        } else { /* re-engagement at r = rho: the impact */
            SUM(m, PAD_S_FREE_TIME) += part;
            track(m, xs);
            double loss = engage(m, xs);
            if (n_state > 6) {
                xs[8] += loss;
            }
            is_engaged = 1;
        }
        events++;
        for (i = 0; i < n_state; i++) {
            x[i] = xs[i];
        }
        deriv(is_engaged, m, x, vx, vy, f0, &fn0, &f_t);
        if (!is_engaged) {
            fn0 = 0.0;
        } else if (!m->switching || margin(fn0) >= 0.0) {
            fn_min = py_min(fn_min, fn0); /* (a negative one leaves at the loop's top) */
        }
        t += part;
    }
    if (is_engaged) {
        project(m->p, x);
    }
    SUM(m, PAD_S_STEP) = h;
    REC(m, PAD_R_FN_MIN) = fn_min;
    REC(m, PAD_R_FN_MEAN) = fn_int / ts;
    SUM(m, PAD_S_MIN_FN) = py_min(SUM(m, PAD_S_MIN_FN), fn_min);
    return is_engaged;
}

/* one control period by the run's integrator: fixed-step RK4, or error-controlled */
static int period(const pad_run_t *run, member_t *m, double *w, double vx, double vy,
                  int is_engaged)
{
    if (run->tolerance > 0.0) {
        return adaptive_member(m, w, run->h * (double)run->substeps, vx, vy, is_engaged,
                               run->tolerance);
    }
    return advance_member(m, w, run->substeps, run->h, vx, vy, is_engaged);
}

static member_t member_of(const pad_run_t *run, int64_t b)
{
    member_t m;
    m.p = run->p + b * PAD_P_COUNT;
    m.pm = run->pm;
    m.batch = run->batch;
    m.b = b;
    m.n = run->n_state;
    m.switching = run->kind == PAD_KIND_FLEX && run->p[PAD_P_ENABLED] != 0.0;
    m.summary = run->summary;
    m.counts = run->counts;
    m.rec = run->rec;
    return m;
}

static void load_member(const pad_run_t *run, int64_t b, double *w)
{
    for (int64_t i = 0; i < run->n_state; i++) {
        w[i] = run->x[i * run->batch + b];
    }
}

static void store_member(const pad_run_t *run, int64_t b, const double *w)
{
    for (int64_t i = 0; i < run->n_state; i++) {
        run->x[i * run->batch + b] = w[i];
    }
}

void pad_core_advance_period(const pad_run_t *run, const double *v_x, const double *v_y,
                             int64_t b0, int64_t b1)
{
    for (int64_t b = b0; b < b1; b++) {
        member_t m = member_of(run, b);
        double *w = run->work + b * PAD_W_ROWS * run->n_state;
        load_member(run, b, w);
        int e = period(run, &m, w, v_x[b], v_y[b], run->mode[b] == 1);
        run->mode[b] = e ? 1 : 0;
        store_member(run, b, w);
    }
}

/* ---- the whole trajectory: drive, controller step, RK4 and recording in one call ---- */

/* a tabulated schedule at sample n for member b: scale[b] * table[min(n, last), b or 0] */
static double schedule(const pad_run_t *run, int which, int64_t n, int64_t b)
{
    int64_t rows = run->table_rows[which], cols = run->table_cols[which];
    int64_t row = (n < rows - 1) ? n : rows - 1;
    int64_t col = (cols > 1) ? b : 0;
    return run->scale[which][b] * run->table[which][row * cols + col];
}

static double clip(double v, double lim) { return py_min(py_max(v, -lim), lim); }

/* what a counter of these gains reads for the shaft count c (int64): modulo its modulus,
   or its low 32 bits (a 16-bit counter's step keeps the low 16) */
static uint32_t counter_reading(const pad_rt_gains_t *g, int64_t c)
{
    if (g->counter_modulus > 0) {
        int64_t r = c % g->counter_modulus;
        return (uint32_t)(r < 0 ? r + g->counter_modulus : r);
    }
    return (uint32_t)(uint64_t)c;
}

static int32_t mod_cpr(int64_t x, int32_t cpr)
{
    int64_t r = x % cpr;
    return (int32_t)(r < 0 ? r + cpr : r);
}

/* member b's controller state from / to the integer rows (PAD_CS_*, cstate's layout) and
   the fault word; the integrators are the callers' */
static void ctrl_load(pad_core_ctrl_t *ctrl, const pad_rt_gains_t *g, const int64_t *ints,
                      const uint8_t *fault, int64_t batch, int64_t b)
{
    ctrl->last_counts = counter_reading(g, ints[PAD_CS_LAST * batch + b]);
    ctrl->position_counts = mod_cpr(ints[PAD_CS_POSITION * batch + b], g->cpr);
    ctrl->offset_counts = mod_cpr(ints[PAD_CS_OFFSET * batch + b], g->cpr);
    ctrl->hold_counts = mod_cpr(ints[PAD_CS_HOLD * batch + b], g->cpr);
    ctrl->hold_frac = (int32_t)ints[PAD_CS_HOLD_FRAC * batch + b];
    ctrl->hold_rate = (int32_t)ints[PAD_CS_HOLD_RATE * batch + b];
    ctrl->stuck_samples = (int32_t)ints[PAD_CS_STUCK * batch + b];
    ctrl->stall_samples = (int32_t)ints[PAD_CS_STALL * batch + b];
    ctrl->last_delta = (int32_t)ints[PAD_CS_LAST_DELTA * batch + b];
    ctrl->fault = fault[b];
}

static void ctrl_store(const pad_core_ctrl_t *ctrl, int64_t *ints, uint8_t *fault,
                       int64_t batch, int64_t b, int64_t c_now)
{
    ints[PAD_CS_POSITION * batch + b] = ctrl->position_counts;
    ints[PAD_CS_HOLD * batch + b] = ctrl->hold_counts;
    ints[PAD_CS_HOLD_FRAC * batch + b] = ctrl->hold_frac;
    ints[PAD_CS_HOLD_RATE * batch + b] = ctrl->hold_rate;
    ints[PAD_CS_STUCK * batch + b] = ctrl->stuck_samples;
    ints[PAD_CS_STALL * batch + b] = ctrl->stall_samples;
    ints[PAD_CS_LAST_DELTA * batch + b] = ctrl->last_delta;
    ints[PAD_CS_LAST * batch + b] = c_now;
    fault[b] = (uint8_t)ctrl->fault;
}

/* one step of member b's controller on the run's state arrays; out = (V_x, V_y, V_q);
   with q_gains the fixed-point step, its integrator in the run's q_integrator */
static void controller_step(const pad_run_t *run, pad_core_step_fn step,
                            const pad_rt_gains_t *g, int64_t b, int64_t c_now, float ref,
                            float *out)
{
    pad_core_ctrl_t ctrl;
    ctrl_load(&ctrl, g, run->cstate, run->fault, run->batch, b);
    ctrl.integrator_q = run->q_gains ? run->q_integrator[b] : 0;
    ctrl.integrator_v = run->integrator[b];
    pad_rt = g;
    pad_rt_q = run->q_gains;
    pad_rt_modulus_less_1 = g->counter_modulus - 1;
    step(&ctrl, counter_reading(g, c_now), ref, out);
    run->integrator[b] = ctrl.integrator_v;
    if (run->q_gains) {
        run->q_integrator[b] = ctrl.integrator_q;
    }
    ctrl_store(&ctrl, run->cstate, run->fault, run->batch, b, c_now);
}

static void member_trajectory(const pad_run_t *run, int64_t b, int64_t n0, int64_t n1,
                              double *w)
{
    const double *dc = run->dc;
    int64_t batch = run->batch, delay = run->delay, n;
    double k_gear = dc[PAD_D_K], ts_cpr = dc[PAD_D_CPR_OVER_2PI], v_lim = dc[PAD_D_V_LIMIT];
    double two_pi_ts = dc[PAD_D_TWO_PI_TS];
    member_t m = member_of(run, b);
    int is_engaged = run->mode[b] == 1;
    pad_rt_gains_t gains_vd = *run->gains_vd; /* V_d per member and sample */
    pad_core_step_fn step = run->step                ? run->step
                            : run->q_gains != NULL ? pad_core_builtin_q_step(run->q_gains)
                                                   : pad_core_builtin_step(run->gains);
    pad_core_step_fn step_vd = run->step ? run->step : pad_core_builtin_step(&gains_vd);
    double *env = run->envelope, *q = run->queue, *ch = run->channels;
#define ENV(row) env[(row) * batch + b]
#define QUEUE(row, slot) q[((row) * delay + (slot)) * batch + b]
#define CHAN(row, j) ch[((row) * run->n_rec + (j)) * batch + b]
    for (n = n0; n < n1; n++) {
        double theta = w[4], omega = w[5], v_x, v_y, v_q, angle;
        int limited;
        if (run->drive_kind == PAD_DRIVE_VECTOR) {
            float out[3], ref = (float)schedule(run, 0, n, b);
            if (dc[PAD_D_USE_VQ] != 0.0) { /* VqDrive: the integrator holds the command */
                run->integrator[b] = (float)schedule(run, 2, n, b);
            }
            int64_t c_now = (int64_t)floor(theta * ts_cpr) *
                                run->cstate[PAD_CS_DIRECTION * batch + b] +
                            run->cstate[PAD_CS_ZERO * batch + b];
            if (dc[PAD_D_USE_VD] != 0.0) {
                gains_vd.vd = (float)schedule(run, 1, n, b);
                controller_step(run, step_vd, &gains_vd, b, c_now, ref, out);
            } else {
                controller_step(run, step, run->gains, b, c_now, ref, out);
            }
            limited = fabs((double)out[2]) >= dc[PAD_D_VQ_LIMIT] ||
                      fabs((double)out[0]) >= v_lim || fabs((double)out[1]) >= v_lim;
            v_x = out[0];
            v_y = out[1];
            v_q = out[2];
            angle = atan2(v_y, v_x);
        } else if (run->drive_kind == PAD_DRIVE_OPEN) {
            double psi = ENV(PAD_E_PSI), amp = schedule(run, 1, n, b);
            v_x = amp * cos(psi);
            v_y = amp * sin(psi);
            limited = fabs(v_x) > v_lim || fabs(v_y) > v_lim;
            v_x = clip(v_x, v_lim);
            v_y = clip(v_y, v_lim);
            ENV(PAD_E_PSI) = psi + two_pi_ts * schedule(run, 0, n, b);
            angle = psi;
            v_q = NAN;
        } else { /* PAD_DRIVE_VOLTAGE */
            v_x = clip(schedule(run, 0, n, b), v_lim);
            v_y = clip(schedule(run, 1, n, b), v_lim);
            limited = fabs(v_x) >= v_lim || fabs(v_y) >= v_lim;
            angle = atan2(v_y, v_x);
            v_q = NAN;
        }
        double out_x, out_y, out_a, out_q;
        int out_l;
        if (delay > 0) { /* the output computed now is applied `delay` periods later */
            int64_t slot = n % delay;
            out_x = QUEUE(PAD_Q_V_X, slot);
            out_y = QUEUE(PAD_Q_V_Y, slot);
            out_a = QUEUE(PAD_Q_ANGLE, slot);
            out_l = QUEUE(PAD_Q_LIMIT, slot) != 0.0;
            out_q = QUEUE(PAD_Q_V_Q, slot);
            QUEUE(PAD_Q_V_X, slot) = v_x;
            QUEUE(PAD_Q_V_Y, slot) = v_y;
            QUEUE(PAD_Q_ANGLE, slot) = angle;
            QUEUE(PAD_Q_LIMIT, slot) = limited ? 1.0 : 0.0;
            QUEUE(PAD_Q_V_Q, slot) = v_q;
        } else {
            out_x = v_x;
            out_y = v_y;
            out_a = angle;
            out_l = limited;
            out_q = v_q;
        }
        double da = out_a - k_gear * theta;
        if (run->drive_kind == PAD_DRIVE_VECTOR) {
            da = PAD_PI - np_mod(PAD_PI - da, 2.0 * PAD_PI);
        }
        ENV(PAD_E_DA_MIN) = py_min(ENV(PAD_E_DA_MIN), da);
        ENV(PAD_E_DA_MAX) = py_max(ENV(PAD_E_DA_MAX), da);
        if (out_l) {
            run->limit_steps[b] += 1;
        }
        int keep = run->record_every > 0 && n % run->record_every == 0;
        int64_t j = run->record_every > 0 ? n / run->record_every : 0;
        if (keep) {
            CHAN(0, j) = theta;
            CHAN(1, j) = omega;
            CHAN(4, j) = da;
            CHAN(5, j) = out_x;
            CHAN(6, j) = out_y;
            CHAN(7, j) = out_q;
        }
        is_engaged = period(run, &m, w, out_x, out_y, is_engaged);
        if (keep) {
            CHAN(2, j) = REC(&m, PAD_R_FN_MIN);
            CHAN(3, j) = REC(&m, PAD_R_FN_MEAN);
            CHAN(8, j) = REC(&m, PAD_R_REL_ANGLE);
            CHAN(9, j) = REC(&m, PAD_R_RADIUS);
        }
    }
#undef ENV
#undef QUEUE
#undef CHAN
    run->mode[b] = is_engaged ? 1 : 0;
}

void pad_core_run_periods(const pad_run_t *run, int64_t n0, int64_t n1, int64_t b0, int64_t b1)
{
    for (int64_t b = b0; b < b1; b++) {
        double *w = run->work + b * PAD_W_ROWS * run->n_state;
        load_member(run, b, w);
        member_trajectory(run, b, n0, n1, w);
        store_member(run, b, w);
    }
}

void pad_core_derivatives(const pad_run_t *run, const double *v_x, const double *v_y,
                          double *out)
{
    for (int64_t b = 0; b < run->batch; b++) {
        member_t m = member_of(run, b);
        double *w = run->work + b * PAD_W_ROWS * run->n_state, f_n, f_t;
        load_member(run, b, w);
        deriv(run->mode[b] == 1, &m, w, v_x[b], v_y[b], w + run->n_state, &f_n, &f_t);
        for (int64_t i = 0; i < run->n_state; i++) {
            out[i * run->batch + b] = w[run->n_state + i];
        }
    }
}

void pad_core_contact(const pad_run_t *run, const double *v_x, const double *v_y, double *out)
{
    int64_t batch = run->batch;
    for (int64_t b = 0; b < batch; b++) {
        member_t m = member_of(run, b);
        double *w = run->work + b * PAD_W_ROWS * run->n_state, f_n, f_t;
        load_member(run, b, w);
        deriv(run->mode[b] == 1, &m, w, v_x[b], v_y[b], w + run->n_state, &f_n, &f_t);
        out[b] = hypot(w[0], w[1]);
        out[batch + b] = f_n;
        out[2 * batch + b] = f_t;
        out[3 * batch + b] = margin(f_n);
    }
}

void pad_core_step_q_batch(const pad_rt_q_gains_t *gains, int64_t batch, int32_t *integrator,
                           int64_t *ints, uint8_t *fault, const int64_t *counts,
                           const float *omega_ref, float *v_x, float *v_y, float *v_q,
                           pad_core_step_fn step)
{
    pad_rt_gains_t g; /* the counter's reading, as the float step's */
    g.counter_modulus = gains->counter_modulus;
    g.cpr = gains->cpr;
    pad_rt_q = gains;
    pad_rt_modulus_less_1 = gains->counter_modulus - 1;
    if (step == NULL) {
        step = pad_core_builtin_q_step(gains);
    }
    for (int64_t b = 0; b < batch; b++) {
        pad_core_ctrl_t ctrl;
        float out[3];
        ctrl_load(&ctrl, &g, ints, fault, batch, b);
        ctrl.integrator_q = integrator[b];
        ctrl.integrator_v = 0.0f;
        step(&ctrl, counter_reading(&g, counts[b]), omega_ref[b], out);
        integrator[b] = ctrl.integrator_q;
        ctrl_store(&ctrl, ints, fault, batch, b, counts[b]);
        v_x[b] = out[0];
        v_y[b] = out[1];
        v_q[b] = out[2];
    }
}

void pad_core_step_batch(const pad_rt_gains_t *gains, const float *vd, int64_t batch,
                         float *integrator, int64_t *ints, uint8_t *fault,
                         const int64_t *counts, const float *omega_ref, float *v_x, float *v_y,
                         float *v_q, pad_core_step_fn step)
{
    pad_rt_gains_t g = *gains;
    for (int64_t b = 0; b < batch; b++) {
        pad_core_ctrl_t ctrl;
        float out[3];
        g.vd = vd[b];
        ctrl_load(&ctrl, &g, ints, fault, batch, b);
        ctrl.integrator_q = 0;
        ctrl.integrator_v = integrator[b];
        pad_rt = &g;
        pad_rt_modulus_less_1 = g.counter_modulus - 1;
        (step ? step : pad_core_builtin_step(&g))(&ctrl, counter_reading(&g, counts[b]),
                                                 omega_ref[b], out);
        integrator[b] = ctrl.integrator_v;
        ctrl_store(&ctrl, ints, fault, batch, b, counts[b]);
        v_x[b] = out[0];
        v_y[b] = out[1];
        v_q[b] = out[2];
    }
}

void pad_core_align_batch(const pad_rt_gains_t *gains, const pad_rt_q_gains_t *q_gains,
                          int64_t batch, float *integrator, int32_t *q_integrator,
                          int64_t *ints, uint8_t *fault, int64_t *align, const int64_t *counts,
                          float *v_x, float *v_y, int32_t *status, pad_core_align_fn fn)
{
    pad_rt_gains_t g = *gains;
    if (q_gains != NULL) { /* the counter's reading, as the float step's */
        g.counter_modulus = q_gains->counter_modulus;
        g.cpr = q_gains->cpr;
        pad_rt_q = q_gains;
    }
    pad_rt = &g;
    pad_rt_modulus_less_1 = g.counter_modulus - 1;
    if (fn == NULL) {
        fn = (q_gains != NULL) ? pad_core_builtin_q_align(q_gains) : pad_core_builtin_align(&g);
    }
    for (int64_t b = 0; b < batch; b++) {
        pad_core_ctrl_t ctrl;
        pad_core_align_t al;
        float out[2];
        ctrl_load(&ctrl, &g, ints, fault, batch, b);
        ctrl.integrator_v = integrator[b];
        ctrl.integrator_q = q_integrator[b];
        al.phase = align[0 * batch + b];
        al.n = align[1 * batch + b];
        al.rest = align[2 * batch + b];
        al.mark = align[3 * batch + b];
        al.base = align[4 * batch + b];
        status[b] = fn(&ctrl, &al, counter_reading(&g, counts[b]), out);
        integrator[b] = ctrl.integrator_v;
        q_integrator[b] = ctrl.integrator_q;
        ints[PAD_CS_OFFSET * batch + b] = ctrl.offset_counts;
        ctrl_store(&ctrl, ints, fault, batch, b, counts[b]);
        align[0 * batch + b] = al.phase;
        align[1 * batch + b] = al.n;
        align[2 * batch + b] = al.rest;
        align[3 * batch + b] = al.mark;
        align[4 * batch + b] = al.base;
        v_x[b] = out[0];
        v_y[b] = out[1];
    }
}
