/* The estimators' two compiled loops: no formula of method.md lives only here.
 *
 * forward(): the forward algorithm of method.md 1 (paper eq. 1-2), the same recursion as
 * probabilistic.py::forward_filter_reference in probability space: predict with the
 * transition matrix, weight by the likelihoods shifted so that the larger is 1
 * (log-sum-exp), renormalise. Used by probabilistic.py::forward_filter; the tests check it
 * against the log-space reference to 1e-12. numpy can only do this sequential recursion
 * by prefix products, at ten times the cost.
 *
 * gather(): per-leg blocks of the rigid-body terms, steps last, in one pass over the log
 * (_common.py::gather_steps_last). numpy's strided copy of such a block reads a cache line
 * per element.
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <math.h>

#define LLR_LIMIT 700.0

/* 1 if the buffer holds 8-byte items of format `want` ('d' float64, 'q' int64). */
static int has_format(const Py_buffer *view, char want, const char *name) {
    const char *format = view->format != NULL ? view->format : "B";
    char code = format[0];
    if (code == '<' || code == '=' || code == '@') code = format[1];
    if (want == 'q' && code == 'l') code = 'q'; /* int64 is 'l' on LP64 */
    if (view->itemsize == 8 && code == want) return 1;
    PyErr_Format(PyExc_TypeError, "%s must hold %s, not format '%s'", name,
                 want == 'd' ? "float64" : "int64", format);
    return 0;
}

