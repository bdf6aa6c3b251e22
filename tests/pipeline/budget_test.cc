// The default time budget counts work (core::WorkClock), not wall time: the same scans give the
// same files at any machine load. With the budget in wall time a busy machine lost grasps
// (docs/results.md, "Deterministic budget"), and this test failed.

#include <gtest/gtest.h>

#include <atomic>
#include <filesystem>
#include <regex>
#include <string>
#include <thread>
#include <vector>

#include "tests/test_util.h"

namespace stablegrasp {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

/// `value` without the keys that hold times (as scripts/compare_outputs.py strips them).
json WithoutTimes(const json& value) {
  static const std::regex timing("(_ms|^ms_|^seconds$|^latency|_seconds$|per_s$)");
  if (value.is_object()) {
    json out = json::object();
    for (const auto& [k, v] : value.items())
      if (!std::regex_search(k, timing)) out[k] = WithoutTimes(v);
    return out;
  }
  if (value.is_array()) {
    json out = json::array();
    for (const json& v : value) out.push_back(WithoutTimes(v));
    return out;
  }
  return value;
}

/// Keeps one core busy while it lives.
class BusyCore {
 public:
  BusyCore()
      : thread_([this] {
          volatile double x = 1;
          while (!stop_) x = x * 1.0000001 + 1e-9;
        }) {}
  ~BusyCore() {
    stop_ = true;
    thread_.join();
  }

 private:
  std::atomic<bool> stop_{false};
  std::thread thread_;
};

TEST(DeterministicBudget, ABusyMachineGivesTheSameResults) {
  testing::TempDir d;
  ASSERT_EQ(testing::RunCli("generate --out " + d.File("ds") +
                            " --scenes 3 --seed 9301 --clutter 1")
                .code,
            0);
  const std::string run = "run --no-figures --dataset " + d.File("ds") + " --out ";
  const auto idle = testing::RunCli(run + d.File("idle"));
  testing::CliResult busy;
  {
    BusyCore core;
    busy = testing::RunCli(run + d.File("busy"));
  }
  EXPECT_EQ(idle.code, busy.code) << idle.out << busy.out;
  int compared = 0;
  for (const auto& e : fs::directory_iterator(d.File("idle/scenes"))) {
    const json a = testing::ReadJson(e.path().string());
    const json b = testing::ReadJson(d.File("busy/scenes/" + e.path().filename().string()));
    EXPECT_EQ(WithoutTimes(a), WithoutTimes(b)) << e.path().filename();
    EXPECT_FALSE(a.contains("wall_clock_cap")) << e.path().filename();
    ++compared;
  }
  EXPECT_EQ(compared, 3);
  EXPECT_EQ(WithoutTimes(testing::ReadJson(d.File("idle/summary.json"))),
            WithoutTimes(testing::ReadJson(d.File("busy/summary.json"))));
}

}  // namespace
}  // namespace stablegrasp
