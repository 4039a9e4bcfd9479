/* single_track_nonlinear: planar single-track model with nonlinear tyres.
 * Body-frame rigid-body equations (Pacejka, Tire and Vehicle Dynamics, 3rd ed., 2012,
 * Sec. 1.3.1; Rajamani 2012, Sec. 2.3), states [x, y, psi, v, r, dvx], vx = U + dvx:
 *   m (vx' - v r) = F_x - F_yf sin(delta)
 *   m (v' + vx r) = F_yf cos(delta) + F_yr + F_w
 *   Iz r'         = a F_yf cos(delta) - b F_yr + l_w F_w
 *   x' = vx cos(psi) - v sin(psi),   y' = vx sin(psi) + v cos(psi),   psi' = r
 * Slip angles (large-angle form, atan2 so that vx -> 0 stays finite):
 *   alpha_f = delta - atan2(v + a r, vx),   alpha_r = -atan2(v - b r, vx)
 * Magic formula per axle (Pacejka 2012, Eq. 4.49):
 *   F_y = D sin(C atan(B alpha - E (B alpha - atan(B alpha)))),  D = mu Fz_axle,
 *   Fz_f = m g b / (a + b),  Fz_r = m g a / (a + b),  g = 9.81 m/s^2 (static loads).
 * Speed-hold (a choice, documented in README): a smooth, friction-limited drive force
 *   F_x = F_max tanh(m (U - vx) / (tau_v F_max)),  F_max = mu m g,
 * i.e. a first-order speed loop of time constant tau_v for small errors. */
#include <math.h>

#include "model.h"

#define GRAVITY 9.81

static double magic_formula(double alpha, double B, double C, double D, double E)
{
    const double ba = B * alpha;
    /* E = 0 (the default) skips the curvature term's atan: same value, fewer flops */
    return D * sin(C * atan(E == 0.0 ? ba : ba - E * (ba - atan(ba))));
}

/* c->pre: what is constant while inputs and parameters are held over a doStep */
enum { P_DELTA, P_COS_D, P_SIN_D, P_D_F, P_D_R, P_F_MAX, P_K_X };

void model_prepare(VfInstance *c)
{
    const double m = V(c, m), a = V(c, a), b = V(c, b), mu = V(c, mu);
    c->pre[P_DELTA] = V(c, delta_sw) / V(c, steering_ratio);
    c->pre[P_COS_D] = cos(c->pre[P_DELTA]);
    c->pre[P_SIN_D] = sin(c->pre[P_DELTA]);
    c->pre[P_D_F] = mu * m * GRAVITY * b / (a + b); /* D = mu Fz, static axle loads */
    c->pre[P_D_R] = mu * m * GRAVITY * a / (a + b);
    c->pre[P_F_MAX] = mu * m * GRAVITY;
    c->pre[P_K_X] = m / (V(c, tau_v) * c->pre[P_F_MAX]);
}

typedef struct {
    double alpha_f, alpha_r, F_yf, F_yr, F_x;
} Forces;

/* atan2(y, x), with the cheaper atan(y / x) where they agree (x > 0, the usual case) */
static double slip_atan2(double y, double x) { return x > 0.0 ? atan(y / x) : atan2(y, x); }

static Forces forces(const VfInstance *c, const double *x)
{
    const double *pre = c->pre;
    const double vx = V(c, U) + x[5], v = x[3], r = x[4];
    Forces f;
    f.alpha_f = pre[P_DELTA] - slip_atan2(v + V(c, a) * r, vx);
    f.alpha_r = -slip_atan2(v - V(c, b) * r, vx);
    f.F_yf = magic_formula(f.alpha_f, V(c, B_f), V(c, C_f), pre[P_D_F], V(c, E_f));
    f.F_yr = magic_formula(f.alpha_r, V(c, B_r), V(c, C_r), pre[P_D_R], V(c, E_r));
    f.F_x = pre[P_F_MAX] * tanh(pre[P_K_X] * (V(c, U) - vx));
    return f;
}

VfStatus model_check(VfInstance *c)
{
    static const int positive[] = {VR_m, VR_Iz, VR_a, VR_b, VR_U, VR_steering_ratio, VR_mu,
                                   VR_B_f, VR_C_f, VR_B_r, VR_C_r, VR_tau_v};
    if (vf_require_positive(c, positive, (int)(sizeof positive / sizeof positive[0])) != VF_OK) return VF_ERROR;
    if (V(c, E_f) > 1.0) return vf_fail(c, "parameter 'E_f' = %g: expected a value <= 1", V(c, E_f));
    if (V(c, E_r) > 1.0) return vf_fail(c, "parameter 'E_r' = %g: expected a value <= 1", V(c, E_r));
    return VF_OK;
}

void model_derivatives(const VfInstance *c, const double *x, double *dx)
{
    /* x = [x, y, psi, v, r, dvx] (model.json order of the states) */
    const double m = V(c, m), Iz = V(c, Iz), a = V(c, a), b = V(c, b), F_w = V(c, F_w);
    const double psi = x[2], v = x[3], r = x[4], vx = V(c, U) + x[5];
    const Forces f = forces(c, x);
    const double cd = c->pre[P_COS_D], sd = c->pre[P_SIN_D];
    dx[0] = vx * cos(psi) - v * sin(psi);
    dx[1] = vx * sin(psi) + v * cos(psi);
    dx[2] = r;
    dx[3] = (f.F_yf * cd + f.F_yr + F_w) / m - vx * r;
    dx[4] = (a * f.F_yf * cd - b * f.F_yr + V(c, l_w) * F_w) / Iz;
    dx[5] = (f.F_x - f.F_yf * sd) / m + v * r;
}

void model_outputs(VfInstance *c)
{
    const double x[NX] = {V(c, x), V(c, y), V(c, psi), V(c, v), V(c, r), V(c, dvx)};
    const Forces f = forces(c, x);
    V(c, vx) = V(c, U) + V(c, dvx);
    V(c, a_y) = V(c, der_v) + V(c, vx) * V(c, r);
    V(c, F_yf) = f.F_yf;
    V(c, F_yr) = f.F_yr;
    V(c, alpha_f) = f.alpha_f;
    V(c, alpha_r) = f.alpha_r;
}
