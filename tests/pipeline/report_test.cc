// `stablegrasp report`: one self-contained HTML page of a run, rendered for real in headless
// Chromium (the screenshot is not blank, the tables are in the DOM), with a baseline's
// differences; a folder that is not a results folder is an input error.

#include "pipeline/report.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <regex>

#include "tests/test_util.h"

namespace stablegrasp {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

std::string Read(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(f), {});
}

TEST(Base64, MatchesTheRfc4648Vectors) {
  const std::pair<const char*, const char*> vectors[] = {{"", ""},
                                                         {"f", "Zg=="},
                                                         {"fo", "Zm8="},
                                                         {"foo", "Zm9v"},
                                                         {"foob", "Zm9vYg=="},
                                                         {"fooba", "Zm9vYmE="},
                                                         {"foobar", "Zm9vYmFy"}};
  for (const auto& [in, out] : vectors) EXPECT_EQ(pipeline::Base64(in), out) << in;
  EXPECT_EQ(pipeline::Base64(std::string("\xff\x00\x80", 3)), "/wCA");
}

class ReportCli : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new testing::TempDir;
    ASSERT_EQ(testing::RunCli("generate --out " + dir_->File("ds") +
                              " --scenes 3 --seed 9 --objects 3-4 --clutter 1")
                  .code,
              0);
    for (const char* out : {"a", "b"}) {
      const auto r =
          testing::RunCli("run --time-budget-ms 0 --dataset " + dir_->File("ds") + " --out " +
                          dir_->File(out) + (std::string(out) == "b" ? " --pick-passes 1" : ""));
      ASSERT_LE(r.code, 1) << r.out;
      ASSERT_EQ(testing::RunCli("evaluate --dataset " + dir_->File("ds") + " --results " +
                                dir_->File(out))
                    .code,
                0);
    }
  }
  static void TearDownTestSuite() { delete dir_; }
  static testing::TempDir* dir_;
};
testing::TempDir* ReportCli::dir_ = nullptr;

