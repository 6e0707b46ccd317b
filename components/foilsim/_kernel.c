/* foilsim._kernel: the plant's equations of motion, its fixed-step RK4 and the wave sums.
 *
 * This is THE implementation of these computations (foilsim.plant and foilsim.waves call it;
 * tests/unit/test_plant_native.py holds a plain Python RK4 of the same equations as an oracle).
 * Every result is IEEE double arithmetic in the order written here (compiled with -O2
 * -ffp-contract=off, no -ffast-math: no fused multiply-add, no reassociation), except sin and
 * cos, which come from the C library (as Python's math.sin/math.cos; -fno-builtin-sin/cos keep
 * the compiler from merging or folding them). So the bits are the same on every machine with
 * the same libm.
 *
 * Equations (docs/model.md section 3, paper eqs (7)-(9)): x = [z, theta, w, q],
 *   z_dot = w cos(theta) - U sin(theta), theta_dot = q,
 *   rz = -a1 w - a2 z - a4 q - a5 theta - a6 d_f - a7 d_a + dZ,
 *   rm = -b2 w - b3 z - b4 q - b5 theta - b6 d_f - b7 d_a + dM,
 *   w_dot = (rz - a3 rm) / det, q_dot = (rm - b1 rz) / det, det = 1 - a3 b1.
 *
 * Parameter blocks are bytes of doubles in the order of the exported name tuples COEFFICIENTS
 * (the fields of foilsim.plant.Coefficients) and SETTINGS (the RK4 step and the fields of
 * foilsim.plant.PlantLimits); foilsim.plant packs them by these names and checks them at import.
 * Arrays are passed as the bytes of contiguous native float64 values: bytes or bytearray for an
 * input, bytearray for an output (foilsim.kernel.doubles / out_doubles make them), each checked
 * for its type, a size of whole doubles and, between arrays, consistent lengths.
 * The module is built on the stable ABI of CPython 3.10 (Py_LIMITED_API 0x030A0000, the file
 * _kernel.abi3.so), so one build imports in every CPython >= 3.10.
 *
 * advance(x, d_f, d_a, n_sub, coefficients, settings, dz, dm, off)
 *     n_sub RK4 steps from x (a list of 4 floats) with the flaps held; dz, dm: contiguous
 *     float64 forcing on the half-step grid, the value at the stage time t_k + j h/2 at index
 *     off + j, j = 0 .. 2 n_sub. Returns the new state as a list, or, when a step leaves the
 *     envelope (z < -foil_depth, |z| > max_heave, |theta| > max_pitch, w or q not finite), the
 *     tuple (steps done, last valid state, the state that left it).
 * outputs(x, d_f, d_a, coefficients, nominal, b00, b01, b10, b11, dz, dm, off)
 *     (z_dot, z_ddot, dist_z, dist_theta): z_dot = w cos - U sin; the true vertical
 *     acceleration z_ddot = w_dot cos - q (w sin + U cos) [m/s^2, down positive] with the
 *     forcing dz[off], dm[off]; the lumped disturbance d_w = (true x2_dot = (z_ddot, q_dot))
 *     - f_bar - B u of the nominal model (nominal coefficients, flap matrix b00 .. b11),
 *     B u = (B00 d_f + B01 d_a, B10 d_f + B11 d_a).
 * nominal_terms(nominal, b00, b01, b10, b11, z, theta, z_dot, q)
 *     (f0, f1, B00, B01, B10, B11) of foilsim.plant.nominal_model (paper eqs 10-12).
 * wave_grid(t0, dt, start, count, omega_e, table_re, table_im, gains, out_dz, out_dm)
 *     foilsim.waves.WaveField.disturbance_grid's sums (see there).
 * phase_sums(times, omega_e, offset, amp, sine, out)
 *     out[i] = sum_j amp[j] trig(times[i] omega_e[j] + offset[j]), trig = sin if sine else cos,
 *     summed j = 0, 1, ... in order.
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <math.h>
#include <stdint.h>
#include <string.h>

#define COEFFICIENT_FIELDS(X) X(speed) X(a1) X(a2) X(a3) X(a4) X(a5) X(a6) X(a7) \
    X(b1) X(b2) X(b3) X(b4) X(b5) X(b6) X(b7)
#define SETTING_FIELDS(X) X(step) X(foil_depth) X(max_pitch) X(max_heave)

#define AS_ENUM(name) C_##name,
enum { COEFFICIENT_FIELDS(AS_ENUM) C_COUNT };
#undef AS_ENUM
#define AS_ENUM(name) S_##name,
enum { SETTING_FIELDS(AS_ENUM) S_COUNT };
#undef AS_ENUM

#define GRID_MAX_TABLE 256 /* largest phasor table (rows K) wave_grid accepts */

