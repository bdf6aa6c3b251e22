// The batch runner of the dataset commands: shards, threads, resume, and (through the CLI) the
// same outputs whatever --jobs, a resumed run after SIGKILL at seeded moments equal to one that
// ran through, and two shards that together are the whole dataset.

#include "pipeline/batch.h"

#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <optional>
#include <random>
#include <set>
#include <thread>

#include "core/error.h"
#include "datasets/json_io.h"
#include "tests/test_util.h"

namespace stablegrasp {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;
using pipeline::BatchParams;
using pipeline::ForEachImage;
using pipeline::ParseShard;
using pipeline::Shard;
using pipeline::TakeShard;

datasets::BopImageList ImageList(int scenes, int images_per_scene) {
  datasets::BopImageList list;
  for (int s = 0; s < scenes; ++s)
    for (int i = 0; i < images_per_scene; ++i) {
      datasets::BopImage im;
      im.scene_id = s;
      im.im_id = i;
      im.scene_dir = "/nowhere/" + std::to_string(s);
      list.images.push_back(im);
    }
  list.problems.push_back({"000099_000000", "a scene folder that is not a number"});
  return list;
}

TEST(Shard, ParsesIndexOverCountAndRefusesTheRest) {
  const Shard s = ParseShard("1/3");
  EXPECT_EQ(s.index, 1);
  EXPECT_EQ(s.count, 3);
  EXPECT_EQ(s.ToString(), "1/3");
  for (const char* bad : {"3/2", "0/0", "2/2", "-1/2", "a/b", "1", "1/2/3", "1/2x", ""})
    EXPECT_THROW(ParseShard(bad), core::InputError) << bad;
}

TEST(Shard, SharesPartitionTheImagesAndProblems) {
  const datasets::BopImageList list = ImageList(5, 3);
  for (int n : {1, 2, 3, 7, 40}) {
    std::multiset<std::string> seen;
    for (int i = 0; i < n; ++i) {
      const datasets::BopImageList part = TakeShard(list, {i, n});
      for (const auto& im : part.images) seen.insert(im.name());
      for (const auto& p : part.problems) seen.insert(p.first);
      // Deterministic, and balanced to within one image.
      const datasets::BopImageList again = TakeShard(list, {i, n});
      EXPECT_EQ(again.images.size(), part.images.size());
      const size_t size = part.images.size() + part.problems.size();
      EXPECT_LE(size, (16 + n - 1) / n);
      EXPECT_GE(size, 16 / n);
    }
    EXPECT_EQ(seen.size(), 16u) << n;  // every one once
    EXPECT_EQ(std::set<std::string>(seen.begin(), seen.end()).size(), 16u) << n;
  }
}

TEST(Shard, FromTheSlurmArrayVariables) {
  unsetenv("SLURM_ARRAY_TASK_ID");
  unsetenv("SLURM_ARRAY_TASK_COUNT");
  unsetenv("SLURM_ARRAY_TASK_MIN");
  EXPECT_FALSE(pipeline::ShardFromEnvironment().has_value());
  setenv("SLURM_ARRAY_TASK_ID", "5", 1);
  setenv("SLURM_ARRAY_TASK_COUNT", "4", 1);
  setenv("SLURM_ARRAY_TASK_MIN", "3", 1);  // --array=3-6
  const auto s = pipeline::ShardFromEnvironment();
  ASSERT_TRUE(s.has_value());
  EXPECT_EQ(s->ToString(), "2/4");
  setenv("SLURM_ARRAY_TASK_ID", "9", 1);  // outside the array
  EXPECT_THROW(pipeline::ShardFromEnvironment(), core::InputError);
  unsetenv("SLURM_ARRAY_TASK_ID");
  unsetenv("SLURM_ARRAY_TASK_COUNT");
  unsetenv("SLURM_ARRAY_TASK_MIN");
}

// A process that takes a while and depends only on its image.
json Slow(const datasets::BopImage& im) {
  std::this_thread::sleep_for(std::chrono::milliseconds(2 + (im.im_id * 7 + im.scene_id) % 5));
  if (im.scene_id == 2 && im.im_id == 1) throw core::InputError("no depth image");
  return {{"value", im.scene_id * 100 + im.im_id}};
}

TEST(ForEachImage, SameResultsInTheSameOrderWhateverTheThreads) {
  const datasets::BopImageList list = ImageList(4, 5);
  testing::TempDir d;
  BatchParams one;
  one.fingerprint = "f";
  const pipeline::BatchSummary a = ForEachImage(list, d.File("a"), Slow, one);
  BatchParams four = one;
  four.jobs = 4;
  int calls = 0, last = 0;
  bool ascending = true;
  four.progress = [&](int done, int total) {
    ascending = ascending && (calls == 0 ? done == 0 : done == last + 1) && total == 21;
    last = done, ++calls;
  };
  const pipeline::BatchSummary b = ForEachImage(list, d.File("b"), Slow, four);
  EXPECT_EQ(a.results, b.results);
  EXPECT_EQ(a.failures, b.failures);
  EXPECT_EQ(b.images, 21);
  EXPECT_EQ(b.failed, 2);  // the image that threw and the list's problem
  EXPECT_EQ(calls, 22);    // before the work, then after each image
  EXPECT_TRUE(ascending);
  for (const json& r : b.results) EXPECT_EQ(r["fingerprint"], "f");
  for (const auto& f : fs::directory_iterator(d.File("b/scenes")))
    EXPECT_EQ(f.path().extension(), ".json") << f.path();  // nothing left half-written
}

TEST(ForEachImage, ResumeKeepsCompleteImagesAndRedoesTheRest) {
  const datasets::BopImageList list = ImageList(2, 3);
  testing::TempDir d;
  BatchParams p;
  p.fingerprint = "f";
  const pipeline::BatchSummary first = ForEachImage(list, d.File("out"), Slow, p);
  // Damage the outputs: one truncated, one of other parameters, one whose label is missing.
  const std::string scenes = d.File("out/scenes/");
  {
    std::ifstream in(scenes + "000000_000001.json");
    const std::string text((std::istreambuf_iterator<char>(in)), {});
    std::ofstream(scenes + "000000_000001.json") << text.substr(0, text.size() / 2);
  }
  json other = datasets::ReadJsonFile(scenes + "000001_000000.json");
  other["fingerprint"] = "g";
  other["value"] = -1;
  datasets::WriteJsonFile(scenes + "000001_000000.json", other);
  p.resume = true;
  p.outputs_complete = [](const std::string& name) { return name != "000001_000002"; };
  std::set<std::string> processed;
  std::mutex m;
  const auto counting = [&](const datasets::BopImage& im) {
    const std::lock_guard<std::mutex> lock(m);
    processed.insert(im.name());
    return Slow(im);
  };
  p.jobs = 2;
  const pipeline::BatchSummary second = ForEachImage(list, d.File("out"), counting, p);
  EXPECT_EQ(processed, (std::set<std::string>{"000000_000001", "000001_000000", "000001_000002"}));
  EXPECT_EQ(second.resumed, 3);
  EXPECT_EQ(second.results, first.results);
  // A failed image is processed again (a missing file may have been put back since).
  EXPECT_EQ(second.failed, 1);
}

// --- Through the CLI -------------------------------------------------------------------------

/// Every output file of a results folder by relative path: JSONs stable, others byte for byte
/// (the BOP CSV without its time column).
std::map<std::string, std::string> Outputs(const std::string& dir) {
  std::map<std::string, std::string> out;
  for (const auto& e : fs::recursive_directory_iterator(dir)) {
    if (!e.is_regular_file()) continue;
    const std::string rel = fs::relative(e.path(), dir).string();
    std::ifstream f(e.path(), std::ios::binary);
    std::string text((std::istreambuf_iterator<char>(f)), {});
    if (e.path().extension() == ".json") {
      text = testing::StableJson(json::parse(text)).dump();
    } else if (e.path().extension() == ".csv") {
      std::istringstream lines(text);
      std::string line, kept;
      while (std::getline(lines, line)) kept += line.substr(0, line.rfind(',')) + "\n";
      text = kept;
    }
    out[rel] = text;
  }
  return out;
}

class BatchCli : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new testing::TempDir;
    ASSERT_EQ(testing::RunCli("generate --out " + dir_->File("ds") +
                              " --scenes 4 --seed 11 --objects 2-4 --clutter 0.5")
                  .code,
              0);
  }
  static void TearDownTestSuite() { delete dir_; }
  static testing::TempDir* dir_;
};
testing::TempDir* BatchCli::dir_ = nullptr;

