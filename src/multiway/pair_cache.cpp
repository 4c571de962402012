// SPDX-License-Identifier: BSD-3-Clause
#include <spherenet/multiway/pair_cache.hpp>
#include <spherenet/multiway/scene_io.hpp>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>

#include <unistd.h>

namespace spherenet {
namespace {

std::string hex(std::uint64_t v) {
  char text[20];
  std::snprintf(text, sizeof(text), "%016llx", static_cast<unsigned long long>(v));
  return text;
}

}  // namespace

std::uint64_t features_identity(const ScanFeatures& s) {
  const Features& f = s.features;
  std::uint64_t h = fnv1a_64(s.offset.data(), 3 * sizeof(double));
  h = fnv1a_64(f.viewpoint.data(), 3 * sizeof(float), h);
  for (const Point& p : f.keypoints) h = fnv1a_64(p.data(), 3 * sizeof(float), h);
  h = fnv1a_64(f.descriptors.data(), static_cast<std::size_t>(f.descriptors.size()) * sizeof(float), h);
  for (const Point& p : f.surface) h = fnv1a_64(p.data(), 3 * sizeof(float), h);
  for (const Point& p : f.evidence_surface) h = fnv1a_64(p.data(), 3 * sizeof(float), h);
  return h;
}

PairCache::PairCache(const std::string& dir, std::string settings)
    : dir_(dir + "/pairs"), settings_(std::move(settings)) {
  std::error_code ec;
  std::filesystem::create_directories(dir_, ec);
  if (ec) throw InputError("--cache " + dir + ": cannot create " + dir_);
}

std::string PairCache::path_of(std::uint64_t id_i, std::uint64_t id_j) const {
  const std::uint64_t settings = fnv1a_64(settings_.data(), settings_.size());
  return dir_ + "/" + hex(id_i) + "-" + hex(id_j) + "-" + hex(settings) + ".json";
}

std::optional<GraphEdge> PairCache::load(int i, int j, const ScanFeatures& scan_i, const ScanFeatures& scan_j) const {
  const std::uint64_t id_i = features_identity(scan_i), id_j = features_identity(scan_j);
  std::ifstream in(path_of(id_i, id_j));
  if (!in) return std::nullopt;
  std::stringstream text;
  text << in.rdbuf();
  try {
    EdgeFile file = parse_edge_file(text.str(), "pair cache");
    if (file.settings != settings_ || file.scans != std::vector<std::string>{hex(id_i), hex(id_j)} ||
        file.edges.size() != 1)
      return std::nullopt;
    GraphEdge e = file.edges[0];
    e.i = i;
    e.j = j;
    return e;
  } catch (const InputError&) {
    return std::nullopt;  // damaged: registered again
  }
}

void PairCache::store(const GraphEdge& edge, const ScanFeatures& scan_i, const ScanFeatures& scan_j) const {
  const std::uint64_t id_i = features_identity(scan_i), id_j = features_identity(scan_j);
  EdgeFile file{{hex(id_i), hex(id_j)}, settings_, 1, {edge}};
  const std::string target = path_of(id_i, id_j);
  const std::string temporary = target + ".tmp" + std::to_string(::getpid());
  {
    std::ofstream out(temporary, std::ios::trunc);
    out << edge_file_json(file);
    if (!out) throw InputError("--cache: cannot write " + temporary);
  }
  std::error_code ec;
  std::filesystem::rename(temporary, target, ec);
  if (ec) throw InputError("--cache: cannot rename " + temporary + " to " + target);
}

}  // namespace spherenet
