/* foilsim._rk4: the plant's fixed-step RK4 (foilsim.plant.PlantModel.advance) in C.
 *
 * BIT-IDENTICAL to the Python loop of PlantModel.advance: the same IEEE double operations in
 * the same order (every expression below is the Python expression, evaluated left to right),
 * sin/cos from the C library that Python's math.sin/math.cos call (glibc), compiled with
 * -O2 -ffp-contract=off -fno-fast-math (no fused multiply-add, no reassociation) and
 * -fno-builtin-sin -fno-builtin-cos (no sincos merging, no constant folding by the compiler's
 * own routines). tests/unit/test_plant_native.py compares it with the Python path bit for bit.
 *
 * Equations (docs/model.md section 3, paper eqs (7)-(9)): x = [z, theta, w, q],
 *   z_dot = w cos(theta) - U sin(theta), theta_dot = q,
 *   rz = -a1 w - a2 z - a4 q - a5 theta - a6 d_f - a7 d_a + dZ,
 *   rm = -b2 w - b3 z - b4 q - b5 theta - b6 d_f - b7 d_a + dM,
 *   w_dot = (rz - a3 rm) / det, q_dot = (rm - b1 rz) / det, det = 1 - a3 b1.
 *
 * advance(x, d_f, d_a, n_sub, packed, dz, dm, off) -> list [z, theta, w, q] after n_sub steps,
 * or None when the Python path must decide (the state leaves the envelope, a sine or cosine
 * argument is infinite, where math.sin raises, or det == 0): the caller then reruns the step
 * in Python, which raises the same error at the same point. x: list of 4 floats; packed: bytes
 * of 19 doubles (see plant._packed_kernel_args); dz, dm: contiguous float64 buffers, the
 * forcing at half-step m + j at index off + j, j = 0 .. 2 n_sub.
 *
 * outputs(x, d_f, d_a, packed, dz, dm, off, nominal) -> (z_dot, dist_z, dist_theta, f0, f1,
 * B00, B01): the arithmetic of PlantModel.output_values (true accelerations, z_dot, z_ddot,
 * the nominal f_bar and B of foilsim.plant._nominal_terms, B u as numpy's 2x2 product with one
 * fused multiply-add per row, C's fma, as foilsim.exact2.matvec), or None for the Python path
 * (theta infinite, cos(theta) == 0, a zero determinant). nominal: bytes of 23 doubles, the
 * nominal coefficients in the P_ order (h and the limits unused) and then its flap matrix
 * B00, B01, B10, B11 (foilsim.plant._flap_accelerations).
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <math.h>

enum {
    P_H, P_SPEED, P_A3, P_B1, P_NA1, P_A2, P_A4, P_A5, P_NB2, P_B3, P_B4, P_B5,
    P_A6, P_A7, P_B6, P_B7, P_ZLOW, P_ZMAX, P_THMAX, P_COUNT
};

/* foilsim.plant._body_accelerations, operation for operation (args in its order). */
static inline void
body_accelerations(const double *c, double z, double theta, double w, double q, double d_f,
                   double d_a, double dz, double dm, double *w_dot, double *q_dot)
{
    double rz = c[P_NA1] * w - c[P_A2] * z - c[P_A4] * q - c[P_A5] * theta - c[P_A6] * d_f
                - c[P_A7] * d_a + dz;
    double rm = c[P_NB2] * w - c[P_B3] * z - c[P_B4] * q - c[P_B5] * theta - c[P_B6] * d_f
                - c[P_B7] * d_a + dm;
    double det = 1.0 - c[P_A3] * c[P_B1];
    *w_dot = (rz - c[P_A3] * rm) / det;
    *q_dot = (rm - c[P_B1] * rz) / det;
}

/* One RK4 stage of foilsim.plant.PlantModel.advance: (z_dot, w_dot, q_dot) at the state
 * (z, theta, w, q) with flaps (d_f, d_a) and forcing (dz, dm); theta_dot is q itself. */