static int get(PyObject *obj, Py_buffer *view, Py_ssize_t n, int writable, const char *name) {
    int flags = PyBUF_C_CONTIGUOUS | PyBUF_FORMAT | (writable ? PyBUF_WRITABLE : 0);
    if (PyObject_GetBuffer(obj, view, flags) != 0) return 0;
    if (!has_format(view, 'd', name)) {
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

static PyObject *forward(PyObject *self, PyObject *args) {
    PyObject *o_llr, *o_leave, *o_land, *o_p0, *o_out;
    Py_ssize_t T, K;
    (void)self;
    if (!PyArg_ParseTuple(args, "nnOOOOO", &T, &K, &o_llr, &o_leave, &o_land, &o_p0, &o_out))
        return NULL;
    if (T < 0 || K < 0) {
        PyErr_SetString(PyExc_ValueError, "T and K must be >= 0");
        return NULL;
    }
    Py_buffer llr, leave, land, p0, out;
    if (!get(o_llr, &llr, T * K, 0, "log_ratio")) return NULL;
    if (!get(o_leave, &leave, T * K, 0, "t_leave")) goto fail_llr;
    if (!get(o_land, &land, T * K, 0, "t_land")) goto fail_leave;
    if (!get(o_p0, &p0, K, 0, "p0")) goto fail_land;
    if (!get(o_out, &out, T * K, 1, "out")) goto fail_p0;

    const double *L = llr.buf, *tl = leave.buf, *ta = land.buf;
    double *p = out.buf;
    const double *start = p0.buf;
    Py_BEGIN_ALLOW_THREADS
    for (Py_ssize_t t = 0; t < T; ++t) {
        const double *prev = t > 0 ? p + (t - 1) * K : start;
        double *cur = p + t * K;
        for (Py_ssize_t k = 0; k < K; ++k) {
            const Py_ssize_t i = t * K + k;
            const double n = prev[k], f = 1.0 - prev[k];
            /* eq. 2: the prior of X_t from alpha_{t-1} and T_t. */
            const double pn = (1.0 - tl[i]) * n + ta[i] * f;
            const double pf = tl[i] * n + (1.0 - ta[i]) * f;
            /* eq. 1: times the likelihoods, the larger shifted to 1. */
            double r = L[i];
            r = r > LLR_LIMIT ? LLR_LIMIT : (r < -LLR_LIMIT ? -LLR_LIMIT : r);
            const double small = exp(-fabs(r));
            const double an = r > 0.0 ? pn : pn * small;
            const double af = r < 0.0 ? pf : pf * small;
            cur[k] = an / (an + af);
        }
    }
    Py_END_ALLOW_THREADS

    PyBuffer_Release(&out);
    PyBuffer_Release(&p0);
    PyBuffer_Release(&land);
    PyBuffer_Release(&leave);
    PyBuffer_Release(&llr);
    Py_RETURN_NONE;

fail_p0:
    PyBuffer_Release(&p0);
fail_land:
    PyBuffer_Release(&land);
fail_leave:
    PyBuffer_Release(&leave);
fail_llr:
    PyBuffer_Release(&llr);
    return NULL;
}

static int get_index(PyObject *obj, Py_buffer *view, Py_ssize_t bound, const char *name) {
    if (PyObject_GetBuffer(obj, view, PyBUF_C_CONTIGUOUS | PyBUF_FORMAT) != 0) return 0;
    if (!has_format(view, 'q', name)) {
        PyBuffer_Release(view);
        return 0;
    }
    const long long *idx = view->buf;
    const Py_ssize_t n = view->len / (Py_ssize_t)sizeof(long long);
    for (Py_ssize_t i = 0; i < n; ++i) {
        if (idx[i] < 0 || idx[i] >= bound) {
            PyErr_Format(PyExc_ValueError, "%s index %lld is outside [0, %zd)", name, idx[i],
                         bound);
            PyBuffer_Release(view);
            return 0;
        }
    }
    return 1;
}

static PyObject *gather(PyObject *self, PyObject *args) {
    PyObject *o_src, *o_rows, *o_cols, *o_out;
    Py_ssize_t T, R, C;
    (void)self;
    if (!PyArg_ParseTuple(args, "nnnOOOO", &T, &R, &C, &o_src, &o_rows, &o_cols, &o_out))
        return NULL;
    if (T < 0 || R < 0 || C < 0) {
        PyErr_SetString(PyExc_ValueError, "T, R and C must be >= 0");
        return NULL;
    }
    Py_buffer src, rows, cols, out;
    if (!get(o_src, &src, T * R * C, 0, "src")) return NULL;
    if (!get_index(o_rows, &rows, R, "row")) goto fail_src;
    if (!get_index(o_cols, &cols, C, "column")) goto fail_rows;
    const Py_ssize_t nr = rows.len / (Py_ssize_t)sizeof(long long);
    const Py_ssize_t nc = cols.len / (Py_ssize_t)sizeof(long long);
    if (!get(o_out, &out, nr * nc * T, 1, "out")) goto fail_cols;
    const double *A = src.buf;
    const long long *ri = rows.buf, *ci = cols.buf;
    double *B = out.buf;
    Py_BEGIN_ALLOW_THREADS
    /* Blocks of steps: the block's rows of A stay in cache while each output row gets a
     * contiguous run (output rows T apart would otherwise alias in the cache). */
    enum { BLOCK = 64 };
    for (Py_ssize_t t0 = 0; t0 < T; t0 += BLOCK) {
        const Py_ssize_t t1 = t0 + BLOCK < T ? t0 + BLOCK : T;
        for (Py_ssize_t i = 0; i < nr; ++i) {
            for (Py_ssize_t j = 0; j < nc; ++j) {
                const double *col = A + ri[i] * C + ci[j];
                double *dst = B + (i * nc + j) * T;
                for (Py_ssize_t t = t0; t < t1; ++t) dst[t] = col[t * R * C];
            }
        }
    }
    Py_END_ALLOW_THREADS
    PyBuffer_Release(&out);
    PyBuffer_Release(&cols);
    PyBuffer_Release(&rows);
    PyBuffer_Release(&src);
    Py_RETURN_NONE;
fail_cols:
    PyBuffer_Release(&cols);
fail_rows:
    PyBuffer_Release(&rows);
fail_src:
    PyBuffer_Release(&src);
    return NULL;
}

static PyMethodDef methods[] = {
    {"forward", forward, METH_VARARGS,
     "forward(T, K, log_ratio, t_leave, t_land, p0, out): p_t of the forward filter into out."},
    {"gather", gather, METH_VARARGS,
     "gather(T, R, C, src, rows, cols, out): src[:, rows][:, :, cols] steps last into out."},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef module = {
    PyModuleDef_HEAD_INIT, "_loops",
    "The estimators' compiled loops: the forward filter and a steps-last gather.", -1, methods,
    NULL, NULL, NULL, NULL,
};

PyMODINIT_FUNC PyInit__loops(void) { return PyModule_Create(&module); }
