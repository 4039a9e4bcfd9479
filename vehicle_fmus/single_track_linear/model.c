/* single_track_linear: the linear single-track (bicycle) model at constant speed U
 * (Rajamani, Vehicle Dynamics and Control, 2nd ed., 2012, Sec. 2.3, Eqs. 2.30-2.31,
 * written in lateral velocity v and yaw rate r, with axle cornering stiffnesses):
 *   delta   = delta_sw / steering_ratio
 *   alpha_f = delta - (v + a r) / U,     alpha_r = -(v - b r) / U
 *   m (v' + U r) = C_alpha_f alpha_f + C_alpha_r alpha_r + F_w
 *   Iz r'        = a C_alpha_f alpha_f - b C_alpha_r alpha_r + l_w F_w
 * and small-angle global kinematics x' = U, y' = U psi + v, psi' = r.
 * States [x, y, psi, v, r], LTI input vector [delta_sw, F_w, 1] (the 1 carries x' = U),
 * so the co-simulation step is the exact ZOH discretisation. */
#include "model.h"

void model_prepare(VfInstance *c) { (void)c; }

VfStatus model_check(VfInstance *c)
{
    static const int positive[] = {VR_m, VR_Iz, VR_a, VR_b, VR_C_alpha_f, VR_C_alpha_r, VR_U, VR_steering_ratio};
    return vf_require_positive(c, positive, (int)(sizeof positive / sizeof positive[0]));
}

void model_lti(const VfInstance *c, double *A, double *B)
{
    const double m = V(c, m), Iz = V(c, Iz), a = V(c, a), b = V(c, b);
    const double Cf = V(c, C_alpha_f), Cr = V(c, C_alpha_r), U = V(c, U), i_s = V(c, steering_ratio);
    const double Am[NX * NX] = {
        /* x   y  psi  v                              r */
        0.0, 0.0, 0.0, 0.0,                           0.0,
        0.0, 0.0, U,   1.0,                           0.0,
        0.0, 0.0, 0.0, 0.0,                           1.0,
        0.0, 0.0, 0.0, -(Cf + Cr) / (m * U),          -(a * Cf - b * Cr) / (m * U) - U,
        0.0, 0.0, 0.0, -(a * Cf - b * Cr) / (Iz * U), -(a * a * Cf + b * b * Cr) / (Iz * U),
    };
    const double Bm[NX * NU] = {
        /* delta_sw            F_w           1 */
        0.0,                   0.0,          U,
        0.0,                   0.0,          0.0,
        0.0,                   0.0,          0.0,
        Cf / (m * i_s),        1.0 / m,      0.0,
        a * Cf / (Iz * i_s),   V(c, l_w) / Iz, 0.0,
    };
    for (int i = 0; i < NX * NX; i++) A[i] = Am[i];
    for (int i = 0; i < NX * NU; i++) B[i] = Bm[i];
}

void model_lti_input(const VfInstance *c, double *u)
{
    u[0] = V(c, delta_sw);
    u[1] = V(c, F_w);
    u[2] = 1.0;
}

void model_outputs(VfInstance *c) { V(c, a_y) = V(c, der_v) + V(c, U) * V(c, r); }