static inline void
stage(const double *c, double z, double theta, double w, double q, double d_f, double d_a,
      double dz, double dm, double *kz, double *kw, double *kq)
{
    body_accelerations(c, z, theta, w, q, d_f, d_a, dz, dm, kw, kq);
    *kz = w * cos(theta) - c[P_SPEED] * sin(theta);
}

static int
get_forcing(PyObject *oz, PyObject *om, Py_buffer *bz, Py_buffer *bm)
{
    if (PyObject_GetBuffer(oz, bz, PyBUF_C_CONTIGUOUS | PyBUF_FORMAT) < 0)
        return -1;
    if (PyObject_GetBuffer(om, bm, PyBUF_C_CONTIGUOUS | PyBUF_FORMAT) < 0) {
        PyBuffer_Release(bz);
        return -1;
    }
    if (bz->itemsize != sizeof(double) || bm->itemsize != sizeof(double) || !bz->format
        || !bm->format || strcmp(bz->format, "d") != 0 || strcmp(bm->format, "d") != 0) {
        PyErr_SetString(PyExc_TypeError, "foilsim._rk4: forcing must be float64");
        PyBuffer_Release(bm);
        PyBuffer_Release(bz);
        return -1;
    }
    return 0;
}

/* The common leading arguments (x: list of 4 floats, d_f, d_a) of both entry points, with
 * the argument count (8); -1 with a Python exception set when one is wrong. */
static int
state_and_flaps(const char *fn, PyObject *const *args, Py_ssize_t nargs, double *x,
                double *d_f, double *d_a)
{
    if (nargs != 8) {
        PyErr_Format(PyExc_TypeError, "%s: needs 8 arguments", fn);
        return -1;
    }
    PyObject *xs = args[0];
    if (!PyList_CheckExact(xs) || PyList_GET_SIZE(xs) != 4) {
        PyErr_Format(PyExc_TypeError, "%s: x must be a list of 4 floats", fn);
        return -1;
    }
    for (int i = 0; i < 4; i++) {
        x[i] = PyFloat_AsDouble(PyList_GET_ITEM(xs, i));
        if (x[i] == -1.0 && PyErr_Occurred())
            return -1;
    }
    *d_f = PyFloat_AsDouble(args[1]);
    if (*d_f == -1.0 && PyErr_Occurred())
        return -1;
    *d_a = PyFloat_AsDouble(args[2]);
    if (*d_a == -1.0 && PyErr_Occurred())
        return -1;
    return 0;
}

