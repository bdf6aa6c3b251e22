#include "datasets/json_io.h"

#include <cstdio>
#include <deque>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <mutex>

#include "core/error.h"

namespace stablegrasp::datasets {

using nlohmann::json;

json ReadJsonFile(const std::string& path) {
  std::ifstream f(path);
  if (!f) throw core::InputError("missing file '" + path + "'");
  try {
    return json::parse(f);
  } catch (const json::exception& e) {
    throw core::InputError("corrupt JSON '" + path + "': " + e.what());
  }
}

namespace {

/// A parsed file and what it was parsed from.
struct CachedFile {
  std::string path;
  std::uintmax_t size{0};
  std::filesystem::file_time_type modified;
  std::shared_ptr<const json> parsed;
};

constexpr size_t kCachedFiles = 8;
/// Smaller files are parsed again each time: that is cheap, and a file rewritten within the
/// file system's timestamp granularity with the same size (a fuzzer's inputs) is never stale.
constexpr std::uintmax_t kMinCachedBytes = 64 * 1024;

}  // namespace

std::shared_ptr<const json> ReadJsonFileCached(const std::string& path) {
  static std::mutex mutex;
  static std::deque<CachedFile> cache;  // most recent first
  std::error_code ec;
  const std::uintmax_t size = std::filesystem::file_size(path, ec);
  if (ec) throw core::InputError("missing file '" + path + "'");
  if (size < kMinCachedBytes) return std::make_shared<const json>(ReadJsonFile(path));
  const auto modified = std::filesystem::last_write_time(path, ec);
  if (ec) throw core::InputError("missing file '" + path + "'");
  {
    const std::lock_guard<std::mutex> lock(mutex);
    for (const CachedFile& c : cache)
      if (c.path == path && c.size == size && c.modified == modified) return c.parsed;
  }
  auto parsed = std::make_shared<const json>(ReadJsonFile(path));
  const std::lock_guard<std::mutex> lock(mutex);
  std::erase_if(cache, [&](const CachedFile& c) { return c.path == path; });
  cache.push_front({path, size, modified, parsed});
  if (cache.size() > kCachedFiles) cache.pop_back();
  return parsed;
}

void WriteJsonFile(const std::string& path, const json& j) {
  if (path == "-") {
    std::cout << j.dump(2) << "\n";
    return;
  }
  WriteTextFile(path, j.dump(2) + "\n");
}

void WriteTextFile(const std::string& path, const std::string& text) {
  // Written beside and renamed: a killed run never leaves half a file under the real name.
  const std::string partial = path + ".partial";
  {
    std::ofstream f(partial, std::ios::binary);
    f << text;
    f.close();
    if (!f) {
      std::remove(partial.c_str());
      throw core::InputError("cannot write '" + path + "'");
    }
  }
  if (std::rename(partial.c_str(), path.c_str()) != 0) {
    std::remove(partial.c_str());
    throw core::InputError("cannot write '" + path + "'");
  }
}

json VectorToJson(const Eigen::Vector3d& v) { return json::array({v.x(), v.y(), v.z()}); }

json PoseToJson(const core::Pose& X) {
  json rows = json::array();
  for (int r = 0; r < 4; ++r)
    rows.push_back({X.matrix()(r, 0), X.matrix()(r, 1), X.matrix()(r, 2), X.matrix()(r, 3)});
  return rows;
}

core::Pose PoseFromJson(const json& j) {
  core::Pose X = core::Pose::Identity();
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 4; ++c) X.matrix()(r, c) = j.at(r).at(c).get<double>();
  return X;
}

json BoardToJson(const TagBoard& board) {
  json tags = json::array();
  for (const auto& t : board.tags) tags.push_back({{"id", t.id}, {"X_CT", PoseToJson(t.X_CT)}});
  return {{"family", board.family}, {"tag_size", board.tag_size}, {"tags", tags}};
}

TagBoard BoardFromJson(const json& b, const std::string& what) {
  TagBoard board;
  try {
    board.family = b.value("family", "tag36h11");
    board.tag_size = b.at("tag_size").get<double>();
    for (const auto& t : b.at("tags"))
      board.tags.push_back({IntOf(t.at("id")), PoseFromJson(t.at("X_CT"))});
  } catch (const json::exception& e) {
    throw core::InputError(what +
                           " is malformed (needs tag_size and tags with id and X_CT): " + e.what());
  }
  try {
    ValidateBoard(board);
  } catch (const core::InputError& e) {
    throw core::InputError(what + ": " + e.what());
  }
  return board;
}

}  // namespace stablegrasp::datasets
