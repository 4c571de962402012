// SPDX-License-Identifier: BSD-3-Clause
// Parts of a dataset (job arrays) and their merge: the files of every part move into the output folder and
// the manifest of the whole dataset is assembled from the parts' manifests, line by line in global order.
#include <spherenet/synth/dataset_parts.hpp>
#include <spherenet/types.hpp>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <map>
#include <regex>
#include <sstream>
#include <utility>
#include <vector>

namespace spherenet::synth {

namespace fs = std::filesystem;

std::string part_root(const std::string& out_dir, const DatasetPart& part) {
  return part_folder(out_dir, part, "dataset");
}

namespace {

// A part's manifest.json split where the per-item statistics are: the writers put one item per line
// between a line ending in `_stats": [` and the line `  ]`.
struct Manifest {
  std::string head;                // up to and including the `_stats": [` line
  std::vector<std::string> items;  // one line each, without the separating comma
  std::string tail;                // from the `  ]` line on
};

bool ends_with(const std::string& s, const std::string& suffix) {
  return s.size() >= suffix.size() && s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0;
}

Manifest read_manifest(const fs::path& path) {
  std::ifstream is(path, std::ios::binary);
  if (!is) throw InputError("'" + path.string() + "' is missing: that part has not finished (rerun its job)");
  Manifest m;
  std::string line;
  int stage = 0;  // 0 head, 1 items, 2 tail
  while (std::getline(is, line)) {
    if (stage == 0) {
      m.head += line + "\n";
      if (ends_with(line, "_stats\": [")) stage = 1;
    } else if (stage == 1 && line != "  ]") {
      if (!line.empty() && line.back() == ',') line.pop_back();
      m.items.push_back(line);
    } else {
      stage = 2;
      m.tail += line + "\n";
    }
  }
  if (stage != 2 || m.head.find("\"generator\": \"spherenet_synth ") == std::string::npos)
    throw InputError("'" + path.string() + "' is not a spherenet_synth manifest");
  return m;
}

std::string generator_of(const std::string& head) {
  const std::string key = "\"generator\": \"";
  const auto at = head.find(key) + key.size();
  return head.substr(at, head.find('"', at) - at);
}

void move_file(const fs::path& from, const fs::path& to) {
  std::error_code ec;
  fs::create_directories(to.parent_path(), ec);
  if (ec) throw InputError("cannot create '" + to.parent_path().string() + "': " + ec.message());
  fs::rename(from, to, ec);
  if (ec) {  // another file system: copy, then remove
    ec.clear();
    fs::copy_file(from, to, ec);
    if (!ec) fs::remove(from, ec);
    if (ec) throw InputError("cannot move '" + from.string() + "' to '" + to.string() + "': " + ec.message());
  }
}

// The part folders of `out`: part-<k>-of-<N>, one N, every k once. Returns them by k.
std::map<int, fs::path> find_parts(const fs::path& out, const std::string& out_dir) {
  const std::regex name_rule("part-([0-9]{1,7})-of-([0-9]{1,7})");
  std::map<int, fs::path> parts;
  int count = -1;
  for (const auto& entry : fs::directory_iterator(out)) {
    std::smatch m;
    const std::string name = entry.path().filename().string();
    if (!entry.is_directory() || !std::regex_match(name, m, name_rule)) continue;
    const int k = std::stoi(m[1].str()), n = std::stoi(m[2].str());
    if (count >= 0 && n != count)
      throw InputError("--merge: '" + out_dir + "' holds parts of " + std::to_string(count) + " and of " +
                       std::to_string(n) + " (" + name + "): merge one job array at a time");
    if (k >= n) throw InputError("--merge: '" + name + "' is not a part (K must be below N)");
    count = n;
    parts[k] = entry.path();
  }
  if (count < 0) throw InputError("--merge: no part-K-of-N folders in '" + out_dir + "'");
  std::string missing;
  for (int k = 0; k < count; ++k)
    if (!parts.count(k)) missing += (missing.empty() ? "" : ", ") + std::to_string(k);
  if (!missing.empty())
    throw InputError("--merge: parts " + missing + " of " + std::to_string(count) + " are missing in '" + out_dir +
                     "'");
  return parts;
}

// The parts' manifests: same parameters everywhere; part k holds the items k, k + N, ... in that order.
std::vector<Manifest> read_part_manifests(const std::map<int, fs::path>& parts) {
  std::vector<Manifest> manifests;
  for (const auto& [k, dir] : parts) {
    manifests.push_back(read_manifest(dir / "manifest.json"));
    if (manifests.back().head != manifests.front().head || manifests.back().tail != manifests.front().tail)
      throw InputError("--merge: " + dir.filename().string() + " was made with other parameters than " +
                       parts.at(0).filename().string() + " (their manifest.json headers differ)");
  }
  const int count = static_cast<int>(parts.size());
  std::size_t total = 0;
  for (const auto& m : manifests) total += m.items.size();
  for (int k = 0; k < count; ++k) {
    const std::size_t expected = total / count + (static_cast<std::size_t>(k) < total % count ? 1 : 0);
    if (manifests[k].items.size() != expected)
      throw InputError("--merge: " + parts.at(k).filename().string() + " lists " +
                       std::to_string(manifests[k].items.size()) + " items, expected " + std::to_string(expected) +
                       " of " + std::to_string(total));
  }
  return manifests;
}

using FileMoves = std::vector<std::pair<fs::path, fs::path>>;

// Every file of every part and where it goes, checked against what is already there before anything
// moves; `folders` gets every folder of the parts (also empty ones, so that the layout is the same).
FileMoves plan_moves(const fs::path& out, const std::map<int, fs::path>& parts, std::vector<fs::path>& folders) {
  std::error_code ec;
  FileMoves moves;
  for (const auto& [k, dir] : parts)
    for (const auto& entry : fs::recursive_directory_iterator(dir)) {
      const fs::path rel = fs::relative(entry.path(), dir);
      if (entry.is_directory()) {
        folders.push_back(out / rel);
        continue;
      }
      if (rel == "manifest.json") continue;
      const fs::path target = out / rel;
      if (fs::exists(target, ec) || fs::is_symlink(target, ec))
        throw InputError("--merge: '" + target.string() + "' exists already (from " + dir.filename().string() + ")");
      moves.emplace_back(entry.path(), target);
    }
  std::sort(moves.begin(), moves.end());
  for (std::size_t i = 1; i < moves.size(); ++i)
    if (moves[i].second == moves[i - 1].second)
      throw InputError("--merge: two parts both hold '" + moves[i].second.string() + "'");
  return moves;
}

// The whole dataset's manifest: the parts' items interleaved back into global order.
void write_merged_manifest(const fs::path& out, const std::vector<Manifest>& manifests, std::size_t total) {
  const std::size_t count = manifests.size();
  std::ostringstream manifest;
  manifest << manifests.front().head;
  for (std::size_t i = 0; i < total; ++i)
    manifest << manifests[i % count].items[i / count] << (i + 1 < total ? "," : "") << "\n";
  manifest << manifests.front().tail;
  const fs::path tmp = out / "manifest.json.merge-tmp";
  {
    std::ofstream os(tmp, std::ios::binary);
    os << manifest.str();
    os.close();
    if (!os) throw InputError("cannot write '" + tmp.string() + "'");
  }
  std::error_code ec;
  fs::rename(tmp, out / "manifest.json", ec);
  if (ec) throw InputError("cannot write '" + (out / "manifest.json").string() + "': " + ec.message());
}

}  // namespace

MergeSummary merge_dataset_parts(const std::string& out_dir) {
  const fs::path out(out_dir);
  std::error_code ec;
  if (!fs::is_directory(out, ec)) throw InputError("--merge: '" + out_dir + "' is not a directory");
  const std::map<int, fs::path> parts = find_parts(out, out_dir);
  if (fs::exists(out / "manifest.json", ec))
    throw InputError("--merge: '" + (out / "manifest.json").string() +
                     "' exists already (merged before, or an unsharded run wrote there)");
  const std::vector<Manifest> manifests = read_part_manifests(parts);
  std::size_t total = 0;
  for (const auto& m : manifests) total += m.items.size();

  std::vector<fs::path> folders;
  const FileMoves moves = plan_moves(out, parts, folders);
  for (const auto& f : folders) {
    fs::create_directories(f, ec);
    if (ec) throw InputError("cannot create '" + f.string() + "': " + ec.message());
  }
  for (const auto& [from, to] : moves) move_file(from, to);
  write_merged_manifest(out, manifests, total);
  for (const auto& [k, dir] : parts) fs::remove_all(dir, ec);

  MergeSummary s;
  s.parts = static_cast<int>(parts.size());
  s.items = static_cast<int>(total);
  s.files = moves.size();
  s.generator = generator_of(manifests.front().head);
  return s;
}

}  // namespace spherenet::synth
