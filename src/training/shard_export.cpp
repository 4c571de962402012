// SPDX-License-Identifier: BSD-3-Clause
#include <spherenet/training/shard_export.hpp>

#include <spherenet/types.hpp>
#include <spherenet/util/npy.hpp>

#include <algorithm>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iomanip>
#include <map>
#include <memory>
#include <numeric>
#include <regex>
#include <sstream>

namespace spherenet {

namespace fs = std::filesystem;

// ---------------------------------------------------------------- writer

ShardWriter::ShardWriter(std::string dir, std::size_t shard_size, std::vector<std::size_t> grid_shape)
    : dir_(std::move(dir)), shard_size_(shard_size), grid_shape_(std::move(grid_shape)) {}

void ShardWriter::add(const PatchPairs& p, int pair_id) {
  anchors_.insert(anchors_.end(), p.anchors.begin(), p.anchors.end());
  positives_.insert(positives_.end(), p.positives.begin(), p.positives.end());
  for (const auto& a : p.anchor_points) points_.insert(points_.end(), {a.x(), a.y(), a.z()});
  pair_ids_.insert(pair_ids_.end(), static_cast<std::size_t>(p.count), pair_id);
  if (pair_ids_.size() >= shard_size_) flush();
}

void ShardWriter::flush() {
  const std::size_t n = pair_ids_.size();
  if (n == 0) return;
  std::ostringstream name;
  name << "shard_" << std::setw(5) << std::setfill('0') << shards_.size();
  std::vector<std::size_t> shape = {n};
  shape.insert(shape.end(), grid_shape_.begin(), grid_shape_.end());
  const std::string base = (fs::path(dir_) / name.str()).string();
  write_npy(base + "_anchor.npy", anchors_, shape, true);
  write_npy(base + "_positive.npy", positives_, shape, true);
  write_npy(base + "_points.npy", points_, {n, 3}, false);
  write_npy_int32(base + "_pair.npy", pair_ids_, {n});
  shards_.emplace_back(name.str(), n);
  anchors_.clear();
  positives_.clear();
  points_.clear();
  pair_ids_.clear();
}

// ---------------------------------------------------------------- parts and index

std::string export_root(const std::string& out_dir, const ExportPart& part) {
  return part_folder(out_dir, part, "export");
}

namespace {

const char* const kPartKey = "  \"part\": ";

std::string part_line(const ExportPart& part, std::size_t shard_size) {
  return std::string(kPartKey) + "{\"index\": " + std::to_string(part.index) +
         ", \"count\": " + std::to_string(part.count) + ", \"shard_size\": " + std::to_string(shard_size) + "},\n";
}

}  // namespace

void write_shard_index(const std::string& path, const std::string& head, const ExportPart& part, std::size_t shard_size,
                       const ExportTotals& t, const std::vector<std::pair<std::string, std::size_t>>& shards) {
  std::ostringstream idx;
  idx << head;
  if (part.active()) idx << part_line(part, shard_size);
  idx << "  \"pairs_used\": " << t.pairs_used << ", \"pairs_skipped\": " << t.pairs_skipped
      << ", \"samples\": " << t.samples << ",\n  \"shards\": [";
  for (std::size_t i = 0; i < shards.size(); ++i)
    idx << (i ? ", " : "") << "{\"name\": \"" << shards[i].first << "\", \"count\": " << shards[i].second << "}";
  idx << "]\n}\n";
  std::ofstream os(path, std::ios::binary);
  os << idx.str();
  os.close();
  if (!os) throw InputError("cannot write '" + path + "'");
}

// ---------------------------------------------------------------- merge

namespace {

// One .npy array (format 1.0, little endian, C order, as util/npy writes them), read row by row.
class NpyReader {
 public:
  NpyReader(const fs::path& path, const std::string& descr) : path_(path.string()), is_(path, std::ios::binary) {
    char magic[10];
    if (!is_.read(magic, 10) || std::memcmp(magic, "\x93NUMPY\x01\x00", 8) != 0) fail("not a .npy 1.0 file");
    const std::size_t len =
        static_cast<unsigned char>(magic[8]) | static_cast<std::size_t>(static_cast<unsigned char>(magic[9])) << 8;
    std::string header(len, '\0');
    if (!is_.read(header.data(), static_cast<std::streamsize>(len))) fail("truncated header");
    if (header.find("'descr': '" + descr + "'") == std::string::npos) fail("dtype is not " + descr);
    if (header.find("'fortran_order': False") == std::string::npos) fail("not in C order");
    const auto open = header.find("'shape': ("), close = header.find(')', open);
    if (open == std::string::npos || close == std::string::npos) fail("no shape");
    std::istringstream dims(header.substr(open + 10, close - open - 10));
    std::string d;
    while (std::getline(dims, d, ','))
      if (d.find_first_not_of(' ') != std::string::npos) shape_.push_back(std::stoull(d));
    if (shape_.empty()) fail("scalar array");
    elem_ = descr == "<f2" ? 2 : 4;
    row_ = std::accumulate(shape_.begin() + 1, shape_.end(), std::size_t{1}, std::multiplies<>());
    data_at_ = 10 + len;
    std::error_code ec;
    if (fs::file_size(path, ec) != data_at_ + shape_[0] * row_ * elem_) fail("file size does not match its shape");
  }
  const std::vector<std::size_t>& shape() const { return shape_; }
  std::size_t rows_left() const { return shape_[0] - done_; }
  /// Next n rows, raw (elements of the file's dtype).
  void read(std::size_t n, void* dst) {
    if (n > rows_left()) fail("fewer rows than its pair ids say");
    if (!is_.is_open()) {  // resumed after suspend()
      is_.open(path_, std::ios::binary);
      is_.seekg(static_cast<std::streamoff>(data_at_ + done_ * row_ * elem_));
    }
    if (!is_.read(static_cast<char*>(dst), static_cast<std::streamsize>(n * row_ * elem_))) fail("read failed");
    done_ += n;
  }
  std::vector<std::int32_t> read_all_int32() {
    std::vector<std::int32_t> v(shape_[0] * row_);
    read(shape_[0], v.data());
    return v;
  }
  /// Closes the file (read() reopens it where it stopped): bounds the open files of a many-part merge.
  void suspend() { is_.close(); }