/* (w_dot, q_dot) from eqs (8)-(9) solved with the 2x2 mass matrix. */
static inline void
body_accelerations(const double *c, double z, double theta, double w, double q, double d_f,
                   double d_a, double dz, double dm, double *w_dot, double *q_dot)
{
    double rz = -c[C_a1] * w - c[C_a2] * z - c[C_a4] * q - c[C_a5] * theta - c[C_a6] * d_f
                - c[C_a7] * d_a + dz;
    double rm = -c[C_b2] * w - c[C_b3] * z - c[C_b4] * q - c[C_b5] * theta - c[C_b6] * d_f
                - c[C_b7] * d_a + dm;
    double det = 1.0 - c[C_a3] * c[C_b1];
    *w_dot = (rz - c[C_a3] * rm) / det;
    *q_dot = (rm - c[C_b1] * rz) / det;
}

/* One RK4 stage: (z_dot, w_dot, q_dot) at (z, theta, w, q); theta_dot is q itself. */
static inline void
stage(const double *c, double z, double theta, double w, double q, double d_f, double d_a,
      double dz, double dm, double *kz, double *kw, double *kq)
{
    body_accelerations(c, z, theta, w, q, d_f, d_a, dz, dm, kw, kq);
    *kz = w * cos(theta) - c[C_speed] * sin(theta);
}

/* f_bar and B of the nominal model at (z, theta, z_dot, q) with cos/sin of theta given:
 * w = (z_dot + U sin)/cos, z_ddot = w_dot cos - q (w sin + U cos), B = flap matrix with its
 * first row times cos(theta) (foilsim.plant.nominal_model). */
static inline void
nominal(const double *n, const double *flap, double z, double theta, double z_dot, double q,
        double ct, double st, double *out)
{
    double w = (z_dot + n[C_speed] * st) / ct;
    double wd0, qd0;
    body_accelerations(n, z, theta, w, q, 0.0, 0.0, 0.0, 0.0, &wd0, &qd0);
    out[0] = wd0 * ct - q * (w * st + n[C_speed] * ct);
    out[1] = qd0;
    out[2] = flap[0] * ct;
    out[3] = flap[1] * ct;
    out[4] = flap[2];
    out[5] = flap[3];
}

/* -- argument helpers ------------------------------------------------------------------------ */

static int
as_double(PyObject *o, double *v)
{
    *v = PyFloat_AsDouble(o);
    return (*v == -1.0 && PyErr_Occurred()) ? -1 : 0;
}

/* An array argument: its float64 values and their count. */
typedef struct {
    double *v;
    Py_ssize_t n;
} Doubles;

/* o as float64 values: a bytearray, or (not writable) bytes, of whole aligned doubles. The
 * object stays alive and unresized for the call (the caller holds it, the GIL is held). */
static int
doubles(PyObject *o, Doubles *d, int writable, const char *fn, const char *what)
{
    char *p = NULL;
    Py_ssize_t size = -1;
    if (PyByteArray_Check(o)) {
        p = PyByteArray_AsString(o);
        size = PyByteArray_Size(o);
    } else if (!writable && PyBytes_Check(o)) {
        p = PyBytes_AsString(o);
        size = PyBytes_Size(o);
    }
    if (p == NULL || size < 0 || size % (Py_ssize_t)sizeof(double) != 0
        || (uintptr_t)p % _Alignof(double) != 0) {
        PyErr_Clear();
        PyErr_Format(PyExc_TypeError, "%s: %s must be %s of float64 values "
                     "(foilsim.kernel.%s)", fn, what, writable ? "a bytearray" : "bytes or a bytearray",
                     writable ? "out_doubles" : "doubles");
        return -1;
    }
    d->v = (double *)p;
    d->n = size / (Py_ssize_t)sizeof(double);
    return 0;
}

