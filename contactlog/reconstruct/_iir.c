/* The reconstruction's compiled IIR filter: scipy.signal.lfilter's recursion, without
 * importing scipy.signal (2.5 s at every start, for one loop).
 *
 * lfilter(T, C, n, b, a, x, z, out): filters the columns of the C-contiguous (T, C) array x
 * along axis 0 with the order-n filter (b, a), a[0] = 1, in the direct form II transposed
 * that scipy.signal.lfilter uses (so results agree to rounding). z (n, C) holds the initial
 * conditions on entry and the final ones on return. filters.py::lfilter wraps it; the tests
 * compare it with scipy.signal.lfilter.
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>

static int get(PyObject *obj, Py_buffer *view, Py_ssize_t n, int writable, const char *name) {
    int flags = PyBUF_C_CONTIGUOUS | PyBUF_FORMAT | (writable ? PyBUF_WRITABLE : 0);
    if (PyObject_GetBuffer(obj, view, flags) != 0) return 0;
    const char *format = view->format != NULL ? view->format : "B";
    char code = format[0];
    if (code == '<' || code == '=' || code == '@') code = format[1];
    if (view->itemsize != 8 || code != 'd') {
        PyErr_Format(PyExc_TypeError, "%s must hold float64, not format '%s'", name, format);
        PyBuffer_Release(view);
        return 0;
    }
    if (view->len != n * (Py_ssize_t)sizeof(double)) {
        PyErr_Format(PyExc_ValueError, "%s has %zd bytes, expected %zd", name, view->len,
                     n * (Py_ssize_t)sizeof(double));
        PyBuffer_Release(view);
        return 0;
    }
    return 1;
}

static PyObject *lfilter(PyObject *self, PyObject *args) {
    PyObject *o_b, *o_a, *o_x, *o_z, *o_out;
    Py_ssize_t T, C, n;
    (void)self;
    if (!PyArg_ParseTuple(args, "nnnOOOOO", &T, &C, &n, &o_b, &o_a, &o_x, &o_z, &o_out))
        return NULL;
    if (T < 0 || C < 0 || n < 0) {
        PyErr_SetString(PyExc_ValueError, "T, C and n must be >= 0");
        return NULL;
    }
    Py_buffer b, a, x, z, out;
    if (!get(o_b, &b, n + 1, 0, "b")) return NULL;
    if (!get(o_a, &a, n + 1, 0, "a")) goto fail_b;
    if (!get(o_x, &x, T * C, 0, "x")) goto fail_a;
    if (!get(o_z, &z, n * C, 1, "z")) goto fail_x;
    if (!get(o_out, &out, T * C, 1, "out")) goto fail_z;
    const double *B = b.buf, *A = a.buf, *X = x.buf;
    double *Z = z.buf, *Y = out.buf;
    Py_BEGIN_ALLOW_THREADS
    for (Py_ssize_t t = 0; t < T; ++t) {
        const double *xt = X + t * C;
        double *yt = Y + t * C;
        for (Py_ssize_t c = 0; c < C; ++c) {
            const double xi = xt[c];
            double y = xi * B[0];
            if (n > 0) {
                y += Z[c];
                for (Py_ssize_t k = 0; k + 1 < n; ++k)
                    Z[k * C + c] = Z[(k + 1) * C + c] + xi * B[k + 1] - y * A[k + 1];
                Z[(n - 1) * C + c] = xi * B[n] - y * A[n];
            }
            yt[c] = y;
        }
    }
    Py_END_ALLOW_THREADS
    PyBuffer_Release(&out);
    PyBuffer_Release(&z);
    PyBuffer_Release(&x);
    PyBuffer_Release(&a);
    PyBuffer_Release(&b);
    Py_RETURN_NONE;
fail_z:
    PyBuffer_Release(&z);
fail_x:
    PyBuffer_Release(&x);
fail_a:
    PyBuffer_Release(&a);
fail_b:
    PyBuffer_Release(&b);
    return NULL;
}

static PyMethodDef methods[] = {
    {"lfilter", lfilter, METH_VARARGS,
     "lfilter(T, C, n, b, a, x, z, out): the columns of x filtered by (b, a) into out; z is "
     "updated."},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef module = {
    PyModuleDef_HEAD_INIT, "_iir", "The reconstruction's compiled IIR filter.", -1, methods,
    NULL, NULL, NULL, NULL,
};

PyMODINIT_FUNC PyInit__iir(void) { return PyModule_Create(&module); }
