#pragma once
/// @file JSON files and the JSON forms of poses and tag boards, shared by every reader and writer.

#include <nlohmann/json.hpp>
#include <string>

#include "core/types.h"
#include "datasets/tag_board.h"

namespace stablegrasp::datasets {

/// @throws core::InputError for a missing file or invalid JSON, naming the file.
nlohmann::json ReadJsonFile(const std::string& path);
/// Pretty-printed; "-" writes to standard output. @throws core::InputError if it cannot write.
void WriteJsonFile(const std::string& path, const nlohmann::json& j);

/// A vector as [x, y, z].
nlohmann::json VectorToJson(const Eigen::Vector3d& v);

/// A pose as a 4x4 row-major matrix (m).
nlohmann::json PoseToJson(const core::Pose& X);
/// @throws nlohmann::json::exception for a malformed matrix.
core::Pose PoseFromJson(const nlohmann::json& j);

/// {family, tag_size, tags: [{id, X_CT}]}.
nlohmann::json BoardToJson(const TagBoard& board);
/// @throws core::InputError (with `what` in the message) for a malformed or invalid board.
TagBoard BoardFromJson(const nlohmann::json& j, const std::string& what);

}  // namespace stablegrasp::datasets
