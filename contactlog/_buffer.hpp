// A checked buffer argument for the compiled loops (_rigid_body.cpp, _foot_terms.cpp).
#pragma once

#define PY_SSIZE_T_CLEAN
#include <Python.h>

#include <cstdint>

namespace contactlog {

// A C-contiguous buffer of 8-byte items (double or int64), released on scope exit.
struct Buffer {
  Py_buffer view{};
  bool held = false;
  Buffer() = default;
  Buffer(const Buffer&) = delete;
  Buffer& operator=(const Buffer&) = delete;
  ~Buffer() {
    if (held) PyBuffer_Release(&view);
  }
  // Take `obj` (None only if `optional`) and check that it holds `n` items; false with a
  // Python exception set otherwise.
  bool get(PyObject* obj, Py_ssize_t n, bool writable, const char* name, bool optional = false) {
    if (obj == Py_None) {
      if (optional) return true;
      PyErr_Format(PyExc_ValueError, "%s is required", name);
      return false;
    }
    const int flags = PyBUF_C_CONTIGUOUS | (writable ? PyBUF_WRITABLE : 0);
    if (PyObject_GetBuffer(obj, &view, flags) != 0) return false;
    held = true;
    if (view.len != n * 8) {
      PyErr_Format(PyExc_ValueError, "%s has %zd bytes, expected %zd", name, view.len, n * 8);
      return false;
    }
    return true;
  }
  double* d() const { return held ? static_cast<double*>(view.buf) : nullptr; }
  const std::int64_t* i() const { return static_cast<const std::int64_t*>(view.buf); }
};

}  // namespace contactlog