static int
block(PyObject *o, double *out, Py_ssize_t count, const char *fn, const char *what)
{
    if (!PyBytes_CheckExact(o) || PyBytes_Size(o) != count * (Py_ssize_t)sizeof(double)) {
        PyErr_Format(PyExc_TypeError, "%s: %s must be bytes of %zd doubles", fn, what, count);
        return -1;
    }
    memcpy(out, PyBytes_AsString(o), count * sizeof(double));
    return 0;
}

static int
state4(PyObject *o, double *x, const char *fn)
{
    if (!PyList_CheckExact(o) || PyList_Size(o) != 4) {
        PyErr_Format(PyExc_TypeError, "%s: x must be a list of 4 floats", fn);
        return -1;
    }
    for (int i = 0; i < 4; i++)
        if (as_double(PyList_GetItem(o, i), &x[i]) < 0)
            return -1;
    return 0;
}

static int
nargs_is(const char *fn, Py_ssize_t nargs, Py_ssize_t want)
{
    if (nargs == want)
        return 0;
    PyErr_Format(PyExc_TypeError, "%s: needs %zd arguments, got %zd", fn, want, nargs);
    return -1;
}

static PyObject *
list4(const double *v)
{
    PyObject *r = PyList_New(4);
    for (int i = 0; r != NULL && i < 4; i++) {
        PyObject *f = PyFloat_FromDouble(v[i]);
        if (f == NULL || PyList_SetItem(r, i, f) < 0) /* steals f */
            Py_CLEAR(r);
    }
    return r;
}

/* -- plant ----------------------------------------------------------------------------------- */

static PyObject *
k_advance(PyObject *self, PyObject *const *args, Py_ssize_t nargs)
{
    (void)self;
    static const char fn[] = "foilsim._kernel.advance";
    double x[4], d_f, d_a, c[C_COUNT], s[S_COUNT];
    if (nargs_is(fn, nargs, 9) < 0 || state4(args[0], x, fn) < 0 || as_double(args[1], &d_f) < 0
        || as_double(args[2], &d_a) < 0)
        return NULL;
    Py_ssize_t n_sub = PyNumber_AsSsize_t(args[3], PyExc_OverflowError);
    if (n_sub == -1 && PyErr_Occurred())
        return NULL;
    if (n_sub < 0) {
        PyErr_Format(PyExc_ValueError, "%s: n_sub = %zd; allowed: an integer >= 0", fn, n_sub);
        return NULL;
    }
    if (block(args[4], c, C_COUNT, fn, "coefficients") < 0
        || block(args[5], s, S_COUNT, fn, "settings") < 0)
        return NULL;
    Py_ssize_t off = PyNumber_AsSsize_t(args[8], PyExc_OverflowError);
    if (off == -1 && PyErr_Occurred())
        return NULL;
    Doubles b[2];
    if (doubles(args[6], &b[0], 0, fn, "dz") < 0 || doubles(args[7], &b[1], 0, fn, "dm") < 0)
        return NULL;
    PyObject *result = NULL;
    Py_ssize_t len = b[0].n < b[1].n ? b[0].n : b[1].n;
    if (off < 0 || off + 2 * n_sub >= len) {
        PyErr_Format(PyExc_IndexError, "%s: forcing span out of range", fn);
        return NULL;
    }
    const double *dz = b[0].v, *dm = b[1].v;
    const double h = s[S_step], hh = 0.5 * h, h6 = h / 6.0;
    const double z_low = -s[S_foil_depth], z_max = s[S_max_heave], th_max = s[S_max_pitch];
    double z = x[0], th = x[1], w = x[2], q = x[3];
    Py_ssize_t i;
    double xn[4];
    for (i = 0; i < n_sub; i++) {
        Py_ssize_t j = off + 2 * i;
        double za, ta, wa, qa, k1z, k1w, k1q, k2z, k2w, k2q, k3z, k3w, k3q, k4z, k4w, k4q;
        stage(c, z, th, w, q, d_f, d_a, dz[j], dm[j], &k1z, &k1w, &k1q); /* k1 at x */
        za = z + hh * k1z; ta = th + hh * q; wa = w + hh * k1w; qa = q + hh * k1q;
        stage(c, za, ta, wa, qa, d_f, d_a, dz[j + 1], dm[j + 1], &k2z, &k2w, &k2q);
        double k2t = qa;
        za = z + hh * k2z; ta = th + hh * k2t; wa = w + hh * k2w; qa = q + hh * k2q;
        stage(c, za, ta, wa, qa, d_f, d_a, dz[j + 1], dm[j + 1], &k3z, &k3w, &k3q);
        double k3t = qa;
        za = z + h * k3z; ta = th + h * k3t; wa = w + h * k3w; qa = q + h * k3q;
        stage(c, za, ta, wa, qa, d_f, d_a, dz[j + 2], dm[j + 2], &k4z, &k4w, &k4q);
        xn[0] = z + h6 * (k1z + 2.0 * k2z + 2.0 * k3z + k4z);
        xn[1] = th + h6 * (q + 2.0 * k2t + 2.0 * k3t + qa);
        xn[2] = w + h6 * (k1w + 2.0 * k2w + 2.0 * k3w + k4w);
        xn[3] = q + h6 * (k1q + 2.0 * k2q + 2.0 * k3q + k4q);
        /* the envelope (NaN fails every comparison; v - v == 0 only for finite v) */
        if (!(z_low <= xn[0] && fabs(xn[0]) <= z_max && fabs(xn[1]) <= th_max
              && xn[2] - xn[2] == 0.0 && xn[3] - xn[3] == 0.0))
            break;
        z = xn[0]; th = xn[1]; w = xn[2]; q = xn[3];
    }
    double xv[4] = {z, th, w, q};
    if (i == n_sub) {
        result = list4(xv);
    } else {
        PyObject *valid = list4(xv), *bad = list4(xn);
        if (valid != NULL && bad != NULL)
            result = Py_BuildValue("(nOO)", i, valid, bad);
        Py_XDECREF(valid);
        Py_XDECREF(bad);
    }
    return result;
}

