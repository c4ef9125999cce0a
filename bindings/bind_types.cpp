#include "common.hpp"

#include <new>

namespace graspxfer::bindings {
namespace {

// Sets a Python exception from a C++ message. Messages quote file contents and names, which need
// not be UTF-8: undecodable bytes become \xNN escapes instead of a UnicodeDecodeError.
void set_error(PyObject* type, const char* what) {
  PyObject* msg = PyUnicode_DecodeUTF8(what, static_cast<Py_ssize_t>(std::strlen(what)), "backslashreplace");
  if (!msg) {
    PyErr_Clear();
    PyErr_SetString(type, "(message could not be decoded)");
    return;
  }
  PyErr_SetObject(type, msg);
  Py_DECREF(msg);
}

}  // namespace

void bind_types(py::module_& m) {
  // graspxfer.Error family; std::invalid_argument maps to ValueError.
  static py::exception<Error> error(m, "Error", PyExc_RuntimeError);
  // Python name FileFormatError (not IOError, a builtin alias of OSError); also an OSError.
  static py::exception<IOError> io_error(m, "FileFormatError", py::make_tuple(error, py::handle(PyExc_OSError)));
  static py::exception<ConfigError> config_error(m, "ConfigError", error.ptr());
  // What an options constructor raises for a keyword that names no field (a TypeError and a ValueError).
  m.attr("UnknownOptionError") = unknown_option_error(error);
  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const IOError& e) {
      set_error(io_error.ptr(), e.what());
    } catch (const ConfigError& e) {
      set_error(config_error.ptr(), e.what());
    } catch (const Error& e) {
      set_error(error.ptr(), e.what());
    } catch (const std::invalid_argument& e) {
      set_error(PyExc_ValueError, e.what());
    } catch (const std::domain_error& e) {
      set_error(PyExc_ValueError, e.what());
    } catch (const std::length_error& e) {
      set_error(PyExc_ValueError, e.what());
    } catch (const py::cast_error& e) {
      // An argument of the wrong kind deep inside a container (a list of grasps holding an array):
      // a TypeError, as for a wrong argument at the top level, not pybind11's RuntimeError.
      set_error(PyExc_TypeError, e.what());
    } catch (const std::bad_alloc&) {
      PyErr_SetString(PyExc_MemoryError, "out of memory");
    }
  });
}

}  // namespace graspxfer::bindings
