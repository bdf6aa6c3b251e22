// Exit codes as the README documents them, for every command: 0 success, 1 finished without a
// usable result, 2 usage error, 3 unusable input, 4 internal error (issue #15 item 5). Codes 0 and
// 1 of each command are also asserted by that command's own tests; here every command is run for
// 2, 3 and 4, and the dataset commands finish their other images before they exit 4.
// STABLEGRASP_TEST_INTERNAL_ERROR makes a command ("command") or one image (its scene_im name) fail
// as a bug would.

#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "tests/test_util.h"

namespace stablegrasp {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

class ExitCodes : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new testing::TempDir;
    ASSERT_EQ(testing::RunCli("generate --out " + dir_->File("ds") +
                              " --scenes 2 --seed 5 --objects 2")
                  .code,
              0);
  }
  static void TearDownTestSuite() { delete dir_; }
  static std::string Ds() { return dir_->File("ds"); }
  /// Runs with STABLEGRASP_TEST_INTERNAL_ERROR=fault.
  static testing::CliResult WithFault(const std::string& fault, const std::string& args) {
    setenv("STABLEGRASP_TEST_INTERNAL_ERROR", fault.c_str(), 1);
    const testing::CliResult r = testing::RunCli(args);
    unsetenv("STABLEGRASP_TEST_INTERNAL_ERROR");
    return r;
  }
  /// Every command with arguments it accepts (out folders under `out`).
  static std::vector<std::string> Commands(const std::string& out) {
    const std::string scene = Ds() + "/test/000000";
    return {
        "plan --product box --quiet",
        "product --name box --out " + out + "/box.stl",
        "table1 --spacing 3",
        "generate --out " + out + "/gen --scenes 1",
        "board --out " + out + "/b.png --json " + out + "/b.json",
        "calibrate --image " + scene + "/gray/000000.png --board " + scene +
            "/scene_cell.json --intrinsics " + scene + "/scene_camera.json --out " + out + "/c.json",
        "calibrate-intrinsics --images " + scene + "/gray/000000.png " + scene +
            "/gray/000000.png " + scene + "/gray/000000.png --board " + scene +
            "/scene_cell.json --out " + out + "/k.json",
        "localize --dataset " + Ds() + " --out " + out + "/loc",
        "segment --dataset " + Ds() + " --out " + out + "/seg",
        "evaluate --dataset " + Ds() + " --results " + out + "/loc",
        "run --dataset " + Ds() + " --out " + out + "/run --no-figures",
        "demo --scenes 1 --out " + out + "/demo",
        "merge " + out + "/loc --out " + out + "/merged",
        "report --results " + out + "/run --out " + out + "/report.html",
    };
  }
  static testing::TempDir* dir_;
};
testing::TempDir* ExitCodes::dir_ = nullptr;

TEST_F(ExitCodes, EveryCommandExits2ForAnUnknownOption) {
  testing::TempDir out;
  for (const std::string& c : Commands(out.File(""))) {
    const auto r = testing::RunCli(c + " --no-such-option");
    EXPECT_EQ(r.code, 2) << c << "\n" << r.out;
  }
}

TEST_F(ExitCodes, EveryCommandExits4ForAnInternalErrorWithOneLine) {
  testing::TempDir out;
  for (const std::string& c : Commands(out.File(""))) {
    const auto r = WithFault("command", c);
    EXPECT_EQ(r.code, 4) << c << "\n" << r.out;
    EXPECT_NE(r.out.find("internal error: injected"), std::string::npos) << c << "\n" << r.out;
  }
}

// Unusable input: a file or folder that is not there.
TEST_F(ExitCodes, EveryCommandThatReadsAFileExits3WhenItIsMissing) {
  testing::TempDir out;
  const std::string none = out.File("missing");
  const std::vector<std::string> commands = {
      "plan --mesh " + none + ".stl",
      "product --name box --out " + none + "/no/such/folder/box.stl",
      "generate --out " + out.File("gen") + " --scenes 1 --products " + none + ".stl",
      "calibrate --image " + none + ".png --board " + none + ".json --intrinsics " + none +
          ".json --out " + out.File("c.json"),
      "calibrate-intrinsics --images " + none + "1.png " + none + "2.png " + none +
          "3.png --board " + none + ".json --out " + out.File("k.json"),
      "localize --dataset " + none + " --out " + out.File("loc"),
      "segment --dataset " + none + " --out " + out.File("seg"),
      "evaluate --dataset " + none + " --results " + none,
      "run --dataset " + none + " --out " + out.File("run"),
      "demo --scenes 1 --out " + Ds(),  // a folder that is not a demo's
      "merge " + none + " --out " + out.File("merged"),
      "report --results " + none + " --out " + out.File("r.html"),
  };
  for (const std::string& c : commands) {
    const auto r = testing::RunCli(c);
    EXPECT_EQ(r.code, 3) << c << "\n" << r.out;
  }
}

// One image failing as a bug would: that image's JSON says so, the other image is done as
// without the fault, the summary counts it, and the exit code is 4.
TEST_F(ExitCodes, ADatasetCommandFinishesTheOtherImagesThenExits4) {
  for (const std::string command : {"localize", "segment", "run"}) {
    testing::TempDir out;
    const std::string extra = command == std::string("run") ? " --no-figures" : "";
    const auto r = WithFault("000001_000000", std::string(command) + " --dataset " + Ds() +
                                                  " --out " + out.File("o") + extra);
    EXPECT_EQ(r.code, 4) << command << "\n" << r.out;
    const json bad = testing::ReadJson(out.File("o/scenes/000001_000000.json"));
    EXPECT_FALSE(bad["ok"].get<bool>()) << command;
    EXPECT_TRUE(bad.value("internal_error", false)) << command;
    const json good = testing::ReadJson(out.File("o/scenes/000000_000000.json"));
    EXPECT_TRUE(good["ok"].get<bool>()) << command << ": " << good.dump();
    const json summary = testing::ReadJson(out.File("o/summary.json"));
    EXPECT_EQ(summary["internal_errors"].get<int>(), 1) << command;
  }
}

}  // namespace
}  // namespace stablegrasp