TEST_F(BatchCli, LocalizeAndRunGiveTheSameOutputsWhateverTheJobs) {
  for (const std::string cmd : {"localize", "run"}) {
    const std::string base = cmd + " --time-budget-ms 0 --dataset " + dir_->File("ds") +
                             (cmd == "run" ? " --no-figures" : "") + " --out ";
    const auto a = testing::RunCli(base + dir_->File(cmd + "_j1") + " --jobs 1");
    const auto b = testing::RunCli(base + dir_->File(cmd + "_j2") + " --jobs 2");
    ASSERT_EQ(a.code, b.code) << a.out << b.out;
    const auto oa = Outputs(dir_->File(cmd + "_j1")), ob = Outputs(dir_->File(cmd + "_j2"));
    EXPECT_EQ(oa.size(), ob.size());
    for (const auto& [file, text] : oa) EXPECT_EQ(text, ob.at(file)) << cmd << " " << file;
  }
}

/// Finished images in a batch output: scene JSONs, not the ones being written.
int FinishedImages(const std::string& out) {
  int n = 0;
  std::error_code ec;
  for (fs::directory_iterator e(fs::path(out) / "scenes", ec), end; !ec && e != end;
       e.increment(ec))
    n += e->path().extension() == ".json" &&
         e->path().filename().string().find(".partial") == std::string::npos;
  return n;
}

