#pragma once
// Helpers shared by the tests: temporary files.

#include <sys/wait.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

namespace stablegrasp::testing {

/// A fresh directory under the system temp dir, removed at scope exit.
class TempDir {
 public:
  TempDir() {
    path_ = std::filesystem::temp_directory_path() /
            ("stablegrasp_test_" + std::to_string(::getpid()) + "_" + std::to_string(counter_++));
    std::filesystem::create_directories(path_);
  }
  ~TempDir() { std::filesystem::remove_all(path_); }
  std::string File(const std::string& name) const { return (path_ / name).string(); }
  std::string Write(const std::string& name, const std::string& content) const {
    std::filesystem::create_directories(std::filesystem::path(File(name)).parent_path());
    std::ofstream(File(name), std::ios::binary) << content;
    return File(name);
  }

 private:
  std::filesystem::path path_;
  static inline int counter_ = 0;
};

/// The whole file at `path` ("" when it cannot be read).
inline std::string ReadBytes(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(f), {});
}

/// A JSON file's contents (null when missing or invalid, so the assertions that follow fail).
inline nlohmann::json ReadJson(const std::string& path) {
  std::ifstream f(path);
  return nlohmann::json::parse(f, nullptr, false);
}

/// What a run of the stablegrasp binary (path in STABLEGRASP_BIN, set by CMake) returned.
struct CliResult {
  int code{-1};
  std::string out;  ///< Standard output and error together.
};

/// Runs a shell command line; its standard output and error together.
inline CliResult RunShell(const std::string& command) {
  FILE* pipe = popen((command + " 2>&1").c_str(), "r");
  CliResult r;
  if (pipe == nullptr) return r;
  std::array<char, 4096> buf;
  while (size_t n = fread(buf.data(), 1, buf.size(), pipe)) r.out.append(buf.data(), n);
  const int status = pclose(pipe);
  r.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return r;
}

/// Runs `stablegrasp ARGS` through the shell, as a user would.
inline CliResult RunCli(const std::string& args) {
  const char* bin = std::getenv("STABLEGRASP_BIN");
  return RunShell(std::string(bin != nullptr ? bin : "stablegrasp") + " " + args);
}

/// Runs `stablegrasp ARGS`; its exit code, and its output in `out` when given.
inline int CliCode(const std::string& args, std::string* out = nullptr) {
  const CliResult r = RunCli(args);
  if (out != nullptr) *out = r.out;
  return r.code;
}

/// A results JSON without what depends on the machine or the batch: every key naming a time,
/// timings_ms, stage_ms, seconds, mean_stage_ms_per_scene, resumed and shard, and `also`.
inline nlohmann::json StableJson(const nlohmann::json& j,
                                 const std::vector<std::string>& also = {}) {
  if (j.is_object()) {
    nlohmann::json out = nlohmann::json::object();
    for (const auto& [k, v] : j.items()) {
      if (k.find("time") != std::string::npos || k == "timings_ms" || k == "stage_ms" ||
          k == "seconds" || k == "mean_stage_ms_per_scene" || k == "resumed" || k == "shard" ||
          std::find(also.begin(), also.end(), k) != also.end())
        continue;
      out[k] = StableJson(v, also);
    }
    return out;
  }
  if (j.is_array()) {
    nlohmann::json out = nlohmann::json::array();
    for (const auto& v : j) out.push_back(StableJson(v, also));
    return out;
  }
  return j;
}

/// Calls `f`, which must throw an exception whose what() contains `part` (gtest failures
/// otherwise).
template <class Exception, class F>
void ExpectThrowContaining(F&& f, const std::string& part) {
  try {
    f();
    ADD_FAILURE() << "no exception; expected one saying '" << part << "'";
  } catch (const Exception& e) {
    EXPECT_NE(std::string(e.what()).find(part), std::string::npos) << e.what();
  }
}

/// A calibration.json made for another camera (1280x720) than the default datasets' (640x480):
/// a one-scene dataset under `dir`/hd, calibrated from its tag image. Its path, or "" (with the CLI
/// output in `error`) when generating or calibrating failed.
inline std::string OtherCameraCalibration(const TempDir& dir, std::string* error) {
  const CliResult g =
      RunCli("generate --out " + dir.File("hd") + " --scenes 1 --seed 2 --camera 1280x720");
  if (g.code != 0) return *error = g.out, "";
  const std::string hd = dir.File("hd/test/000000");
  const CliResult c = RunCli("calibrate --image " + hd + "/gray/000000.png --board " + hd +
                             "/scene_cell.json --intrinsics " + hd + "/scene_camera.json --out " +
                             dir.File("hd_calibration.json"));
  if (c.code != 0) return *error = c.out, "";
  return dir.File("hd_calibration.json");
}

}  // namespace stablegrasp::testing