static PyObject *
rk4_outputs(PyObject *self, PyObject *const *args, Py_ssize_t nargs)
{
    (void)self;
    double x[4], d_f, d_a;
    if (state_and_flaps("foilsim._rk4.outputs", args, nargs, x, &d_f, &d_a) < 0)
        return NULL;
    if (!PyBytes_CheckExact(args[3]) || PyBytes_GET_SIZE(args[3]) != P_COUNT * sizeof(double)
        || !PyBytes_CheckExact(args[7])
        || PyBytes_GET_SIZE(args[7]) != (P_COUNT + 4) * sizeof(double)) {
        PyErr_SetString(PyExc_TypeError, "foilsim._rk4.outputs: packed must be 19 doubles, "
                        "nominal 23");
        return NULL;
    }
    double c[P_COUNT], n[P_COUNT + 4];
    memcpy(c, PyBytes_AS_STRING(args[3]), sizeof c);
    memcpy(n, PyBytes_AS_STRING(args[7]), sizeof n);
    Py_ssize_t off = PyLong_AsSsize_t(args[6]);
    if (off == -1 && PyErr_Occurred())
        return NULL;
    Py_buffer bz, bm;
    if (get_forcing(args[4], args[5], &bz, &bm) < 0)
        return NULL;
    PyObject *result = NULL;
    if (off < 0 || off >= bz.len / (Py_ssize_t)sizeof(double)
        || off >= bm.len / (Py_ssize_t)sizeof(double)) {
        PyErr_SetString(PyExc_IndexError, "foilsim._rk4.outputs: forcing index out of range");
        goto done;
    }
    double dz = ((const double *)bz.buf)[off], dm = ((const double *)bm.buf)[off];
    double z = x[0], theta = x[1], w = x[2], q = x[3];
    if (isinf(theta) || 1.0 - c[P_A3] * c[P_B1] == 0.0 || 1.0 - n[P_A3] * n[P_B1] == 0.0) {
        result = Py_NewRef(Py_None);
        goto done;
    }
    /* PlantModel.output_values */
    double w_dot, q_dot;
    body_accelerations(c, z, theta, w, q, d_f, d_a, dz, dm, &w_dot, &q_dot);
    double ct = cos(theta), st = sin(theta);
    double z_dot = w * ct - c[P_SPEED] * st;
    double z_ddot = w_dot * ct - q * (w * st + c[P_SPEED] * ct);
    /* _nominal_terms(nominal, flap_acc, z, theta, z_dot, q): its cos and sin are ct, st */
    const double cn = ct, sn = st;
    if (cn == 0.0) {
        result = Py_NewRef(Py_None);
        goto done;
    }
    double wn = (z_dot + n[P_SPEED] * sn) / cn;
    double wd0, qd0;
    body_accelerations(n, z, theta, wn, q, 0.0, 0.0, 0.0, 0.0, &wd0, &qd0);
    double f0 = wd0 * cn - q * (wn * sn + n[P_SPEED] * cn), f1 = qd0;
    double b00 = n[P_COUNT] * cn, b01 = n[P_COUNT + 1] * cn;
    double b10 = n[P_COUNT + 2], b11 = n[P_COUNT + 3];
    /* exact2.matvec: fma(b00, u0, b01 * u1), fma(b10, u0, b11 * u1) */
    double bu0 = fma(b00, d_f, b01 * d_a), bu1 = fma(b10, d_f, b11 * d_a);
    result = Py_BuildValue("(ddddddd)", z_dot, (z_ddot - f0) - bu0, (q_dot - f1) - bu1,
                           f0, f1, b00, b01);
done:
    PyBuffer_Release(&bm);
    PyBuffer_Release(&bz);
    return result;
}

