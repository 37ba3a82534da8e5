// The reconstruction's compiled IIR filter: scipy.signal.lfilter's recursion, without
// importing scipy.signal (2.5 s at every start, for one loop).
//
// lfilter(T, C, n, b, a, x, z, out): filters the columns of the C-contiguous (T, C) array x
// along axis 0 with the order-n filter (b, a), a[0] = 1, in the direct form II transposed
// that scipy.signal.lfilter uses (so results agree to rounding). z (n, C) holds the initial
// conditions on entry and the final ones on return. filters.py::lfilter wraps it; the tests
// compare it with scipy.signal.lfilter.
#include "../_buffer.hpp"

using contactlog::Buffer;

static PyObject* lfilter(PyObject*, PyObject* args) {
  PyObject *o_b, *o_a, *o_x, *o_z, *o_out;
  Py_ssize_t T, C, n;
  if (!PyArg_ParseTuple(args, "nnnOOOOO", &T, &C, &n, &o_b, &o_a, &o_x, &o_z, &o_out))
    return nullptr;
  if (T < 0 || C < 0 || n < 0) {
    PyErr_SetString(PyExc_ValueError, "T, C and n must be >= 0");
    return nullptr;
  }
  Buffer b, a, x, z, out;
  if (!b.get(o_b, n + 1, false, "b") || !a.get(o_a, n + 1, false, "a") ||
      !x.get(o_x, T * C, false, "x") || !z.get(o_z, n * C, true, "z") ||
      !out.get(o_out, T * C, true, "out"))
    return nullptr;
  const double *B = b.d(), *A = a.d(), *X = x.d();
  double *Z = z.d(), *Y = out.d();
  Py_BEGIN_ALLOW_THREADS
  for (Py_ssize_t t = 0; t < T; ++t) {
    const double* xt = X + t * C;
    double* yt = Y + t * C;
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
  Py_RETURN_NONE;
}

static PyMethodDef methods[] = {
    {"lfilter", lfilter, METH_VARARGS,
     "lfilter(T, C, n, b, a, x, z, out): the columns of x filtered by (b, a) into out; z is "
     "updated."},
    {nullptr, nullptr, 0, nullptr},
};

static PyModuleDef module = {
    PyModuleDef_HEAD_INIT, "_iir", "The reconstruction's compiled IIR filter.", -1, methods,
    nullptr, nullptr, nullptr, nullptr,
};

PyMODINIT_FUNC PyInit__iir() { return PyModule_Create(&module); }
