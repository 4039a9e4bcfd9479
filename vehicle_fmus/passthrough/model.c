/* passthrough: y = u, no states -- the baseline of benchmarks/bench_fmus.py. */
#include "model.h"

void model_prepare(VfInstance *c) { (void)c; }

VfStatus model_check(VfInstance *c)
{
    (void)c;
    return VF_OK;
}

void model_derivatives(const VfInstance *c, const double *x, double *dx)
{
    (void)c; (void)x; (void)dx;
}

void model_outputs(VfInstance *c) { V(c, y) = V(c, u); }