 private:
  [[noreturn]] void fail(const std::string& why) const { throw InputError("--merge: '" + path_ + "': " + why); }
  std::string path_;
  std::ifstream is_;
  std::vector<std::size_t> shape_;
  std::size_t row_ = 1, elem_ = 4, done_ = 0, data_at_ = 0;
};

float half_to_float(std::uint16_t h) {  // exact (every float16 is a float32)
  std::uint32_t sign = static_cast<std::uint32_t>(h & 0x8000u) << 16, exp = (h >> 10) & 0x1fu, mant = h & 0x3ffu, f;
  if (exp == 0 && mant == 0) {
    f = sign;
  } else if (exp == 0) {  // subnormal: normalise
    exp = 127 - 15 + 1;
    while ((mant & 0x400u) == 0) {
      mant <<= 1;
      --exp;
    }
    f = sign | exp << 23 | (mant & 0x3ffu) << 13;
  } else if (exp == 31) {
    f = sign | 0x7f800000u | mant << 13;
  } else {
    f = sign | (exp + 127 - 15) << 23 | mant << 13;
  }
  float out;
  std::memcpy(&out, &f, 4);
  return out;
}

struct Part {
  int index = 0;
  fs::path dir;
  std::string head;  // index.json up to the part line
  std::size_t shard_size = 0;
  ExportTotals totals;
  std::vector<std::pair<std::string, std::size_t>> shards;
};

Part read_part_index(int k, int n, const fs::path& dir) {
  Part p;
  p.index = k;
  p.dir = dir;
  const fs::path path = dir / "index.json";
  std::ifstream is(path, std::ios::binary);
  if (!is) throw InputError("--merge: '" + path.string() + "' is missing: that part has not finished (rerun its job)");
  std::string line, rest;
  bool seen_part = false;
  while (std::getline(is, line)) {
    if (!seen_part && line.rfind(kPartKey, 0) == 0) {
      seen_part = true;
      int pk = -1, pn = -1;
      unsigned long long size = 0;
      if (std::sscanf(line.c_str(), "  \"part\": {\"index\": %d, \"count\": %d, \"shard_size\": %llu}", &pk, &pn,
                      &size) != 3 ||
          pk != k || pn != n || size == 0)
        throw InputError("--merge: '" + path.string() + "' names another part than its folder");
      p.shard_size = static_cast<std::size_t>(size);
    } else if (!seen_part) {
      p.head += line + "\n";
    } else {
      rest += line + "\n";
    }
  }
  if (!seen_part) throw InputError("--merge: '" + path.string() + "' is not the index of a part (no \"part\" line)");
  unsigned long long used = 0, skipped = 0, samples = 0;
  if (std::sscanf(rest.c_str(), "  \"pairs_used\": %llu, \"pairs_skipped\": %llu, \"samples\": %llu", &used, &skipped,
                  &samples) != 3)
    throw InputError("--merge: '" + path.string() + "': no totals");
  p.totals = {used, skipped, samples};
  const std::regex shard_rule("\\{\"name\": \"(shard_[0-9]+)\", \"count\": ([0-9]+)\\}");
  for (std::sregex_iterator it(rest.begin(), rest.end(), shard_rule), end; it != end; ++it)
    p.shards.emplace_back((*it)[1].str(), std::stoull((*it)[2].str()));
  return p;
}

// A run of samples of one pair inside a part, in the part's order.
struct Run {
  std::int32_t pair = 0;
  std::size_t count = 0;
  int part = 0;
};

// Reads a part's shards one after another.
class PartReader {
 public:
  explicit PartReader(const Part& p) : part_(p) {}
  void read(std::size_t n, std::size_t grid, std::vector<float>& a, std::vector<float>& b, Points& pts) {
    while (!anchor_ || anchor_->rows_left() == 0) open_next();
    std::vector<std::uint16_t> half(n * grid);
    anchor_->read(n, half.data());
    a.resize(half.size());
    std::transform(half.begin(), half.end(), a.begin(), half_to_float);
    positive_->read(n, half.data());
    b.resize(half.size());
    std::transform(half.begin(), half.end(), b.begin(), half_to_float);
    std::vector<float> xyz(3 * n);
    points_->read(n, xyz.data());
    pts.resize(n);
    for (std::size_t i = 0; i < n; ++i) pts[i] = Point(xyz[3 * i], xyz[3 * i + 1], xyz[3 * i + 2]);
  }
  void suspend() {
    for (auto* r : {anchor_.get(), positive_.get(), points_.get()})
      if (r) r->suspend();
  }

