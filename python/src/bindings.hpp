// SPDX-License-Identifier: BSD-3-Clause
#pragma once
// What the translation units of spherenet._core share: numpy <-> library conversions and the define_*
// functions that module.cpp calls, one per concern.
#include <spherenet/registration/registrar.hpp>
#include <spherenet/registration/setup.hpp>
#include <spherenet/types.hpp>

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include <string>

namespace spherenet::python {

namespace py = pybind11;

/// An (N, 3) array of any real dtype and memory layout as points in double: float32 / float64 arrays are
/// read in place through their strides (no intermediate copy), other real dtypes converted once.
/// InputError (spherenet.InputError, a ValueError) for another shape; TypeError for a non-real dtype.
/// Non-finite rows are dropped by the readers' rule (checked_cloud); none left is an InputError naming `name`.
PointsD to_points(const py::handle& array, const std::string& name);

/// (N, 3) float64 array of offset + points.
py::array_t<double> to_array(const Points& points, const Eigen::Vector3d& offset);
py::array_t<double> to_array(const PointsD& points);
/// (K, D) float32 copy of a descriptor matrix.
py::array_t<float> to_array(const DescriptorMatrix& descriptors);

/// The Python Result of a registration (python/spherenet/_result.py), its fields converted in one place.
py::object make_result(const RegistrationResult& result, const RunSetup& setup, const std::string& json);

void define_io(py::module_& m);
void define_registrar(py::module_& m);

}  // namespace spherenet::python