/// Starts the CLI with `args` and kills it with SIGKILL `delay_ms` after `out` holds more than
/// `finished` finished images. False when it ended on its own first.
bool KillAfterProgress(const std::string& args, const std::string& out, int finished,
                       int delay_ms) {
  const pid_t pid = fork();
  if (pid == 0) {
    const std::string cmd =
        std::string(std::getenv("STABLEGRASP_BIN")) + " " + args + " > /dev/null 2>&1";
    execl("/bin/sh", "sh", "-c", ("exec " + cmd).c_str(), static_cast<char*>(nullptr));
    _exit(127);
  }
  int status = 0;
  std::optional<std::chrono::steady_clock::time_point> deadline;
  for (;;) {
    if (waitpid(pid, &status, WNOHANG) == pid) return false;
    const auto now = std::chrono::steady_clock::now();
    if (!deadline && FinishedImages(out) > finished)
      deadline = now + std::chrono::milliseconds(delay_ms);
    if (deadline && now >= *deadline) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  kill(pid, SIGKILL);
  waitpid(pid, &status, 0);
  return true;
}

// Killed with SIGKILL again and again, each time resumed: nothing truncated (every JSON parses,
// every PNG is whole) and the end equals the run that went through. Each kill comes a seeded
// 0-25 % of an image's time after the run finished one more image than it resumed with (with
// --jobs 2 the other image is then half done, or being written): so every kill lands inside the
// work, whatever the machine's speed or load (kills timed from the start alone all landed before
// the first image under a sanitizer build's slowdown next to a compile).
TEST_F(BatchCli, ResumeAfterKillsLosesNothing) {
  // Six images (the suite's four gave one kill only when the last two, processed together,
  // finished within one kill's delay of each other: seen under load on two cores).
  const std::string ds = dir_->File("ds6");
  ASSERT_EQ(testing::RunCli("generate --out " + ds + " --scenes 6 --seed 11 --objects 2-3").code, 0);
  for (const std::string cmd : {"localize", "run"}) {
    const std::string args = cmd + " --time-budget-ms 0 --jobs 2 --dataset " + ds;
    const std::string reference = dir_->File(cmd + "_ref");
    const auto start = std::chrono::steady_clock::now();
    const auto clean = testing::RunCli(args + " --out " + reference);
    const double clean_ms =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
    ASSERT_LE(clean.code, 1) << clean.out;
    const int images = FinishedImages(reference);
    ASSERT_GE(images, 3);
    const std::string out = dir_->File(cmd + "_killed");
    const std::string base = args + " --out " + out;
    std::mt19937 rng(7);
    int kills = 0;
    for (int attempt = 0; attempt < 6; ++attempt) {
      const double share = std::uniform_real_distribution<double>(0.0, 0.25)(rng);
      const int delay = static_cast<int>(share * clean_ms / images);
      if (!KillAfterProgress(base + " --resume", out, FinishedImages(out), delay)) break;
      ++kills;
      for (const auto& e : fs::recursive_directory_iterator(out)) {
        if (e.path().extension() == ".json") {
          EXPECT_FALSE(testing::ReadJson(e.path().string()).is_discarded()) << e.path();
        }
      }
    }
    EXPECT_GE(kills, 2) << cmd;
    const auto done = testing::RunCli(base + " --resume");
    const json s = testing::ReadJson(out + "/summary.json");
    EXPECT_GE(s["resumed"].get<int>(), 1) << done.out;
    const auto a = Outputs(reference), b = Outputs(out);
    EXPECT_EQ(a.size(), b.size()) << cmd;
    for (const auto& [file, text] : a)
      if (b.count(file)) {
        EXPECT_EQ(text, b.at(file)) << cmd << " " << file;
      }
  }
}

TEST_F(BatchCli, TwoShardsTogetherAreTheWholeDataset) {
  const std::string base =
      "localize --time-budget-ms 0 --jobs 1 --dataset " + dir_->File("ds") + " --out ";
  const auto whole = testing::RunCli(base + dir_->File("whole"));
  ASSERT_EQ(whole.code, 0) << whole.out;
  std::set<std::string> names;
  for (int i = 0; i < 2; ++i) {
    const std::string out = dir_->File("shard" + std::to_string(i));
    const auto r = testing::RunCli(base + out + " --shard " + std::to_string(i) + "/2");
    ASSERT_EQ(r.code, 0) << r.out;
    EXPECT_EQ(testing::ReadJson(out + "/summary.json")["shard"], std::to_string(i) + "/2");
    for (const auto& e : fs::directory_iterator(out + "/scenes")) {
      EXPECT_TRUE(names.insert(e.path().filename().string()).second) << "in two shards";
      EXPECT_EQ(testing::StableJson(testing::ReadJson(e.path().string())),
                testing::StableJson(
                    testing::ReadJson(dir_->File("whole/scenes/") + e.path().filename().string())));
    }
  }
  EXPECT_EQ(names.size(), 4u);
  // Merged, they are the whole run: scene JSONs, labels, the BOP file, the summary.
  const auto m = testing::RunCli("merge " + dir_->File("shard0") + " " + dir_->File("shard1") +
                                 " --out " + dir_->File("merged"));
  ASSERT_EQ(m.code, 0) << m.out;
  {
    auto a = Outputs(dir_->File("whole")), b = Outputs(dir_->File("merged"));
    json sb = json::parse(b.at("summary.json"));
    EXPECT_EQ(sb["missing_shards"].size(), 0u);
    EXPECT_EQ(sb["missing_images"].size(), 0u);
    for (const char* k : {"merged_from", "missing_shards", "missing_images"}) sb.erase(k);
    b["summary.json"] = sb.dump();
    EXPECT_EQ(a.size(), b.size());
    for (const auto& [file, text] : a) EXPECT_EQ(text, b[file]) << file;
  }
  // One shard only: merged, with the missing shard reported (exit 1).
  const auto half =
      testing::RunCli("merge " + dir_->File("shard1") + " --out " + dir_->File("half"));
  EXPECT_EQ(half.code, 1) << half.out;
  EXPECT_NE(half.out.find("missing shard 0/2"), std::string::npos) << half.out;
  // Refused (exit 3): a shard twice, shards of other parameters or of another dataset, a folder
  // that is not a finished batch.
  const auto twice = testing::RunCli("merge " + dir_->File("shard0") + " " + dir_->File("shard0") +
                                     " --out " + dir_->File("m2"));
  EXPECT_EQ(twice.code, 3) << twice.out;
  EXPECT_NE(twice.out.find("overlap"), std::string::npos) << twice.out;
  ASSERT_EQ(
      testing::RunCli(base + dir_->File("other_params") + " --shard 1/2 --max-tilt-deg 0").code, 0);
  ASSERT_EQ(
      testing::RunCli("generate --out " + dir_->File("ds_other") + " --scenes 2 --seed 12").code,
      0);
  ASSERT_EQ(testing::RunCli("localize --time-budget-ms 0 --jobs 1 --dataset " +
                            dir_->File("ds_other") + " --shard 1/2 --out " + dir_->File("other_ds"))
                .code,
            0);
  for (const char* other : {"other_params", "other_ds"}) {
    const auto r = testing::RunCli("merge " + dir_->File("shard0") + " " + dir_->File(other) +
                                   " --out " + dir_->File(std::string("m_") + other));
    EXPECT_EQ(r.code, 3) << other << ": " << r.out;
    EXPECT_NE(r.out.find("different commands, parameters, versions or datasets"), std::string::npos)
        << r.out;
  }
  fs::remove(dir_->File("shard1/summary.json"));  // as a shard killed before its end leaves it
  const auto unfinished = testing::RunCli("merge " + dir_->File("shard0") + " " +
                                          dir_->File("shard1") + " --out " + dir_->File("m3"));
  EXPECT_EQ(unfinished.code, 3) << unfinished.out;
  EXPECT_NE(unfinished.out.find("has not finished"), std::string::npos) << unfinished.out;
  for (const char* bad : {"3/2", "0/0", "x"}) {
    const auto r = testing::RunCli(base + dir_->File("bad") + " --shard " + bad);
    EXPECT_EQ(r.code, 3) << bad << ": " << r.out;
    EXPECT_NE(r.out.find("--shard"), std::string::npos) << r.out;
  }
}

}  // namespace
}  // namespace stablegrasp
