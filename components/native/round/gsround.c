/* gsround.c: the master's Gauss-Seidel round of FMI calls, in C (foilcosim.gsround).
 *
 * Not part of the FMUs (nativebuild compiles it into its own library, libfoilcosim-round.so):
 * the co-simulation master (foilcosim.master.orderings) calls foil_gs_round once per macro
 * step instead of three ctypes calls per FMU. Each op is one FMU instance of the schedule,
 * in order: gather its Real inputs from the signal vector (in_buf[i] = signals[src[i]], the
 * master's numpy take), fmi2SetReal, fmi2DoStep (if is_step), fmi2GetReal straight into the
 * signal vector. The functions are the FMU's own exported FMI 2.0 functions (any FMU, not only
 * ours), called with exactly the arguments of the Python path, so results are the same bits.
 * The round stops at the first call whose status is above fmi2Warning and reports which.
 */
#include <stddef.h>
#include <stdint.h>

typedef int (*set_real_fn)(void *, const unsigned int *, size_t, const double *);
typedef int (*get_real_fn)(void *, const unsigned int *, size_t, double *);
typedef int (*do_step_fn)(void *, double, double, int);

typedef struct {
    void *component;
    set_real_fn set_real;
    get_real_fn get_real;
    do_step_fn do_step;
    size_t n_in;
    const unsigned int *vr_in;
    const int64_t *src;   /* signal index of each input */
    double *in_buf;
    int64_t is_step;
    size_t n_out;
    const unsigned int *vr_out;
    double *out;          /* into the signal vector */
} Op;

enum { CALL_SET_REAL = 0, CALL_DO_STEP = 1, CALL_GET_REAL = 2 };

/* -1 when every call returned fmi2OK or fmi2Warning; else the index of the failing op, with
 * the call (CALL_*) in *call and its status in *status. */
__attribute__((visibility("default")))
int64_t foil_gs_round(const Op *ops, size_t n_ops, const double *signals, double t, double h,
                      int32_t *call, int32_t *status)
{
    for (size_t k = 0; k < n_ops; k++) {
        const Op *op = &ops[k];
        int s;
        if (op->n_in) {
            for (size_t i = 0; i < op->n_in; i++) op->in_buf[i] = signals[op->src[i]];
            s = op->set_real(op->component, op->vr_in, op->n_in, op->in_buf);
            if (s > 1) { *call = CALL_SET_REAL; *status = s; return (int64_t)k; }
        }
        if (op->is_step) {
            s = op->do_step(op->component, t, h, 1);
            if (s > 1) { *call = CALL_DO_STEP; *status = s; return (int64_t)k; }
        }
        if (op->n_out) {
            s = op->get_real(op->component, op->vr_out, op->n_out, op->out);
            if (s > 1) { *call = CALL_GET_REAL; *status = s; return (int64_t)k; }
        }
    }
    return -1;
}
