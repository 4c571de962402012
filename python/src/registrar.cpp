// SPDX-License-Identifier: BSD-3-Clause
// spherenet.Registrar: the user tier (RegistrationOptions, prepare_run) behind the CLI's keyword spellings,
// with the SCNN models it loads kept for the next call. The GIL is released while the library works.
#include "bindings.hpp"

#include <spherenet/features/scnn_model.hpp>
#include <spherenet/io/cloud_io.hpp>
#include <spherenet/registration/result_json.hpp>

#include <pybind11/stl.h>

#include <map>
#include <mutex>
#include <optional>
#include <utility>

namespace spherenet::python {
namespace {

// One registrar's settings and loaded models. Registrar (C++) is const and thread-safe, and so is everything
// prepare_run calls except loading a model: the model cache is the one mutable state, under a mutex.
class BoundRegistrar {
 public:
  explicit BoundRegistrar(RegistrationOptions options) : options_(std::move(options)) {
    check_scale_request({options_.radius, options_.preset});
    if (options_.descriptor == DescriptorKind::Scnn && !options_.model_path.empty()) {
      RegistrarConfig config = options_.advanced;
      config.model_path = options_.model_path;
      config.num_threads = options_.num_threads;
      model(config);  // a bad model file fails here, not at the first register()
    }
  }

  const RegistrationOptions& options() const { return options_; }

  RunSetup setup(const PointsD& source, const PointsD& target) const {
    return prepare_run(options_, source, target, [this](const RegistrarConfig& c) { return model(c); });
  }

 private:
  std::shared_ptr<const ScnnModel> model(const RegistrarConfig& config) const {
    const std::lock_guard<std::mutex> lock(mutex_);
    std::shared_ptr<const ScnnModel>& slot = models_[config.model_path];
    if (!slot) slot = Registrar::load_model(config);
    return slot;
  }

