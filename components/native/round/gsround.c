/* gsround.c: the master's round of FMI calls, one C call per macro step (Python side:
 * foilcosim.master.fmiround).
 *
 * Not part of the FMUs (nativebuild compiles it into its own library, libfoilcosim-round.so):
 * every master algorithm (foilcosim.master.orderings: Gauss-Seidel, Jacobi, Jacobi-plain) and
 * the initial exchange are a list of ops, compiled once in Python and executed here in order.
 * An op is one FMI call on one FMU instance, through the FMU's own exported FMI 2.0 function
 * (any FMU, not only ours):
 *
 *   SET_REAL      in_buf[i] = signals[index[i]], then factor[i] * x + offset[i] when the
 *                 connection converts units or has a LinearTransformation (two roundings:
 *                 multiply, then add; compiled with -ffp-contract=off), fmi2SetReal
 *   SET_INTEGER   x = (integer) signals[index[i]], mapped through the connection's table
 *                 (a value without an entry passes unchanged), fmi2SetInteger
 *   SET_BOOLEAN   x = signals[index[i]] != 0, mapped likewise, fmi2SetBoolean
 *   DO_STEP       fmi2DoStep(t, h, fmi2True)
 *   GET_REAL      fmi2GetReal straight into signals[out .. out + n)
 *   GET_INTEGER   fmi2GetInteger / fmi2GetBoolean into int_buf, then signals[out + i] as double
 *   GET_BOOLEAN   (exact: every fmi2Integer is a double)
 *
 * The signal vector holds Integers and Booleans as doubles that came from fmi2Integer /
 * fmi2Boolean outputs (the system check pairs connector types), so the conversion back to an
 * integer is exact. The round stops at the first call whose status is above fmi2Warning and
 * returns that op's index with the status; the Python side names the component and the call.
 */
#include <stddef.h>
#include <stdint.h>

typedef int (*set_real_fn)(void *, const unsigned int *, size_t, const double *);
typedef int (*get_real_fn)(void *, const unsigned int *, size_t, double *);
typedef int (*set_int_fn)(void *, const unsigned int *, size_t, const int *);
typedef int (*get_int_fn)(void *, const unsigned int *, size_t, int *);
typedef int (*do_step_fn)(void *, double, double, int);

enum {
    SET_REAL = 0, SET_INTEGER = 1, SET_BOOLEAN = 2, DO_STEP = 3,
    GET_REAL = 4, GET_INTEGER = 5, GET_BOOLEAN = 6
};

typedef struct {
    int64_t kind;
    void *component;
    void *fn;                  /* the FMU's fmi2Set.../fmi2Get.../fmi2DoStep */
    size_t n;                  /* values of the call */
    const unsigned int *vr;
    const int64_t *index;      /* SET_*: the signal index of each value */
    double *real_buf;          /* SET_REAL: the gathered values; GET_REAL: &signals[out] */
    int *int_buf;              /* SET/GET_INTEGER, _BOOLEAN: the fmi2Integer/fmi2Boolean values */
    const double *factor;      /* SET_REAL: per value, or NULL (every connection the identity) */
    const double *offset;
    const int64_t *map_start;  /* SET_INTEGER/_BOOLEAN: value i's entries are map_start[i] .. */
    const int64_t *map_from;   /* map_start[i + 1] - 1 of map_from -> map_to; NULL: no tables */
    const int64_t *map_to;
    double *out;               /* GET_INTEGER/_BOOLEAN: &signals[first output] */
} Op;

static int64_t mapped(const Op *op, size_t i, int64_t x)
{
    if (!op->map_start) return x;
    for (int64_t j = op->map_start[i]; j < op->map_start[i + 1]; j++)
        if (op->map_from[j] == x) return op->map_to[j];
    return x;
}

static int run_op(const Op *op, const double *signals, double t, double h)
{
    size_t n = op->n;
    switch (op->kind) {
    case SET_REAL: {
        double *buf = op->real_buf;
        for (size_t i = 0; i < n; i++) buf[i] = signals[op->index[i]];
        if (op->factor)
            for (size_t i = 0; i < n; i++) buf[i] = buf[i] * op->factor[i] + op->offset[i];
        return ((set_real_fn)op->fn)(op->component, op->vr, n, buf);
    }
    case SET_INTEGER:
        for (size_t i = 0; i < n; i++)
            op->int_buf[i] = (int)mapped(op, i, (int64_t)signals[op->index[i]]);
        return ((set_int_fn)op->fn)(op->component, op->vr, n, op->int_buf);
    case SET_BOOLEAN:
        for (size_t i = 0; i < n; i++)
            op->int_buf[i] = mapped(op, i, signals[op->index[i]] != 0.0) != 0;
        return ((set_int_fn)op->fn)(op->component, op->vr, n, op->int_buf);
    case DO_STEP:
        return ((do_step_fn)op->fn)(op->component, t, h, 1);
    case GET_REAL:
        return ((get_real_fn)op->fn)(op->component, op->vr, n, op->real_buf);
    case GET_INTEGER:
    case GET_BOOLEAN: {
        int s = ((get_int_fn)op->fn)(op->component, op->vr, n, op->int_buf);
        if (s <= 1)
            for (size_t i = 0; i < n; i++) op->out[i] = (double)op->int_buf[i];
        return s;
    }
    default:
        return 3; /* fmi2Error: an op this round does not know (never compiled so) */
    }
}

/* The compiled round: the ops, the signal vector, this round's t and h (set by the caller:
 * one pointer argument is the cheapest ctypes call), and where a failure happened. */
typedef struct {
    const Op *ops;
    size_t n_ops;
    const double *signals;
    double t;        /* t_k [s] */
    double h;        /* the macro step [s] */
    int64_t at;      /* the op being run (for a failure the caller reads after an exception) */
    int64_t status;  /* the failing op's status */
} Round;

/* -1 when every call returned fmi2OK or fmi2Warning; else the index of the failing op, its
 * status in r->status. */
__attribute__((visibility("default")))
int64_t foil_round(Round *r)
{
    for (size_t k = 0; k < r->n_ops; k++) {
        r->at = (int64_t)k;
        int s = run_op(&r->ops[k], r->signals, r->t, r->h);
        if (s > 1) {
            r->status = s;
            return (int64_t)k;
        }
    }
    return -1;
}
