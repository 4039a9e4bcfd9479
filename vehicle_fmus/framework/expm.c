/* Matrix exponential by scaling and squaring with a truncated Taylor series
 * (Moler & Van Loan, "Nineteen Dubious Ways to Compute the Exponential of a
 * Matrix, Twenty-Five Years Later", SIAM Review 45(1), 2003, Methods 1 and 3):
 * scale M by 2^-s so that ||M||_1 <= 1/2, sum the series until the next term is
 * below 1e-18 of the sum (at most 30 terms; the remainder after k terms is bounded by
 * 2 (1/2)^k / k!), then square s times. Double precision, relative error ~1e-15 for
 * the well-conditioned matrices of the bundled models. */
#include <math.h>
#include <string.h>

#include "model.h"

static void matmul(int n, const double *a, const double *b, double *out)
{
    for (int i = 0; i < n; i++)
        for (int j = 0; j < n; j++) {
            double s = 0.0;
            for (int k = 0; k < n; k++) s += a[i * n + k] * b[k * n + j];
            out[i * n + j] = s;
        }
}

static double norm1(int n, const double *a)
{
    double best = 0.0;
    for (int j = 0; j < n; j++) {
        double s = 0.0;
        for (int i = 0; i < n; i++) s += fabs(a[i * n + j]);
        if (s > best) best = s;
    }
    return best;
}

void vf_expm(int n, const double *M, double *E)
{
    double A[VF_EXPM_MAX * VF_EXPM_MAX], T[VF_EXPM_MAX * VF_EXPM_MAX], W[VF_EXPM_MAX * VF_EXPM_MAX];
    int nn = n * n, s = 0;
    double nrm = norm1(n, M);
    if (nrm > 0.5) s = (int)ceil(log2(nrm / 0.5));
    double scale = ldexp(1.0, -s);
    for (int i = 0; i < nn; i++) A[i] = M[i] * scale;
    /* E = I + A + A^2/2! + ... ; T holds the current term */
    memset(E, 0, sizeof(double) * nn);
    for (int i = 0; i < n; i++) E[i * n + i] = 1.0;
    memcpy(T, E, sizeof(double) * nn);
    for (int k = 1; k <= 30; k++) {
        matmul(n, T, A, W);
        for (int i = 0; i < nn; i++) T[i] = W[i] / k;
        for (int i = 0; i < nn; i++) E[i] += T[i];
        if (norm1(n, T) <= 1e-18 * norm1(n, E)) break;
    }
    for (int k = 0; k < s; k++) {
        matmul(n, E, E, W);
        memcpy(E, W, sizeof(double) * nn);
    }
}
