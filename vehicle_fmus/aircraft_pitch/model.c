/* aircraft_pitch: Ha(s) = theta(s) / (u + f_d)(s) = K (s + z) / (s (s^2 + a1 s + a0)),
 * the controlled element of Zaal et al. (2009a) as quoted in the seed paper (Nash &
 * Cole) with K = -10.6189, z = 0.9906, a1 = 2.7565, a0 = 7.6122.
 * Realisation (observable in theta, q):   w'' = (u + f_d) - a1 w' - a0 w,
 *                                          theta' = q = K (w' + z w).
 * States x = [theta, w, w_dot], input u_lti = u + f_d. */
#include "model.h"

void model_prepare(VfInstance *c) { (void)c; }

VfStatus model_check(VfInstance *c)
{
    (void)c; /* every finite value is admissible (checked on set) */
    return VF_OK;
}

void model_lti(const VfInstance *c, double *A, double *B)
{
    const double K = V(c, K), z = V(c, z), a1 = V(c, a1), a0 = V(c, a0);
    const double a[NX * NX] = {
        0.0, K * z, K,
        0.0, 0.0, 1.0,
        0.0, -a0, -a1,
    };
    for (int i = 0; i < NX * NX; i++) A[i] = a[i];
    B[0] = 0.0;
    B[1] = 0.0;
    B[2] = 1.0;
}

void model_lti_input(const VfInstance *c, double *u) { u[0] = V(c, u) + V(c, f_d); }

void model_outputs(VfInstance *c) { V(c, q) = V(c, der_theta); }
