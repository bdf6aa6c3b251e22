#pragma once
/// @file JSON files and the JSON forms of poses and tag boards, shared by every reader and writer.

#include <nlohmann/json.hpp>
#include <memory>
#include <string>

#include "core/types.h"
#include "datasets/tag_board.h"

namespace stablegrasp::datasets {

/// @throws core::InputError for a missing file or invalid JSON, naming the file.
nlohmann::json ReadJsonFile(const std::string& path);
/// ReadJsonFile, parsed once while the file keeps its size and modification time: the last few
/// files of 64 KiB or more read stay parsed (a scene's scene_camera.json and scene_gt.json are
/// read for each of its images). Safe from several threads. @throws as ReadJsonFile.
std::shared_ptr<const nlohmann::json> ReadJsonFileCached(const std::string& path);
/// Pretty-printed; "-" writes to standard output. Written beside and renamed (WriteTextFile).
/// @throws core::InputError if it cannot write.
void WriteJsonFile(const std::string& path, const nlohmann::json& j);
/// A text file written beside (path.partial) and renamed, so that a killed run never leaves half
/// a file under the real name. @throws core::InputError if it cannot write.
void WriteTextFile(const std::string& path, const std::string& text);

/// A vector as [x, y, z].
nlohmann::json VectorToJson(const Eigen::Vector3d& v);

/// A pose as a 4x4 row-major matrix (m).
nlohmann::json PoseToJson(const core::Pose& X);
/// @throws nlohmann::json::exception for a malformed matrix.
core::Pose PoseFromJson(const nlohmann::json& j);

/// An integer field: nlohmann's get<int>() of a float outside int's range is undefined behaviour
/// (found by tests/fuzz/fuzz_results on a board tag id of 1e86). @throws nlohmann::json's
/// type_error (as get<int>() does for a string) when `j` is no integer that fits an int.
inline int IntOf(const nlohmann::json& j) {
  const double v = j.is_number() ? j.get<double>() : 0.5;
  if (!(v >= -2147483648.0 && v <= 2147483647.0) ||
      v != static_cast<double>(static_cast<long long>(v)))
    throw nlohmann::json::type_error::create(302, "not an integer of int's range: " + j.dump(), &j);
  return static_cast<int>(v);
}

/// IntOf the value under `key` of a JSON object; `fallback` when the key is missing.
/// @throws nlohmann::json's exceptions as IntOf, or for `j` no object.
inline int IntOr(const nlohmann::json& j, const char* key, int fallback) {
  return j.contains(key) ? IntOf(j.at(key)) : fallback;
}

/// The number under `key` of a JSON object; `fallback` when `j` is no object, the key is missing
/// or its value is not a number (a NaN is written as null).
inline double NumberOr(const nlohmann::json& j, const char* key, double fallback) {
  return j.is_object() && j.contains(key) && j[key].is_number() ? j[key].get<double>() : fallback;
}

/// {family, tag_size, tags: [{id, X_CT}]}.
nlohmann::json BoardToJson(const TagBoard& board);
/// @throws core::InputError (with `what` in the message) for a malformed or invalid board.
TagBoard BoardFromJson(const nlohmann::json& j, const std::string& what);

}  // namespace stablegrasp::datasets