TEST_F(ReportCli, ASelfContainedPageWithTablesChartsAndFigures) {
  const std::string html = dir_->File("report.html");
  const auto r = testing::RunCli("report --results " + dir_->File("a") + " --baseline " +
                                 dir_->File("b") + " --out " + html);
  ASSERT_EQ(r.code, 0) << r.out;
  const std::string page = Read(html);
  for (const char* id : {"summary", "per-model", "objects", "worst", "baseline"})
    EXPECT_NE(page.find(std::string("id=\"") + id + "\""), std::string::npos) << id;
  EXPECT_NE(page.find("<svg"), std::string::npos);
  EXPECT_NE(page.find("rotation error CDF"), std::string::npos);
  EXPECT_NE(page.find("data:image/jpeg;base64,"), std::string::npos) << "no figure embedded";
  // No network: nothing loaded from elsewhere.
  EXPECT_FALSE(std::regex_search(page, std::regex(R"((src|href)\s*=\s*"(https?:)?//)")));
  EXPECT_EQ(page.find("<script"), std::string::npos);
  EXPECT_EQ(page.find("<link"), std::string::npos);
  // The run with pick passes against the one without: the products grasped in a later pass
  // changed (or nothing did, and the page says so).
  EXPECT_NE(page.find("objects changed."), std::string::npos);
  // Rendered for real.
  if (testing::RunShell("command -v chromium").code != 0)
    GTEST_SKIP() << "chromium is not installed (apt-get install chromium; scripts/setup.sh "
                    "installs it)";
  const std::string shot = dir_->File("shot.png");
  const std::string chromium =
      "chromium --headless --no-sandbox --disable-gpu --hide-scrollbars "
      "--user-data-dir=" +
      dir_->File("chrome") + " ";
  testing::RunShell(chromium + "--window-size=1200,1600 --screenshot=" + shot + " file://" + html);
  const cv::Mat img = cv::imread(shot, cv::IMREAD_GRAYSCALE);
  ASSERT_FALSE(img.empty()) << "no screenshot";
  cv::Scalar mean, stddev;
  cv::meanStdDev(img, mean, stddev);
  EXPECT_GT(stddev[0], 20) << "blank screenshot";
  EXPECT_GT(cv::countNonZero(img < 200), img.rows * img.cols / 100) << "almost nothing drawn";
  const auto dom = testing::RunShell(chromium + "--dump-dom file://" + html);
  ASSERT_EQ(dom.code, 0);
  for (const char* id : {"summary", "per-model", "objects", "baseline"})
    EXPECT_NE(dom.out.find(std::string("<table id=\"") + id + "\""), std::string::npos) << id;
  // Every object of the run is a row of the objects table.
  const size_t start = dom.out.find("<table id=\"objects\"");
  const size_t end = dom.out.find("</table>", start);
  int rows = 0;
  for (size_t at = dom.out.find("<tr", start); at < end; at = dom.out.find("<tr", at + 1)) ++rows;
  const auto summary = testing::ReadJson(dir_->File("a/summary.json"));
  EXPECT_EQ(rows, summary["objects"].get<int>() + 1);  // and the header
}

// The baseline's differences count what changed: none against itself, exactly one against a
// copy in which one grasped object is marked not grasped.
TEST_F(ReportCli, TheBaselineDifferencesCountTheObjectsThatChanged) {
  namespace fs = std::filesystem;
  const std::string self = dir_->File("self.html");
  ASSERT_EQ(testing::RunCli("report --results " + dir_->File("a") + " --baseline " +
                            dir_->File("a") + " --out " + self)
                .code,
            0);
  EXPECT_NE(Read(self).find("<p>0 objects changed.</p>"), std::string::npos);
  const std::string copy = dir_->File("a-one-changed");
  fs::remove_all(copy);
  fs::copy(dir_->File("a"), copy, fs::copy_options::recursive);
  bool flipped = false;
  for (const auto& entry : fs::directory_iterator(fs::path(copy) / "scenes")) {
    nlohmann::json j = nlohmann::json::parse(Read(entry.path().string()));
    for (auto& o : j["objects"])
      if (!flipped && o.value("grasped", false)) o["grasped"] = false, flipped = true;
    std::ofstream(entry.path()) << j.dump(2);
    if (flipped) break;
  }
  ASSERT_TRUE(flipped) << "no grasped object in the run";
  const std::string one = dir_->File("one.html");
  ASSERT_EQ(testing::RunCli("report --results " + dir_->File("a") + " --baseline " + copy +
                            " --out " + one)
                .code,
            0);
  EXPECT_NE(Read(one).find("<p>1 objects changed.</p>"), std::string::npos);
}

TEST_F(ReportCli, AFolderThatIsNotAResultsFolderIsAnInputError) {
  const auto r =
      testing::RunCli("report --results " + dir_->File("ds") + " --out " + dir_->File("x.html"));
  EXPECT_EQ(r.code, 3) << r.out;
  EXPECT_NE(r.out.find("summary.json"), std::string::npos) << r.out;
  EXPECT_FALSE(fs::exists(dir_->File("x.html")));
}

// A results folder edited into another shape (an object that is a number, a summary whose
// timings are a string): an input error naming the folder, exit 3, never an internal error (4).
TEST_F(ReportCli, ResultsOfAnotherShapeAreAnInputError) {
  testing::TempDir d;
  fs::copy(dir_->File("a"), d.File("a"), fs::copy_options::recursive);
  const std::string scene = d.File("a/scenes/000000_000000.json");
  json s = testing::ReadJson(scene);
  s["objects"] = json::array({5, "x"});
  d.Write("a/scenes/000000_000000.json", s.dump());
  const auto r = testing::RunCli("report --results " + d.File("a") + " --out " + d.File("x.html"));
  EXPECT_EQ(r.code, 3) << r.out;
  EXPECT_NE(r.out.find("malformed results in '" + d.File("a") + "'"), std::string::npos) << r.out;
  EXPECT_FALSE(fs::exists(d.File("x.html")));
}

}  // namespace
}  // namespace stablegrasp
