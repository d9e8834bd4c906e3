// The `_umf` extension module: text-to-motion for Python and Blender. The
// public face is the `umf` package, which re-exports what is registered here.
#include <pybind11/pybind11.h>

#include "bindings.h"
#include "umf/error.h"
#include "umf/generator.h"

namespace umf::python {

nlohmann::json to_json(const py::handle& value) {
  py::object text = py::module_::import("json").attr("dumps")(value);
  return nlohmann::json::parse(text.cast<std::string>());
}

py::object from_json(const nlohmann::json& value) {
  return py::module_::import("json").attr("loads")(value.dump());
}

// Python exception types mirroring the core's error policy. DataError is an
// OSError (a file is missing, unreadable or not in its format: the caller's
// file is at fault); InvalidArgument is a ValueError (the caller's arguments
// are); Cancelled is neither, so `except ValueError` never swallows a cancel.
static PyObject* g_cancelled_type = nullptr;
py::handle cancelled_exception_type() { return g_cancelled_type; }

void bind_errors(py::module_& m) {
  static py::exception<umf::Error> error(m, "Error", PyExc_Exception);
  static py::exception<umf::DataError> data_error(m, "DataError", py::make_tuple(error, py::handle(PyExc_OSError)));
  static py::exception<umf::InvalidArgument> invalid(m, "InvalidArgument",
                                                     py::make_tuple(error, py::handle(PyExc_ValueError)));
  static py::exception<umf::Cancelled> cancelled(m, "Cancelled", error);
  g_cancelled_type = cancelled.ptr();
  // Translators run most recent first, so the most derived types come last.
  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const umf::Cancelled& e) {
      cancelled(e.what());
    } catch (const umf::DataError& e) {
      data_error(e.what());
    } catch (const umf::InvalidArgument& e) {
      invalid(e.what());
    } catch (const umf::Error& e) {
      error(e.what());
    }
  });
}

}  // namespace umf::python

PYBIND11_MODULE(_umf, m) {
  namespace py = pybind11;
  m.doc() = "Unified Motion Flow: text to motion for N people (C++ core).";
  umf::python::bind_errors(m);
  umf::python::bind_scene(m);
  umf::python::bind_rig(m);
  umf::python::bind_generator(m);
  m.def("default_model_path", &umf::default_model_path,
        "Where the default model lives: $UMF_MODEL if set, else samples/models/umf-default.umf.");
}
