// SPDX-License-Identifier: BSD-3-Clause
// spherenet._core: the compiled half of the spherenet package (python/spherenet/__init__.py re-exports it).
#include "bindings.hpp"

#include <spherenet/io/cloud_io.hpp>

#include <filesystem>

namespace spherenet::python {
namespace {

// A missing file is both a FileNotFoundError (what Python code catches for it) and a spherenet.InputError.
struct MissingFile : InputError {
  using InputError::InputError;
};

void define_errors(py::module_& m) {
  static py::exception<InputError> input_error(m, "InputError", PyExc_ValueError);
  input_error.doc() = "Bad input the caller can fix (the library's InputError): a ValueError.";
  const py::tuple bases = py::make_tuple(input_error, py::handle(PyExc_FileNotFoundError));
  // Kept for the life of the process, like the types register_exception makes (never decref'd at exit).
  static PyObject* missing_file = PyErr_NewExceptionWithDoc(
      "spherenet._core.MissingFileError", "A cloud file that does not exist: an InputError and a FileNotFoundError.",
      bases.ptr(), nullptr);
  if (missing_file == nullptr) throw py::error_already_set();
  m.attr("MissingFileError") = py::handle(missing_file);
  // By value: pybind11's ExceptionTranslator is void (*)(std::exception_ptr).
  py::register_exception_translator([](std::exception_ptr p) {  // NOLINT(performance-unnecessary-value-param)
    try {
      if (p) std::rethrow_exception(p);
    } catch (const MissingFile& e) {
      PyErr_SetString(missing_file, e.what());
    } catch (const InputError& e) {
      PyErr_SetString(input_error.ptr(), e.what());
    }
  });
}

py::array_t<double> read_cloud_array(const std::string& path, std::size_t min_points) {
  RawCloud cloud;
  {
    py::gil_scoped_release unlocked;
    try {
      cloud = read_cloud(path, min_points);
    } catch (const InputError& e) {
      std::error_code ec;
      if (!std::filesystem::exists(path, ec)) throw MissingFile(e.what());
      throw;
    }
  }
  for (const std::string& w : cloud.warnings)  // as spherenet_register prints them; an error under -W error
    if (PyErr_WarnEx(PyExc_UserWarning, (path + ": " + w).c_str(), 1) < 0) throw py::error_already_set();
  return to_array(cloud.points);
}

}  // namespace

void define_io(py::module_& m) {
  m.def("read_cloud", &read_cloud_array, py::arg("path"), py::arg("min_points") = std::size_t{1},
        R"(The points of a cloud file as an (N, 3) float64 array, with spherenet_register's readers: .pcd, .ply,
.las, .xyz / .txt / .csv, KITTI .bin. Non-finite points are dropped. Raises MissingFileError (a
FileNotFoundError) for a missing file and InputError (a ValueError) for any other bad file, or for fewer
than min_points points.)");
}

}  // namespace spherenet::python

PYBIND11_MODULE(_core, m) {
  m.doc() = "spherenet's compiled module: the C++ library's user tier (see the spherenet package).";
  spherenet::python::define_errors(m);
  spherenet::python::define_io(m);
  spherenet::python::define_registrar(m);
}
