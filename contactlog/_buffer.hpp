// A checked buffer argument for the compiled loops (_rigid_body.cpp, _foot_terms.cpp, _iir.cpp).
#pragma once

#define PY_SSIZE_T_CLEAN
#include <Python.h>

#include <cstdint>

namespace contactlog {

enum class Kind { Float64, Int64 };

// A C-contiguous buffer of float64 or int64 items, released on scope exit.
struct Buffer {
  Py_buffer view{};
  bool held = false;
  Buffer() = default;
  Buffer(const Buffer&) = delete;
  Buffer& operator=(const Buffer&) = delete;
  ~Buffer() {
    if (held) PyBuffer_Release(&view);
  }
  // Take `obj` (None only if `optional`) and check that it holds `n` items of `kind`;
  // false with a Python exception set otherwise.
  bool get(PyObject* obj, Py_ssize_t n, bool writable, const char* name, bool optional = false,
           Kind kind = Kind::Float64) {
    if (obj == Py_None) {
      if (optional) return true;
      PyErr_Format(PyExc_ValueError, "%s is required", name);
      return false;
    }
    const int flags = PyBUF_C_CONTIGUOUS | PyBUF_FORMAT | (writable ? PyBUF_WRITABLE : 0);
    if (PyObject_GetBuffer(obj, &view, flags) != 0) return false;
    held = true;
    const char* format = view.format != nullptr ? view.format : "B";
    const char code = format[0] == '<' || format[0] == '=' || format[0] == '@' ? format[1]
                                                                                : format[0];
    const bool ok = view.itemsize == 8 &&
                    (kind == Kind::Float64 ? code == 'd' : (code == 'q' || code == 'l'));
    if (!ok) {
      PyErr_Format(PyExc_TypeError, "%s must hold %s, not format '%s'", name,
                   kind == Kind::Float64 ? "float64" : "int64", format);
      return false;
    }
    if (n < 0 || view.len != n * 8) {
      PyErr_Format(PyExc_ValueError, "%s has %zd bytes, expected %zd", name, view.len, n * 8);
      return false;
    }
    return true;
  }
  double* d() const { return held ? static_cast<double*>(view.buf) : nullptr; }
  const std::int64_t* i() const { return static_cast<const std::int64_t*>(view.buf); }
};

}  // namespace contactlog
