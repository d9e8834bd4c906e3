// Shared pieces of the `_umf` extension: each binding file registers one part
// of the API on the module.
#pragma once

#include <string>

#include <nlohmann/json.hpp>
#include <pybind11/pybind11.h>

namespace umf::python {

namespace py = pybind11;

void bind_errors(py::module_& m);
void bind_scene(py::module_& m);
void bind_generator(py::module_& m);
void bind_rig(py::module_& m);

// umf.Cancelled, for raising it with a cause.
py::handle cancelled_exception_type();

// Python dict/list <-> nlohmann::json through Python's json module: exact for
// every JSON-representable value and a few lines instead of a walker.
nlohmann::json to_json(const py::handle& value);
py::object from_json(const nlohmann::json& value);

}  // namespace umf::python
