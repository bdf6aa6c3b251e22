// The Slurm way of running a dataset command, for real: a single-node cluster on this machine
// (scripts/slurm/local_cluster.sh: munged, slurmctld, slurmd in the foreground), a 2-task array
// of `run` over a generated dataset submitted with scripts/slurm/submit.sh, its merge job, and
// the merged result compared with a single run. Every daemon is stopped by its PID at the end.

#include <gtest/gtest.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <thread>

#include "tests/test_util.h"

namespace stablegrasp {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

/// Without the merge's own keys too.
json MergedStable(const json& j) {
  return testing::StableJson(j, {"merged_from", "missing_shards", "missing_images"});
}

class Cluster {
 public:
  explicit Cluster(std::string dir) : dir_(std::move(dir)) {}
  ~Cluster() { Stop(); }
  testing::CliResult Start() {
    return testing::RunShell("bash " STABLEGRASP_SOURCE_DIR "/scripts/slurm/local_cluster.sh start " + dir_);
  }
  void Stop() {
    if (!stopped_) testing::RunShell("bash " STABLEGRASP_SOURCE_DIR "/scripts/slurm/local_cluster.sh stop " + dir_);
    stopped_ = true;
  }
  std::string env() const { return "SLURM_CONF=" + dir_ + "/slurm.conf "; }

 private:
  std::string dir_;
  bool stopped_{false};
};

bool Running(const std::string& pid_file) {
  std::ifstream f(pid_file);
  int pid = 0;
  return (f >> pid) && pid > 0 && kill(pid, 0) == 0;
}

TEST(Slurm, ATwoTaskArrayMergedEqualsOneRun) {
  if (testing::RunShell("command -v munged && command -v mungekey && command -v slurmctld && command -v "
            "slurmd && command -v sbatch && command -v squeue")
          .code != 0)
    GTEST_SKIP() << "Slurm is not installed (apt-get install slurmctld slurmd slurm-client "
                    "munge; scripts/setup.sh installs them)";
  testing::TempDir d;
  ASSERT_EQ(testing::RunCli("generate --out " + d.File("ds") + " --scenes 4 --seed 21 --objects 2-3")
                .code,
            0);
  const std::string bin = std::getenv("STABLEGRASP_BIN");
  const std::string args = " --time-budget-ms 0 --no-figures";
  const auto single = testing::RunCli("run --dataset " + d.File("ds") + " --out " +
                                      d.File("single") + args);
  ASSERT_EQ(single.code, 0) << single.out;

  Cluster cluster(d.File("cluster"));
  const auto started = cluster.Start();
  ASSERT_EQ(started.code, 0) << started.out;
  // One CPU a task, so that both run at once on two cores.
  const auto submitted = testing::RunShell(cluster.env() + "STABLEGRASP=" + bin +
                               " SBATCH_OPTIONS=--cpus-per-task=1 bash " STABLEGRASP_SOURCE_DIR
                               "/scripts/slurm/submit.sh 2 run " +
                               d.File("ds") + " " + d.File("merged") + args);
  ASSERT_EQ(submitted.code, 0) << submitted.out;
  // Until the queue is empty (the merge job runs after both tasks), 3 minutes at most.
  bool empty = false;
  for (int i = 0; i < 360 && !empty; ++i) {
    const auto q = testing::RunShell(cluster.env() + "squeue -h");
    empty = q.code == 0 && q.out.empty();
    if (!empty) std::this_thread::sleep_for(std::chrono::milliseconds(500));
  }
  ASSERT_TRUE(empty) << testing::RunShell(cluster.env() + "squeue").out;
  for (const char* daemon : {"munged", "slurmctld", "slurmd"})
    EXPECT_TRUE(Running(d.File("cluster/") + daemon + ".pid")) << daemon;
  cluster.Stop();
  for (const char* daemon : {"munged", "slurmctld", "slurmd"})
    EXPECT_FALSE(Running(d.File("cluster/") + daemon + ".pid")) << daemon << " still runs";

  // Both shards ran as array tasks (0/2 and 1/2 from the Slurm variables) and the merge job
  // joined them.
  for (int i = 0; i < 2; ++i) {
    const json s = testing::ReadJson(d.File("merged.shards/part_" + std::to_string(i) + "/summary.json"));
    ASSERT_FALSE(s.is_discarded()) << "shard " << i;
    EXPECT_EQ(s["shard"], std::to_string(i) + "/2");
  }
  const json merged = testing::ReadJson(d.File("merged/summary.json"));
  ASSERT_FALSE(merged.is_discarded()) << testing::RunShell("cat " + d.File("merged.shards/slurm-*.out")).out;
  EXPECT_EQ(merged["shard"], "merged");
  EXPECT_EQ(MergedStable(merged), MergedStable(testing::ReadJson(d.File("single/summary.json"))));
  int scenes = 0;
  for (const auto& e : fs::directory_iterator(d.File("single/scenes"))) {
    ++scenes;
    const std::string name = e.path().filename().string();
    EXPECT_EQ(MergedStable(testing::ReadJson(e.path().string())),
              MergedStable(testing::ReadJson(d.File("merged/scenes/" + name))))
        << name;
    EXPECT_TRUE(fs::exists(d.File("merged/labels/" + e.path().stem().string() + ".png")));
  }
  EXPECT_EQ(scenes, 4);
}

}  // namespace
}  // namespace stablegrasp