 private:
  void open_next() {
    if (next_ >= part_.shards.size()) throw InputError("--merge: " + part_.dir.string() + ": ran out of samples");
    const std::string base = (part_.dir / part_.shards[next_++].first).string();
    anchor_ = std::make_unique<NpyReader>(base + "_anchor.npy", "<f2");
    positive_ = std::make_unique<NpyReader>(base + "_positive.npy", "<f2");
    points_ = std::make_unique<NpyReader>(base + "_points.npy", "<f4");
  }
  const Part& part_;
  std::size_t next_ = 0;
  std::unique_ptr<NpyReader> anchor_, positive_, points_;
};

// The part folders of `out` by k: part-<k>-of-<N>, one N, every k once. `out` must not hold a merge yet.
std::map<int, fs::path> find_part_dirs(const fs::path& out, const std::string& out_dir) {
  const std::regex name_rule("part-([0-9]{1,7})-of-([0-9]{1,7})");
  std::map<int, fs::path> dirs;
  int count = -1;
  for (const auto& entry : fs::directory_iterator(out)) {
    const std::string name = entry.path().filename().string();
    if (name == "index.json" || name.rfind("shard_", 0) == 0)
      throw InputError("--merge: '" + out_dir + "' already holds " + name + " (merged before?)");
    std::smatch m;
    if (!entry.is_directory() || !std::regex_match(name, m, name_rule)) continue;
    const int k = std::stoi(m[1].str()), n = std::stoi(m[2].str());
    if (count >= 0 && n != count)
      throw InputError("--merge: '" + out_dir + "' holds parts of " + std::to_string(count) + " and of " +
                       std::to_string(n) + ": merge one job array at a time");
    if (k >= n) throw InputError("--merge: '" + name + "' is not a part (K must be below N)");
    count = n;
    dirs[k] = entry.path();
  }
  if (count < 0) throw InputError("--merge: no part-K-of-N folders in '" + out_dir + "'");
  std::string missing;
  for (int k = 0; k < count; ++k)
    if (!dirs.count(k)) missing += (missing.empty() ? "" : ", ") + std::to_string(k);
  if (!missing.empty())
    throw InputError("--merge: parts " + missing + " of " + std::to_string(count) + " are missing in '" + out_dir +
                     "'");
  return dirs;
}

// The parts' indexes, all exported with the same parameters.
std::vector<Part> read_parts(const std::map<int, fs::path>& dirs) {
  const int count = static_cast<int>(dirs.size());
  std::vector<Part> parts;
  for (const auto& [k, dir] : dirs) {
    parts.push_back(read_part_index(k, count, dir));
    const Part& p = parts.back();
    if (p.head != parts.front().head || p.shard_size != parts.front().shard_size)
      throw InputError("--merge: " + dir.filename().string() + " was exported with other parameters than " +
                       parts.front().dir.filename().string() + " (their index.json differ)");
  }
  return parts;
}

// Appends the runs of shard `name` (n samples) of part `p` to `runs`, from its pair ids, after checking
// its arrays' shapes against the index and the grid shape of the other shards (set by the first).
void add_shard_runs(const Part& p, const std::string& name, std::size_t n, int count,
                    std::vector<std::size_t>& grid_shape, std::vector<Run>& runs) {
  const std::string base = (p.dir / name).string();
  NpyReader pair(base + "_pair.npy", "<i4");
  NpyReader a(base + "_anchor.npy", "<f2"), b(base + "_positive.npy", "<f2"), x(base + "_points.npy", "<f4");
  const std::vector<std::size_t> g(a.shape().begin() + 1, a.shape().end());
  if (grid_shape.empty()) grid_shape = g;
  if (a.shape()[0] != n || b.shape() != a.shape() || x.shape() != std::vector<std::size_t>{n, 3} ||
      pair.shape() != std::vector<std::size_t>{n} || g != grid_shape || g.size() != 4)
    throw InputError("--merge: '" + base + "_*.npy': shapes do not match index.json");
  const std::vector<std::int32_t> ids = pair.read_all_int32();
  for (std::size_t i = 0; i < ids.size(); ++i) {
    if (ids[i] < 0 || ids[i] % count != p.index)
      throw InputError("--merge: '" + base + "_pair.npy': pair " + std::to_string(ids[i]) + " is not part " +
                       std::to_string(p.index) + "'s");
    if (i > 0 && ids[i] == ids[i - 1])
      ++runs.back().count;
    else
      runs.push_back({ids[i], 1, p.index});
  }
}

// Every pair's run of samples in pair order; shapes checked against the index before any writing.
std::vector<Run> collect_runs(const std::vector<Part>& parts, std::vector<std::size_t>& grid_shape) {
  const int count = static_cast<int>(parts.size());
  std::vector<Run> runs;
  for (const Part& p : parts) {
    std::size_t samples = 0;
    for (const auto& [name, n] : p.shards) {
      add_shard_runs(p, name, n, count, grid_shape, runs);
      samples += n;
    }
    if (samples != p.totals.samples)
      throw InputError("--merge: " + p.dir.string() + ": shards hold " + std::to_string(samples) +
                       " samples, index.json says " + std::to_string(p.totals.samples));
  }
  std::stable_sort(runs.begin(), runs.end(), [](const Run& a, const Run& b) { return a.pair < b.pair; });
  for (std::size_t i = 1; i < runs.size(); ++i)
    if (runs[i].pair == runs[i - 1].pair)
      throw InputError("--merge: pair " + std::to_string(runs[i].pair) + " appears twice (split or duplicated)");
  return runs;
}

// Copies the runs, in order, from the parts' shards into new shards of `writer`.
void copy_runs(const std::vector<Part>& parts, const std::vector<Run>& runs, std::size_t grid,
               std::size_t max_open_parts, ShardWriter& writer) {
  std::vector<PartReader> readers(parts.begin(), parts.end());
  for (const Run& r : runs) {
    PatchPairs pp;
    pp.count = static_cast<int>(r.count);
    pp.grid_size = static_cast<int>(grid);
    readers[r.part].read(r.count, grid, pp.anchors, pp.positives, pp.anchor_points);
    // Pairs visit the parts round-robin: with more parts than open files allowed, each closes after use.
    if (parts.size() > max_open_parts) readers[r.part].suspend();
    writer.add(pp, r.pair);
  }
  writer.flush();
}

}  // namespace

PatchMergeSummary merge_patch_parts(const std::string& out_dir, std::size_t max_open_parts) {
  const fs::path out(out_dir);
  std::error_code ec;
  if (!fs::is_directory(out, ec)) throw InputError("--merge: '" + out_dir + "' is not a directory");
  const std::vector<Part> parts = read_parts(find_part_dirs(out, out_dir));
  std::vector<std::size_t> grid_shape;
  const std::vector<Run> runs = collect_runs(parts, grid_shape);

  PatchMergeSummary s;
  s.parts = static_cast<int>(parts.size());
  if (grid_shape.empty()) grid_shape = {0, 0, 0, 0};
  const std::size_t grid = grid_shape[0] * grid_shape[1] * grid_shape[2] * grid_shape[3];
  ShardWriter writer(out_dir, parts.front().shard_size, grid_shape);
  copy_runs(parts, runs, grid, max_open_parts, writer);
  for (const Part& p : parts) {
    s.totals.pairs_used += p.totals.pairs_used;
    s.totals.pairs_skipped += p.totals.pairs_skipped;
    s.totals.samples += p.totals.samples;
  }
  write_shard_index((out / "index.json").string(), parts.front().head, ExportPart{}, 0, s.totals, writer.shards());
  s.shards = writer.shards().size();
  for (const Part& p : parts) fs::remove_all(p.dir, ec);
  return s;
}

}  // namespace spherenet