static PyObject *
k_outputs(PyObject *self, PyObject *const *args, Py_ssize_t nargs)
{
    (void)self;
    static const char fn[] = "foilsim._kernel.outputs";
    double x[4], d_f, d_a, c[C_COUNT], n[C_COUNT], flap[4];
    if (nargs_is(fn, nargs, 12) < 0 || state4(args[0], x, fn) < 0 || as_double(args[1], &d_f) < 0
        || as_double(args[2], &d_a) < 0 || block(args[3], c, C_COUNT, fn, "coefficients") < 0
        || block(args[4], n, C_COUNT, fn, "nominal") < 0)
        return NULL;
    for (int i = 0; i < 4; i++)
        if (as_double(args[5 + i], &flap[i]) < 0)
            return NULL;
    Py_ssize_t off = PyNumber_AsSsize_t(args[11], PyExc_OverflowError);
    if (off == -1 && PyErr_Occurred())
        return NULL;
    Doubles b[2];
    if (doubles(args[9], &b[0], 0, fn, "dz") < 0 || doubles(args[10], &b[1], 0, fn, "dm") < 0)
        return NULL;
    Py_ssize_t len = b[0].n < b[1].n ? b[0].n : b[1].n;
    if (off < 0 || off >= len) {
        PyErr_Format(PyExc_IndexError, "%s: forcing index out of range", fn);
        return NULL;
    }
    double dz = b[0].v[off], dm = b[1].v[off];
    double z = x[0], theta = x[1], w = x[2], q = x[3];
    double w_dot, q_dot, f[6];
    body_accelerations(c, z, theta, w, q, d_f, d_a, dz, dm, &w_dot, &q_dot);
    double ct = cos(theta), st = sin(theta);
    double z_dot = w * ct - c[C_speed] * st;
    double z_ddot = w_dot * ct - q * (w * st + c[C_speed] * ct);
    nominal(n, flap, z, theta, z_dot, q, ct, st, f);
    double bu0 = f[2] * d_f + f[3] * d_a, bu1 = f[4] * d_f + f[5] * d_a;
    return Py_BuildValue("(dddd)", z_dot, z_ddot, (z_ddot - f[0]) - bu0, (q_dot - f[1]) - bu1);
}

static PyObject *
k_nominal_terms(PyObject *self, PyObject *const *args, Py_ssize_t nargs)
{
    (void)self;
    static const char fn[] = "foilsim._kernel.nominal_terms";
    double n[C_COUNT], v[8], f[6];
    if (nargs_is(fn, nargs, 9) < 0 || block(args[0], n, C_COUNT, fn, "nominal") < 0)
        return NULL;
    for (int i = 0; i < 8; i++)
        if (as_double(args[1 + i], &v[i]) < 0)
            return NULL;
    if (isinf(v[5])) {
        PyErr_Format(PyExc_ValueError, "%s: theta = %R rad; allowed: finite", fn, args[6]);
        return NULL;
    }
    nominal(n, v, v[4], v[5], v[6], v[7], cos(v[5]), sin(v[5]), f);
    return Py_BuildValue("(dddddd)", f[0], f[1], f[2], f[3], f[4], f[5]);
}

