// SPDX-License-Identifier: BSD-3-Clause
// Output of the benchmark runner: per-pair CSV, summary markdown in the paper's table shapes, JSON,
// PNG plots of the sweeps.
#include <spherenet/eval/benchmark.hpp>
#include <spherenet/eval/plot.hpp>
#include <spherenet/util/json.hpp>
#include <spherenet/util/paths.hpp>

#include <nlohmann/json.hpp>

#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <sstream>

namespace fs = std::filesystem;

namespace spherenet::eval {

namespace {

std::string pct(double v, int digits = 1) {
  if (!std::isfinite(v)) return "-";
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%.*f", digits, 100.0 * v);
  return buf;
}
std::string num(double v, int digits = 3) {
  if (!std::isfinite(v)) return "-";
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%.*f", digits, v);
  return buf;
}
// 6 significant digits, as the report has always printed its numbers; NaN and inf are null.
nlohmann::ordered_json json_num(double v) {
  if (!std::isfinite(v)) return nullptr;
  return round_significant(v, 6);
}
nlohmann::ordered_json json_nums(const std::vector<double>& values) {
  nlohmann::ordered_json a = nlohmann::ordered_json::array();
  for (double v : values) a.push_back(json_num(v));
  return a;
}

std::string noise_text(const RunResult& r) { return r.noise.label() + (r.rotated ? " rotated" : ""); }
std::string run_name(const RunResult& r) {
  return r.method + " " + r.benchmark + " kp" + std::to_string(r.keypoints) + " " + noise_text(r);
}

bool is_kitti(const BenchmarkConfig& c) { return c.dataset_type == DatasetType::Kitti; }

// Runs of one method setting across benchmarks share their fragments: the runtime table pools them.
struct RuntimeRow {
  std::string method;
  int keypoints;
  std::string noise;
  double describe_sum = 0;
  int fragments = 0, from_cache = 0;
  double match_sum = 0, ransac_sum = 0;
  int pairs = 0;
};

std::vector<RuntimeRow> runtime_rows(const BenchmarkReport& rep) {
  std::vector<RuntimeRow> rows;
  for (const auto& r : rep.runs) {
    auto it = std::find_if(rows.begin(), rows.end(), [&](const RuntimeRow& x) {
      return x.method == r.method && x.keypoints == r.keypoints && x.noise == noise_text(r);
    });
    if (it == rows.end()) {
      rows.push_back({r.method, r.keypoints, noise_text(r)});
      it = rows.end() - 1;
    }
    it->describe_sum += r.seconds_describe * r.fragments_described;
    it->fragments += r.fragments_described;
    it->from_cache += r.fragments_from_cache;
    const int n = r.summary.pooled.num_evaluated;
    it->match_sum += r.seconds_match * n;
    it->ransac_sum += r.seconds_ransac * n;
    it->pairs += n;
  }
  return rows;
}

void summary_table(std::ostringstream& md, const BenchmarkReport& rep, const BenchmarkConfig& cfg, bool pooled) {
  const bool kitti = is_kitti(cfg);
  md << "| Method | Benchmark | Keypoints | Noise | Pairs | FMR (%) | IR (%) | RR (%) | RR all pairs (%) | RRE (deg) | "
        "RTE (m) |"
     << (kitti ? " Success (%) |" : "") << "\n|---|---|---|---|---|---|---|---|---|---|---|" << (kitti ? "---|" : "")
     << "\n";
  for (const auto& r : rep.runs) {
    const Summary& s = pooled ? r.summary.pooled : r.summary.scene_mean;
    md << "| " << r.method << " | " << r.benchmark << " | " << r.keypoints << " | " << noise_text(r) << " | "
       << s.num_evaluated << "/" << s.num_pairs << " | " << pct(s.fmr) << " | " << pct(s.inlier_ratio) << " | "
       << pct(s.rr_official) << " | " << pct(s.rr_all) << " | " << num(s.rre_deg, 2) << " | " << num(s.rte, 3) << " |"
       << (kitti ? " " + pct(s.kitti_success) + " |" : "") << "\n";
  }
}

// A sweep table: rows = method x benchmark, columns = swept values, cells FMR / IR / RR.
template <typename KeyFn>
void sweep_table(std::ostringstream& md, const BenchmarkReport& rep, const std::string& axis, KeyFn key) {
  std::vector<double> values;
  std::vector<std::string> rows;
  for (const auto& r : rep.runs) {
    if (std::find(values.begin(), values.end(), key(r)) == values.end()) values.push_back(key(r));
    const std::string row = r.method + " | " + r.benchmark;
    if (std::find(rows.begin(), rows.end(), row) == rows.end()) rows.push_back(row);
  }
  md << "| Method | Benchmark |";
  for (double v : values) md << " " << axis << " " << num(v, v == std::round(v) ? 0 : 3) << " |";
  md << "\n|---|---|";
  for (std::size_t k = 0; k < values.size(); ++k) md << "---|";
  md << "\n";
  for (const auto& row : rows) {
    md << "| " << row << " |";
    for (double v : values) {
      auto it = std::find_if(rep.runs.begin(), rep.runs.end(),
                             [&](const RunResult& r) { return r.method + " | " + r.benchmark == row && key(r) == v; });
      if (it == rep.runs.end()) {
        md << " - |";
        continue;
      }
      const Summary& s = it->summary.scene_mean;
      md << " " << pct(s.fmr) << " / " << pct(s.inlier_ratio) << " / " << pct(s.rr_official) << " |";
    }
    md << "\n";
  }
}

void write_csv(const BenchmarkReport& rep, const fs::path& file) {
  std::ofstream out(file);
  if (!out) throw InputError("cannot write " + file.string());
  out << "method,keypoints,noise,noise_level,rotated,benchmark,scene,i,j,consecutive,has_info,overlap,evaluated,"
         "skip_reason,num_correspondences,num_gt_inliers,inlier_ratio,feature_match,converged,rr_error,registered,"
         "rre_deg,rte,kitti_success,ransac_inliers,ransac_inlier_ratio,trusted,trust_inliers,inlier_spread,seconds_"
         "match,seconds_ransac,seconds_align,free_space_share";
  for (const std::string& name : confidence_feature_names()) out << ",cf_" << name;
  out << ",confidence,keypoints_used\n";
  for (const auto& r : rep.runs)
    for (const auto& p : r.pairs) {
      out << r.method << "," << r.keypoints << "," << paper_number(r.noise.type) << "," << r.noise.level() << ","
          << r.rotated << "," << r.benchmark << "," << p.scene << "," << p.i << "," << p.j << "," << p.consecutive
          << "," << p.has_info << "," << p.overlap << "," << p.evaluated << "," << p.skip_reason << ","
          << p.num_correspondences << "," << p.num_gt_inliers << "," << p.inlier_ratio << "," << p.feature_match << ","
          << p.converged << "," << p.rr_error << "," << p.registered << "," << p.rre_deg << "," << p.rte << ","
          << p.kitti_ok << "," << p.ransac_inliers << "," << p.ransac_inlier_ratio << "," << p.trusted << ","
          << p.trust_inliers << "," << p.inlier_spread << "," << p.seconds_match << "," << p.seconds_ransac << ","
          << p.seconds_align << "," << p.free_space_share;
      for (const double f : p.confidence_features) out << "," << f;
      out << "," << p.confidence << "," << p.keypoints_used << "\n";
    }
}

nlohmann::ordered_json summary_json(const Summary& s) {
  return {{"pairs", s.num_pairs},
          {"evaluated", s.num_evaluated},
          {"rr_pairs", s.num_rr_pairs},
          {"fmr", json_num(s.fmr)},
          {"inlier_ratio", json_num(s.inlier_ratio)},
          {"rr_official", json_num(s.rr_official)},
          {"rr_all", json_num(s.rr_all)},
          {"rre_deg", json_num(s.rre_deg)},
          {"rte", json_num(s.rte)},
          {"kitti_success", json_num(s.kitti_success)},
          {"seconds_align", json_num(s.seconds_align)}};
}

nlohmann::ordered_json run_json(const RunResult& r) {
  nlohmann::ordered_json scenes = nlohmann::ordered_json::object();
  for (std::size_t s = 0; s < r.summary.scenes.size(); ++s)
    scenes[r.summary.scenes[s]] = summary_json(r.summary.per_scene[s]);
  return {{"method", r.method},
          {"benchmark", r.benchmark},
          {"keypoints", r.keypoints},
          {"noise_type", paper_number(r.noise.type)},
          {"noise_level", json_num(r.noise.level())},
          {"rotated", r.rotated},
          {"scene_mean", summary_json(r.summary.scene_mean)},
          {"pooled", summary_json(r.summary.pooled)},
          {"scenes", scenes},
          {"fmr_vs_tau1", json_nums(r.fmr_vs_tau1)},
          {"fmr_vs_tau2", json_nums(r.fmr_vs_tau2)},
          {"seconds_describe_per_fragment", json_num(r.seconds_describe)},
          {"fragments_described", r.fragments_described},
          {"fragments_from_cache", r.fragments_from_cache},
          {"seconds_match_per_pair", json_num(r.seconds_match)},
          {"seconds_ransac_per_pair", json_num(r.seconds_ransac)}};
}

void write_json(const BenchmarkReport& rep, const BenchmarkConfig& cfg, const fs::path& file) {
  std::ofstream out(file);
  if (!out) throw InputError("cannot write " + file.string());
  nlohmann::ordered_json j = {{"dataset", rep.dataset_name},
                              {"seed", cfg.seed},
                              {"seconds_total", json_num(rep.seconds_total)},
                              {"thresholds",
                               {{"tau1", json_num(cfg.thresholds.inlier_distance)},
                                {"tau2", json_num(cfg.thresholds.inlier_ratio)},
                                {"rr_rmse", json_num(cfg.thresholds.rr_rmse)}}},
                              {"tau1_curve", json_nums(cfg.tau1_curve)},
                              {"tau2_curve", json_nums(cfg.tau2_curve)},
                              {"missing_pairs", rep.missing_pairs},
                              {"notes", rep.notes},
                              {"runs", nlohmann::ordered_json::array()}};
  for (const RunResult& r : rep.runs) j["runs"].push_back(run_json(r));
  out << j.dump(2, ' ', false, nlohmann::ordered_json::error_handler_t::replace) << "\n";
}

void write_plots(const BenchmarkReport& rep, const BenchmarkConfig& cfg, const fs::path& dir) {
  // Curves are drawn for the first keypoint count / noise level only, one series per method x benchmark.
  std::vector<PlotSeries> t1, t2;
  std::set<std::string> seen;
  for (const auto& r : rep.runs) {
    const std::string name = r.method + " " + r.benchmark;
    if (!seen.insert(name).second) continue;
    t1.push_back({name, cfg.tau1_curve, r.fmr_vs_tau1});
    t2.push_back({name, cfg.tau2_curve, r.fmr_vs_tau2});
  }
  PlotConfig pc;
  pc.y_label = "FMR (%)";
  pc.title = "FMR VS INLIER DISTANCE TAU1";
  pc.x_label = "TAU1 (M)";
  write_line_plot((dir / "fmr_vs_tau1.png").string(), t1, pc);
  pc.title = "FMR VS INLIER RATIO TAU2";
  pc.x_label = "TAU2";
  write_line_plot((dir / "fmr_vs_tau2.png").string(), t2, pc);

  auto sweep = [&](auto key, bool log_x, const std::string& title, const std::string& xl, const std::string& file) {
    std::map<std::string, PlotSeries> by_name;
    std::vector<std::string> order;
    for (const auto& r : rep.runs) {
      const std::string name = r.method + " " + r.benchmark;
      if (!by_name.count(name)) order.push_back(name), by_name[name].name = name;
      by_name[name].x.push_back(key(r));
      by_name[name].y.push_back(r.summary.scene_mean.rr_official);
    }
    std::vector<PlotSeries> s;
    s.reserve(order.size());
    for (const auto& n : order) s.push_back(by_name[n]);
    PlotConfig p;
    p.title = title;
    p.x_label = xl;
    p.y_label = "RR (%)";
    p.log_x = log_x;
    write_line_plot((dir / file).string(), s, p);
  };
  if (cfg.keypoints.size() > 1)
    sweep([](const RunResult& r) { return double(r.keypoints); }, true, "RR VS KEYPOINTS", "KEYPOINTS",
          "rr_vs_keypoints.png");
  if (cfg.noise_levels.size() > 1)
    sweep([](const RunResult& r) { return r.noise.level(); }, false,
          "RR VS NOISE " + std::to_string(paper_number(cfg.noise_type)) + " INTENSITY",
          cfg.noise_type == NoiseType::Outliers ? "RATIO" : "SIGMA (M)", "rr_vs_noise.png");
}

}  // namespace

std::string summary_markdown(const BenchmarkReport& rep, const BenchmarkConfig& cfg) {
  std::ostringstream md;
  md << "# Benchmark: " << rep.dataset_name << "\n\n";
  md << "Seed " << cfg.seed << "; tau1 = " << cfg.thresholds.inlier_distance
     << " m, tau2 = " << pct(cfg.thresholds.inlier_ratio, 0)
     << "%, RR: official 3DMatch error <= " << cfg.thresholds.rr_rmse
     << "^2 (gt.info); RR counts non-consecutive pairs, \"RR all pairs\" every pair with gt.info. "
     << "RRE/RTE: means over the registered pairs. Total time " << num(rep.seconds_total, 1) << " s.\n\n";
  if (!rep.missing_pairs.empty()) {
    md << "## Pairs not evaluated (missing fragment or keypoint files; counted as failures)\n\n";
    for (const auto& m : rep.missing_pairs) md << "* " << m << "\n";
    md << "\n";
  }
  if (!rep.notes.empty()) {
    md << "## Notes\n\n";
    for (const auto& n : rep.notes) md << "* " << n << "\n";
    md << "\n";
  }
  md << "## Results (scene mean, as in the paper)\n\n";
  summary_table(md, rep, cfg, false);
  md << "\n## Results (pooled over all pairs)\n\n";
  summary_table(md, rep, cfg, true);
  if (cfg.keypoints.size() > 1) {
    md << "\n## Keypoint sweep (FMR / IR / RR, %, scene mean)\n\n";
    sweep_table(md, rep, "kp", [](const RunResult& r) { return double(r.keypoints); });
  }
  if (cfg.noise_levels.size() > 1) {
    md << "\n## Noise " << paper_number(cfg.noise_type) << " intensity sweep (FMR / IR / RR, %, scene mean)\n\n";
    sweep_table(md, rep, cfg.noise_type == NoiseType::Outliers ? "ratio" : "sigma",
                [](const RunResult& r) { return r.noise.level(); });
  }
  md << "\n## FMR vs tau1 (tau2 = " << pct(cfg.thresholds.inlier_ratio, 0) << "%, pooled, %)\n\n| Run |";
  for (double t : cfg.tau1_curve) md << " " << num(t, 2) << " |";
  md << "\n|---|";
  for (std::size_t k = 0; k < cfg.tau1_curve.size(); ++k) md << "---|";
  md << "\n";
  for (const auto& r : rep.runs) {
    md << "| " << run_name(r) << " |";
    for (double v : r.fmr_vs_tau1) md << " " << pct(v) << " |";
    md << "\n";
  }
  md << "\n## FMR vs tau2 (tau1 = " << cfg.thresholds.inlier_distance << " m, pooled, %)\n\n| Run |";
  for (double t : cfg.tau2_curve) md << " " << num(t, 2) << " |";
  md << "\n|---|";
  for (std::size_t k = 0; k < cfg.tau2_curve.size(); ++k) md << "---|";
  md << "\n";
  for (const auto& r : rep.runs) {
    md << "| " << run_name(r) << " |";
    for (double v : r.fmr_vs_tau2) md << " " << pct(v) << " |";
    md << "\n";
  }
  md << "\n## Runtime (seconds; threads = " << (cfg.threads > 0 ? std::to_string(cfg.threads) : "all") << ")\n\n"
     << "| Method | Keypoints | Noise | Descriptor (s/fragment) | Matching (s/pair) | RANSAC (s/pair) | "
        "Matching + RANSAC (s/pair) | Total (s/pair) |\n|---|---|---|---|---|---|---|---|\n";
  for (const auto& row : runtime_rows(rep)) {
    const double d = row.fragments ? row.describe_sum / row.fragments : NAN;
    const double m = row.pairs ? row.match_sum / row.pairs : NAN, s = row.pairs ? row.ransac_sum / row.pairs : NAN;
    md << "| " << row.method << " | " << row.keypoints << " | " << row.noise << " | " << num(d) << " | " << num(m)
       << " | " << num(s) << " | " << num(m + s) << " | " << num(2 * d + m + s) << " |\n";
  }
  md << "\nTotal per pair = 2 x descriptor + matching + RANSAC (the paper's convention: both fragments described)."
     << "\nDescriptor time covers downsampling, keypoint sampling and the descriptor (not file loading or "
        "noise); fragments read from --cache report the time measured when they were computed.\n";
  // Scene-wise tables
  md << "\n## Scene-wise results\n";
  for (const auto& r : rep.runs) {
    md << "\n### " << run_name(r)
       << "\n\n| Scene | Pairs | FMR (%) | IR (%) | RR (%) | RR all pairs (%) | RRE (deg) | RTE (m) |\n"
       << "|---|---|---|---|---|---|---|---|\n";
    auto row = [&](const std::string& name, const Summary& s) {
      md << "| " << name << " | " << s.num_evaluated << "/" << s.num_pairs << " | " << pct(s.fmr) << " | "
         << pct(s.inlier_ratio) << " | " << pct(s.rr_official) << " | " << pct(s.rr_all) << " | " << num(s.rre_deg, 2)
         << " | " << num(s.rte) << " |\n";
    };
    for (std::size_t s = 0; s < r.summary.scenes.size(); ++s) row(r.summary.scenes[s], r.summary.per_scene[s]);
    row("**scene mean**", r.summary.scene_mean);
    row("**pooled**", r.summary.pooled);
  }
  return md.str();
}

void ensure_writable_dir(const std::string& dir, const std::string& what) {
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (!fs::is_directory(dir))
    throw InputError(what + ": cannot create folder '" + dir + "'" + (ec ? " (" + ec.message() + ")" : ""));
  // A folder can exist and still refuse files (permissions, read-only or pseudo file systems): only a
  // write tells. The pid keeps two runs into one folder from removing each other's probe.
  const fs::path probe = fs::path(dir) / (".spherenet_write_probe." + std::to_string(::getpid()));
  if (!can_create_file(probe.string())) throw InputError(what + ": cannot write into folder '" + dir + "'");
}

namespace {

// Folder name of one run setting: method, keypoints, noise, rotation and benchmark, in file-name characters.
std::string run_folder(const RunResult& r) {
  std::string name = r.method + "_kp" + std::to_string(r.keypoints) + "_" + r.noise.label() +
                     (r.rotated ? "_rotated" : "") + "_" + r.benchmark;
  for (char& c : name)
    if (!std::isalnum(static_cast<unsigned char>(c)) && c != '-' && c != '_' && c != '.') c = '-';
  return name;
}

void write_estimates(const BenchmarkReport& rep, const fs::path& dir) {
  for (const auto& r : rep.runs) {
    std::map<std::string, std::ostringstream> scenes;
    for (const auto& p : r.pairs) {
      std::ostringstream& out = scenes[p.scene];
      if (!p.evaluated || !p.converged) continue;  // no estimate: the official evaluation counts it as a failure
      out << p.i << "\t" << p.j << "\t" << p.num_fragments << "\n";
      char row[160];
      for (int k = 0; k < 4; ++k) {
        std::snprintf(row, sizeof(row), "%.10e\t%.10e\t%.10e\t%.10e\n", p.T_est(k, 0), p.T_est(k, 1), p.T_est(k, 2),
                      p.T_est(k, 3));
        out << row;
      }
    }
    for (const auto& [scene, text] : scenes) {
      const fs::path folder = dir / "estimates" / run_folder(r) / scene;
      std::error_code ec;
      fs::create_directories(folder, ec);
      std::ofstream out(folder / "est.log");
      if (!out) throw InputError("cannot write " + (folder / "est.log").string());
      out << text.str();
    }
  }
}

}  // namespace

void write_report(const BenchmarkReport& rep, const BenchmarkConfig& cfg) {
  if (cfg.out_dir.empty()) return;
  const fs::path dir(cfg.out_dir);
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (!fs::is_directory(dir)) throw InputError("cannot create output folder " + cfg.out_dir);
  write_csv(rep, dir / "pairs.csv");
  write_estimates(rep, dir);
  {
    std::ofstream md(dir / "summary.md");
    if (!md) throw InputError("cannot write " + (dir / "summary.md").string());
    md << summary_markdown(rep, cfg);
  }
  write_json(rep, cfg, dir / "summary.json");
  if (!rep.runs.empty()) write_plots(rep, cfg, dir);
}

}  // namespace spherenet::eval