  RegistrationOptions options_;
  mutable std::mutex mutex_;
  mutable std::map<std::string, std::shared_ptr<const ScnnModel>> models_;  // by RegistrarConfig::model_path
};

// Python's radius: a number of metres, or "auto" / None.
float radius_of(const py::object& radius) {
  if (radius.is_none()) return 0.f;
  if (py::isinstance<py::str>(radius)) {
    if (radius.cast<std::string>() == "auto") return 0.f;
    throw InputError("radius: expected a number of metres or 'auto', got '" + radius.cast<std::string>() + "'");
  }
  const float r = radius.cast<float>();
  if (!(r > 0.f)) throw InputError("the support radius must be a positive number (m)");
  return r;
}

struct Keywords {
  std::optional<std::string> preset, model, estimator;
  py::object radius;
  std::string descriptor;
  std::optional<int> keypoints;  // none: adaptive, up to the default count
  std::optional<float> threshold;
  bool icp = false;
  std::uint64_t seed = 0;
  int threads = 0;
};

RegistrationOptions options_of(const Keywords& k) {
  RegistrationOptions o;
  o.descriptor = parse_descriptor_kind(k.descriptor);
  o.preset = k.preset.value_or("");
  o.radius = radius_of(k.radius);
  o.model_path = k.model.value_or("");
  if (k.keypoints) {
    if (*k.keypoints < 0) throw InputError("keypoints must be >= 0");
    o.num_keypoints = *k.keypoints;
    o.adaptive_keypoints = false;
  }
  if (k.estimator) o.estimator = parse_estimator_kind(*k.estimator);
  if (k.threshold) {
    if (!(*k.threshold > 0.f)) throw InputError("the inlier threshold must be positive");
    o.inlier_threshold = *k.threshold;
  }
  o.refine_icp = k.icp;
  o.seed = k.seed;
  o.num_threads = k.threads;
  return o;
}

// Registrar(...) from Python: the keywords in the order of the signature below.
std::unique_ptr<BoundRegistrar> make_registrar(std::optional<std::string> preset, py::object radius,
                                               std::string descriptor, std::optional<std::string> model,
                                               std::optional<int> keypoints, std::optional<std::string> estimator,
                                               std::optional<float> threshold, bool icp, std::uint64_t seed,
                                               int threads) {
  Keywords k;
  k.preset = std::move(preset);
  k.radius = std::move(radius);
  k.descriptor = std::move(descriptor);
  k.model = std::move(model);
  k.keypoints = keypoints;
  k.estimator = std::move(estimator);
  k.threshold = threshold;
  k.icp = icp;
  k.seed = seed;
  k.threads = threads;
  return std::make_unique<BoundRegistrar>(options_of(k));
}

py::object register_pair(const BoundRegistrar& self, const py::handle& source, const py::handle& target) {
  const PointsD s = to_points(source, "source"), t = to_points(target, "target");
  RunSetup setup;
  RegistrationResult result;
  std::string json;
  {
    py::gil_scoped_release unlocked;  // C++ only from here
    setup = self.setup(s, t);
    result = Registrar(setup.config, setup.model).align(s, t);
    json = to_json(result);
  }
  return make_result(result, setup, json);
}

// Keypoints and descriptors of one cloud, in its frame: the cloud is moved by its centroid in whole metres
// before the float conversion, as align() moves a pair, and the keypoints are moved back.
py::tuple describe_cloud(const BoundRegistrar& self, const py::handle& points) {
  const PointsD cloud = to_points(points, "points");
  Features f;
  Eigen::Vector3d offset = Eigen::Vector3d::Zero();
  {
    py::gil_scoped_release unlocked;
    for (const auto& p : cloud) offset += p;
    offset = (offset / static_cast<double>(cloud.size())).array().round().matrix();
    const RunSetup setup = self.setup(cloud, cloud);
    f = Registrar(setup.config, setup.model).describe(to_float(cloud, offset));
  }
  return py::make_tuple(to_array(f.keypoints, offset), to_array(f.descriptors));
}

}  // namespace

void define_registrar(py::module_& m) {
  const RegistrationOptions defaults;  // the keyword defaults: the library's own (one source)
  py::class_<BoundRegistrar>(m, "Registrar", R"(Registers pairs of clouds with one set of options.

Keywords are spherenet_register's flags (docs/cli.md): preset ('object', 'indoor', 'outdoor'),
radius (metres or 'auto'), descriptor ('scnn' or 'fpfh'), model (an SCNN model file; default: the
bundled model nearest the scale), keypoints (default: 1000, then 2500, then 5000 while the result is not
trusted; a number: exactly that many for every pair), estimator ('mac' or 'ransac'; default: the scale's),
threshold (inlier threshold in metres; default R / 6), icp, seed, threads (0: all cores).
SCNN models are loaded once and kept. One Registrar may be used from several threads at once.)")
      .def(py::init(&make_registrar), py::arg("preset") = py::none(), py::arg("radius") = "auto",
           py::arg("descriptor") = to_string(defaults.descriptor), py::arg("model") = py::none(),
           py::arg("keypoints") = py::none(), py::arg("estimator") = py::none(), py::arg("threshold") = py::none(),
           py::arg("icp") = defaults.refine_icp, py::arg("seed") = defaults.seed,
           py::arg("threads") = defaults.num_threads)
      .def("register", &register_pair, py::arg("source"), py::arg("target"),
           R"(T_target_source and its evidence (a Result) for two (N, 3) arrays of points in metres.)")
      .def("describe", &describe_cloud, py::arg("points"),
           R"((keypoints (K, 3) float64, descriptors (K, D) float32) of one (N, 3) cloud.)")
      .def_property_readonly("descriptor", [](const BoundRegistrar& r) { return to_string(r.options().descriptor); })
      .def_property_readonly("keypoints", [](const BoundRegistrar& r) { return r.options().num_keypoints; })
      .def_property_readonly("seed", [](const BoundRegistrar& r) { return r.options().seed; });
}

}  // namespace spherenet::python