/* -- waves ----------------------------------------------------------------------------------- */

static PyObject *
k_wave_grid(PyObject *self, PyObject *const *args, Py_ssize_t nargs)
{
    (void)self;
    static const char fn[] = "foilsim._kernel.wave_grid";
    static const char *names[6] = {"omega_e", "table_re", "table_im", "gains", "out_dz",
                                   "out_dm"};
    double t0, dt;
    if (nargs_is(fn, nargs, 10) < 0 || as_double(args[0], &t0) < 0 || as_double(args[1], &dt) < 0)
        return NULL;
    Py_ssize_t start = PyNumber_AsSsize_t(args[2], PyExc_OverflowError);
    Py_ssize_t count = PyNumber_AsSsize_t(args[3], PyExc_OverflowError);
    if (PyErr_Occurred())
        return NULL;
    Doubles b[6];
    for (int i = 0; i < 6; i++)
        if (doubles(args[4 + i], &b[i], i >= 4, fn, names[i]) < 0)
            return NULL;
    Py_ssize_t n = b[0].n;
    Py_ssize_t k = n > 0 ? b[1].n / n : 0;
    if (start < 0 || count < 0 || n < 1 || k < 1 || k > GRID_MAX_TABLE || b[1].n != n * k
        || b[2].n != b[1].n || b[3].n != 4 * n || b[4].n < count || b[5].n < count) {
        PyErr_Format(PyExc_ValueError, "%s: inconsistent sizes", fn);
        return NULL;
    }
    const double *we = b[0].v, *tre = b[1].v, *tim = b[2].v, *g = b[3].v;
    const double *gzr = g, *gzi = g + n, *gmr = g + 2 * n, *gmi = g + 3 * n;
    double *out_z = b[4].v, *out_m = b[5].v;
    double acc_z[GRID_MAX_TABLE], acc_m[GRID_MAX_TABLE];
    Py_ssize_t end = start + count;
    for (Py_ssize_t a = start / k; a * k < end; a++) {
        /* row a: H_j = G_j T1[a]_j, T1[a]_j = exp(i omega_e,j (t0 + a K dt)) */
        double ta = t0 + (double)(a * k) * dt;
        for (Py_ssize_t bb = 0; bb < k; bb++)
            acc_z[bb] = acc_m[bb] = 0.0;
        for (Py_ssize_t j = 0; j < n; j++) {
            double arg = ta * we[j];
            double c1 = cos(arg), s1 = sin(arg);
            double hzr = gzr[j] * c1 - gzi[j] * s1, hzi = gzr[j] * s1 + gzi[j] * c1;
            double hmr = gmr[j] * c1 - gmi[j] * s1, hmi = gmr[j] * s1 + gmi[j] * c1;
            const double *tr = tre + j * k, *ti = tim + j * k;
            /* Im(H_j T2[b]_j), summed over j in order, for every b of the row */
            for (Py_ssize_t bb = 0; bb < k; bb++) {
                acc_z[bb] = acc_z[bb] + (hzr * ti[bb] + hzi * tr[bb]);
                acc_m[bb] = acc_m[bb] + (hmr * ti[bb] + hmi * tr[bb]);
            }
        }
        for (Py_ssize_t bb = 0; bb < k; bb++) {
            Py_ssize_t m = a * k + bb;
            if (m >= start && m < end) {
                out_z[m - start] = acc_z[bb];
                out_m[m - start] = acc_m[bb];
            }
        }
    }
    Py_RETURN_NONE;
}