static PyObject *
rk4_advance(PyObject *self, PyObject *const *args, Py_ssize_t nargs)
{
    (void)self;
    double x[4], d_f, d_a;
    if (state_and_flaps("foilsim._rk4.advance", args, nargs, x, &d_f, &d_a) < 0)
        return NULL;
    Py_ssize_t n_sub = PyLong_AsSsize_t(args[3]);
    if (n_sub == -1 && PyErr_Occurred())
        return NULL;
    if (!PyBytes_CheckExact(args[4]) || PyBytes_GET_SIZE(args[4]) != P_COUNT * sizeof(double)) {
        PyErr_SetString(PyExc_TypeError, "foilsim._rk4.advance: packed must be 19 doubles");
        return NULL;
    }
    double p[P_COUNT];
    memcpy(p, PyBytes_AS_STRING(args[4]), sizeof p);
    Py_ssize_t off = PyLong_AsSsize_t(args[7]);
    if (off == -1 && PyErr_Occurred())
        return NULL;

    Py_buffer bz, bm;
    if (get_forcing(args[5], args[6], &bz, &bm) < 0)
        return NULL;
    PyObject *result = NULL;
    Py_ssize_t len_z = bz.len / (Py_ssize_t)sizeof(double);
    Py_ssize_t len_m = bm.len / (Py_ssize_t)sizeof(double);
    if (n_sub < 0 || off < 0 || off + 2 * n_sub >= len_z || off + 2 * n_sub >= len_m) {
        PyErr_SetString(PyExc_IndexError, "foilsim._rk4.advance: forcing span out of range");
        goto done;
    }
    const double *dz_all = (const double *)bz.buf, *dm_all = (const double *)bm.buf;

    const double h = p[P_H];
    const double hh = 0.5 * h, h6 = h / 6.0;
    const double z_low = p[P_ZLOW], z_max = p[P_ZMAX], th_max = p[P_THMAX];
    double z = x[0], th = x[1], w = x[2], q = x[3];
    int ok = 1.0 - p[P_A3] * p[P_B1] != 0.0;  /* the mass matrix's determinant */

    for (Py_ssize_t i = 0; ok && i < n_sub; i++) {
        Py_ssize_t j = off + 2 * i;
        double dz1 = dz_all[j + 1], dm1 = dm_all[j + 1];
        double za, ta, wa, qa, k1z, k1w, k1q, k2z, k2w, k2q, k3z, k3w, k3q, k4z, k4w, k4q;
        /* k1 at x (k1 of theta is q itself) */
        if (isinf(th)) { ok = 0; break; }
        stage(p, z, th, w, q, d_f, d_a, dz_all[j], dm_all[j], &k1z, &k1w, &k1q);
        /* k2 at x + h/2 k1 */
        za = z + hh * k1z; ta = th + hh * q; wa = w + hh * k1w; qa = q + hh * k1q;
        if (isinf(ta)) { ok = 0; break; }
        stage(p, za, ta, wa, qa, d_f, d_a, dz1, dm1, &k2z, &k2w, &k2q);
        double k2t = qa;
        /* k3 at x + h/2 k2 */
        za = z + hh * k2z; ta = th + hh * k2t; wa = w + hh * k2w; qa = q + hh * k2q;
        if (isinf(ta)) { ok = 0; break; }
        stage(p, za, ta, wa, qa, d_f, d_a, dz1, dm1, &k3z, &k3w, &k3q);
        double k3t = qa;
        /* k4 at x + h k3 */
        za = z + h * k3z; ta = th + h * k3t; wa = w + h * k3w; qa = q + h * k3q;
        if (isinf(ta)) { ok = 0; break; }
        stage(p, za, ta, wa, qa, d_f, d_a, dz_all[j + 2], dm_all[j + 2], &k4z, &k4w, &k4q);
        double zn = z + h6 * (k1z + 2.0 * k2z + 2.0 * k3z + k4z);
        double tn = th + h6 * (q + 2.0 * k2t + 2.0 * k3t + qa);
        double wn = w + h6 * (k1w + 2.0 * k2w + 2.0 * k3w + k4w);
        double qn = q + h6 * (k1q + 2.0 * k2q + 2.0 * k3q + k4q);
        /* envelope, as the Python fast path (NaN fails every comparison) */
        if (!(z_low <= zn && fabs(zn) <= z_max && fabs(tn) <= th_max
              && wn - wn == 0.0 && qn - qn == 0.0)) {
            ok = 0;
            break;
        }
        z = zn; th = tn; w = wn; q = qn;
    }
    if (!ok) {
        result = Py_NewRef(Py_None);
        goto done;
    }
    result = PyList_New(4);
    if (result == NULL)
        goto done;
    double out[4] = {z, th, w, q};
    for (int i = 0; i < 4; i++) {
        PyObject *v = PyFloat_FromDouble(out[i]);
        if (v == NULL) {
            Py_CLEAR(result);
            goto done;
        }
        PyList_SET_ITEM(result, i, v);
    }
done:
    PyBuffer_Release(&bm);
    PyBuffer_Release(&bz);
    return result;
}

static PyMethodDef rk4_methods[] = {
    {"advance", (PyCFunction)(void (*)(void))rk4_advance, METH_FASTCALL,
     "advance(x, d_f, d_a, n_sub, packed, dz, dm, off) -> [z, theta, w, q] or None"},
    {"outputs", (PyCFunction)(void (*)(void))rk4_outputs, METH_FASTCALL,
     "outputs(x, d_f, d_a, packed, dz, dm, off, nominal) -> (z_dot, dist_z, dist_theta, f0, "
     "f1, B00, B01) or None"},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef rk4_module = {
    PyModuleDef_HEAD_INIT, "_rk4",
    "The plant's RK4 in C, bit-identical to foilsim.plant.PlantModel.advance.", -1,
    rk4_methods, NULL, NULL, NULL, NULL,
};

PyMODINIT_FUNC
PyInit__rk4(void)
{
    PyObject *m = PyModule_Create(&rk4_module);
    if (m != NULL && PyModule_AddIntConstant(m, "PACKED_COUNT", P_COUNT) < 0)
        Py_CLEAR(m);
    return m;
}
