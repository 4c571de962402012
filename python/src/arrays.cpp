// SPDX-License-Identifier: BSD-3-Clause
// numpy arrays in and out. Points cross into the library as PointsD, one copy made straight from the
// caller's buffer whatever its order or strides, since the library keeps its own vector anyway.
#include "bindings.hpp"

#include <spherenet/io/cloud_io.hpp>

#include <cstring>

namespace spherenet::python {
namespace {

std::string shape_text(const py::array& a) {
  std::string s = "(";
  for (py::ssize_t i = 0; i < a.ndim(); ++i) s += (i ? ", " : "") + std::to_string(a.shape(i));
  return s + (a.ndim() == 1 ? ",)" : ")");
}

template <typename T>
PointsD copy_rows(const py::array& a) {
  const auto view = a.unchecked<T, 2>();  // strided access: C, Fortran or sliced layouts alike
  PointsD points(static_cast<std::size_t>(view.shape(0)));
  for (py::ssize_t i = 0; i < view.shape(0); ++i)
    points[static_cast<std::size_t>(i)] = {double(view(i, 0)), double(view(i, 1)), double(view(i, 2))};
  return points;
}

// Integer and other real dtypes: one conversion to float64 (the copy that cannot be avoided).
py::array as_float64(const py::array& a, const std::string& name) {
  const char kind = a.dtype().kind();
  if (kind != 'f' && kind != 'i' && kind != 'u')
    throw py::type_error(name + ": expected an array of real numbers, got dtype " + std::string(py::str(a.dtype())));
  return py::array_t<double, py::array::forcecast>::ensure(a);
}

}  // namespace

PointsD to_points(const py::handle& object, const std::string& name) {
  py::array a = py::array::ensure(object);
  if (!a) throw py::type_error(name + ": expected an (N, 3) numpy array of points");
  const bool is_double = py::isinstance<py::array_t<double>>(a), is_float = py::isinstance<py::array_t<float>>(a);
  if (!is_double && !is_float) a = as_float64(a, name);
  if (a.ndim() != 2 || a.shape(1) != 3)
    throw InputError(name + ": expected an (N, 3) array of points, got shape " + shape_text(a));
  PointsD points = is_float ? copy_rows<float>(a) : copy_rows<double>(a);
  return checked_cloud(std::move(points), name).points;
}

py::array_t<double> to_array(const Points& points, const Eigen::Vector3d& offset) {
  py::array_t<double> out({static_cast<py::ssize_t>(points.size()), py::ssize_t{3}});
  auto view = out.mutable_unchecked<2>();
  for (std::size_t i = 0; i < points.size(); ++i) {
    const Eigen::Vector3d p = offset + points[i].cast<double>();
    for (int k = 0; k < 3; ++k) view(static_cast<py::ssize_t>(i), k) = p[k];
  }
  return out;
}

py::array_t<double> to_array(const PointsD& points) {
  py::array_t<double> out({static_cast<py::ssize_t>(points.size()), py::ssize_t{3}});
  auto view = out.mutable_unchecked<2>();
  for (std::size_t i = 0; i < points.size(); ++i)
    for (int k = 0; k < 3; ++k) view(static_cast<py::ssize_t>(i), k) = points[i][k];
  return out;
}

py::array_t<float> to_array(const DescriptorMatrix& d) {
  py::array_t<float> out({static_cast<py::ssize_t>(d.rows()), static_cast<py::ssize_t>(d.cols())});
  if (d.size() > 0) std::memcpy(out.mutable_data(), d.data(), static_cast<std::size_t>(d.size()) * sizeof(float));
  return out;
}

}  // namespace spherenet::python