static PyObject *
k_phase_sums(PyObject *self, PyObject *const *args, Py_ssize_t nargs)
{
    (void)self;
    static const char fn[] = "foilsim._kernel.phase_sums";
    static const char *names[5] = {"times", "omega_e", "offset", "amp", "out"};
    if (nargs_is(fn, nargs, 6) < 0)
        return NULL;
    int sine = PyObject_IsTrue(args[4]);
    if (sine < 0)
        return NULL;
    PyObject *objs[5] = {args[0], args[1], args[2], args[3], args[5]};
    Doubles b[5];
    for (int i = 0; i < 5; i++)
        if (doubles(objs[i], &b[i], i == 4, fn, names[i]) < 0)
            return NULL;
    Py_ssize_t nt = b[0].n, n = b[1].n;
    if (b[2].n != n || b[3].n != n || b[4].n != nt) {
        PyErr_Format(PyExc_ValueError, "%s: inconsistent sizes", fn);
        return NULL;
    }
    const double *t = b[0].v, *we = b[1].v, *off = b[2].v, *amp = b[3].v;
    double *out = b[4].v;
    for (Py_ssize_t i = 0; i < nt; i++) {
        double s = 0.0;
        for (Py_ssize_t j = 0; j < n; j++) {
            double arg = t[i] * we[j] + off[j];
            s = s + amp[j] * (sine ? sin(arg) : cos(arg));
        }
        out[i] = s;
    }
    Py_RETURN_NONE;
}

/* -- module ---------------------------------------------------------------------------------- */

static PyMethodDef kernel_methods[] = {
    {"advance", (PyCFunction)(void (*)(void))k_advance, METH_FASTCALL,
     "advance(x, d_f, d_a, n_sub, coefficients, settings, dz, dm, off) -> list | (done, "
     "valid, bad)"},
    {"outputs", (PyCFunction)(void (*)(void))k_outputs, METH_FASTCALL,
     "outputs(x, d_f, d_a, coefficients, nominal, b00, b01, b10, b11, dz, dm, off) -> (z_dot, "
     "z_ddot, dist_z, dist_theta)"},
    {"nominal_terms", (PyCFunction)(void (*)(void))k_nominal_terms, METH_FASTCALL,
     "nominal_terms(nominal, b00, b01, b10, b11, z, theta, z_dot, q) -> (f0, f1, B00, B01, "
     "B10, B11)"},
    {"wave_grid", (PyCFunction)(void (*)(void))k_wave_grid, METH_FASTCALL,
     "wave_grid(t0, dt, start, count, omega_e, table_re, table_im, gains, out_dz, out_dm)"},
    {"phase_sums", (PyCFunction)(void (*)(void))k_phase_sums, METH_FASTCALL,
     "phase_sums(times, omega_e, offset, amp, sine, out)"},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef kernel_module = {
    PyModuleDef_HEAD_INIT, "_kernel",
    "The plant's equations of motion and RK4 and the wave sums in C (foilsim.kernel).", -1,
    kernel_methods, NULL, NULL, NULL, NULL,
};

#ifndef KERNEL_SOURCE_SHA256
#define KERNEL_SOURCE_SHA256 ""
#endif

static PyObject *
names_tuple(const char *const *names, Py_ssize_t count)
{
    PyObject *t = PyTuple_New(count);
    for (Py_ssize_t i = 0; t != NULL && i < count; i++) {
        PyObject *s = PyUnicode_FromString(names[i]);
        if (s == NULL || PyTuple_SetItem(t, i, s) < 0) /* steals s */
            Py_CLEAR(t);
    }
    return t;
}

#define AS_NAME(name) #name,
static const char *const coefficient_names[] = {COEFFICIENT_FIELDS(AS_NAME)};
static const char *const setting_names[] = {SETTING_FIELDS(AS_NAME)};
#undef AS_NAME

static int
add(PyObject *m, const char *name, PyObject *value)
{
    if (value == NULL)
        return -1;
    if (PyModule_AddObject(m, name, value) < 0) { /* steals the reference only on success */
        Py_DECREF(value);
        return -1;
    }
    return 0;
}

PyMODINIT_FUNC
PyInit__kernel(void)
{
    PyObject *m = PyModule_Create(&kernel_module);
    if (m == NULL)
        return NULL;
    if (add(m, "COEFFICIENTS", names_tuple(coefficient_names, C_COUNT)) < 0
        || add(m, "SETTINGS", names_tuple(setting_names, S_COUNT)) < 0
        || PyModule_AddIntConstant(m, "GRID_MAX_TABLE", GRID_MAX_TABLE) < 0
        || PyModule_AddStringConstant(m, "SOURCE_SHA256", KERNEL_SOURCE_SHA256) < 0)
        Py_CLEAR(m);
    return m;
}
