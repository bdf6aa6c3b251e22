// `stablegrasp run` and `stablegrasp demo` as a user runs them: outputs, frames, determinism and
// the bad inputs of the issue (another camera's calibration, empty models, nothing on the belt,
// missing files, no accessible grasp).

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <numbers>
#include <opencv2/imgcodecs.hpp>

#include "datasets/bop.h"
#include "datasets/json_io.h"
#include "simulation/products.h"
#include "geometry/raycaster.h"
#include "simulation/scene.h"
#include "grasp/landing.h"
#include "tests/test_util.h"
#include "geometry/primitives.h"

namespace stablegrasp {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

using testing::ReadJson;

core::Pose Pose(const json& j) { return datasets::PoseFromJson(j); }

/// run's exit code as the README documents it, from the summary it wrote: 0 when every scene and
/// every object got a grasp, 1 otherwise (a crash leaves no summary, and fails the caller).
int DocumentedRunCode(const std::string& out) {
  const json s = testing::ReadJson(out + "/summary.json");
  return s["scenes_failed"].get<int>() == 0 && s["grasped"] == s["objects"] ? 0 : 1;
}

/// d/ds: `scenes` touching scenes (generate --clutter 1) from `seed`; the last one's folder.
std::string GenerateTouching(testing::TempDir& d, int seed, int scenes) {
  const auto g =
      testing::RunCli("generate --out " + d.File("ds") + " --scenes " + std::to_string(scenes) +
                      " --seed " + std::to_string(seed) + " --clutter 1");
  EXPECT_EQ(g.code, 0) << g.out;
  char last[32];
  std::snprintf(last, sizeof last, "ds/test/%06d", scenes - 1);
  return d.File(last);
}

/// run (budget off, no figures, then `flags`) on the scene folder `scene` into `out`, its exit
/// code checked.
testing::CliResult RunScene(const std::string& scene, const std::string& out,
                            const std::string& flags = "") {
  const auto r = testing::RunCli("run --time-budget-ms 0 --no-figures " + flags + " --scene " +
                                 scene + " --out " + out);
  EXPECT_EQ(r.code, DocumentedRunCode(out)) << r.out;
  return r;
}

/// The summary in `out`: `objects` true objects, every one held at the truth.
void ExpectEveryTrueObjectHeld(const std::string& out, int objects, const std::string& log) {
  const json s = testing::ReadJson(out + "/summary.json");
  EXPECT_EQ(s["ground_truth_objects"], objects);
  EXPECT_EQ(s["at_truth"]["holds_at_truth"], objects) << log;
}

/// The most segmentation clusters any object of a scene JSON was registered from (its
/// `joined_clusters`, 1 when absent); with `model`, only that model's found objects; 0 for none.
int MostJoinedClusters(const json& scene, const std::string& model = "") {
  int most = 0;
  for (const json& o : scene["objects"])
    if (model.empty() || (o.value("best_model", "") == model && o.value("found", false)))
      most = std::max(most, o.value("joined_clusters", 1));
  return most;
}

Eigen::Vector3d Vec(const json& j) {
  return {j[0].get<double>(), j[1].get<double>(), j[2].get<double>()};
}

/// run on the last of `scenes` touching scenes from `seed` without the registration's twins
/// (--no-half-turn): a `model` posed turned half round or over from the truth (the case the twin
/// is for); and with them: every `model` within 3 degrees and `held` products held.
void ExpectTheTwinPosesIt(int seed, int scenes, const std::string& model, int held) {
  testing::TempDir d;
  const std::string scene = GenerateTouching(d, seed, scenes);
  const auto on = RunScene(scene, d.File("on"));
  const auto off = RunScene(scene, d.File("off"), "--no-half-turn");
  char name[48];
  std::snprintf(name, sizeof name, "/scenes/%06d_000000.json", scenes - 1);
  auto worst_turn = [&](const std::string& out) {  // -1: none posed
    double worst = -1;
    const json s = testing::ReadJson(d.File(out) + name);
    for (const json& o : s["objects"])
      if (o.value("best_model", "") == model)
        worst = std::max(worst, o.at("pose_error").at("rotation_deg").get<double>());
    return worst;
  };
  EXPECT_GT(worst_turn("off"), 170) << off.out;
  const double turn = worst_turn("on");
  EXPECT_GE(turn, 0) << on.out;
  EXPECT_LT(turn, 3) << on.out;
  EXPECT_EQ(testing::ReadJson(d.File("on/summary.json"))["at_truth"]["holds_at_truth"], held)
      << on.out;
}

class RunCli : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new testing::TempDir;
    ASSERT_EQ(
        testing::RunCli("generate --out " + dir_->File("ds") + " --scenes 2 --seed 3 --objects 3")
            .code,
        0);
  }
  static void TearDownTestSuite() { delete dir_; }
  static testing::TempDir* dir_;
};
testing::TempDir* RunCli::dir_ = nullptr;

TEST_F(RunCli, GraspsEveryProductInCellRobotAndObjectFramesAndIsDeterministic) {
  // A robot base 1 m along x, turned a quarter about z.
  core::Pose X_RC = core::Pose::Identity();
  X_RC.linear() =
      Eigen::AngleAxisd(std::numbers::pi / 2, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  X_RC.translation() = Eigen::Vector3d(1.0, 0, 0);
  const std::string cell =
      dir_->Write("cell.json", json({{"X_RC", datasets::PoseToJson(X_RC)}}).dump());
  const auto r = testing::RunCli("run --time-budget-ms 0 --dataset " + dir_->File("ds") +
                                 " --cell " + cell + " --out " + dir_->File("out"));
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_NE(r.out.find("grasped"), std::string::npos) << r.out;
  int grasped = 0, robust = 0, held = 0;
  for (const char* scene : {"000000", "000001"}) {
    const json j = ReadJson(dir_->File(std::string("out/scenes/") + scene + "_000000.json"));
    ASSERT_TRUE(j["ok"].get<bool>()) << j.dump();
    EXPECT_EQ(j["calibration"]["source"], "tags");
    for (const char* stage : {"calibrate", "segment", "register", "accessibility", "plan", "total"})
      EXPECT_TRUE(j["timings_ms"].contains(stage)) << stage;
    ASSERT_GE(j["objects"].size(), 3u);
    for (const json& o : j["objects"]) {
      if (!o.value("grasped", false)) continue;
      ++grasped;
      // Where its fingertips land on the true scene (the truth is read by evaluation only).
      ASSERT_TRUE(o.contains("at_truth")) << o.dump();
      const json& t = o["at_truth"];
      robust += t.value("robust", false) ? 1 : 0;
      held += t.value("holds_at_truth", false) ? 1 : 0;
      ASSERT_EQ(t["fingers"].size(), 3u);
      if (t.value("holds_at_truth", false)) {
        EXPECT_TRUE(t["accessible_at_truth"].get<bool>());
        EXPECT_GE(t["epsilon_at_truth"].get<double>(), 1e-4);
        EXPECT_GT(t["ssm_at_truth"].get<double>(), 0.0);
        for (const json& f : t["fingers"]) EXPECT_EQ(f["outcome"], "touched");
      }
      for (const char* key : {"X_CO", "ssm", "epsilon", "accessibility", "grasp", "contacts",
                              "timings_ms", "verification", "fitness"})
        EXPECT_TRUE(o.contains(key)) << key;
      const core::Pose X_CO = Pose(o["X_CO"]);
      const json& c = o["contacts"];
      ASSERT_EQ(c["C"].size(), 3u);
      for (size_t k = 0; k < 3; ++k) {
        const Eigen::Vector3d p_C = Vec(c["C"][k]["position"]);
        EXPECT_LT((X_RC * p_C - Vec(c["R"][k]["position"])).norm(), 1e-9);
        EXPECT_LT((X_CO * Vec(c["O"][k]["position"]) - p_C).norm(), 1e-9);
        // The fingertip comes in against the normal, or at most 60 degrees off it from above.
        const Eigen::Vector3d approach = Vec(c["C"][k]["approach"]);
        EXPECT_NEAR(approach.norm(), 1.0, 1e-9);
        EXPECT_LE(approach.dot(Vec(c["C"][k]["normal"])), -0.5 + 1e-9);
        EXPECT_GT(p_C.z(), 0.0);  // above the belt
      }
      const json& a = o["accessibility"];
      int sum = 0;
      for (auto& [cls, n] : a["counts"].items()) sum += n.get<int>();
      EXPECT_EQ(sum, a["nodes"].get<int>());
      EXPECT_GE(a["reachable"].get<int>(), 3);
      EXPECT_GT(o["ssm"].get<double>(), 0.0);
    }
  }
  EXPECT_GE(grasped, 4);
  EXPECT_GE(robust, 4);
  EXPECT_GE(held, robust);
  const json summary = ReadJson(dir_->File("out/summary.json"));
  EXPECT_EQ(summary["at_truth"]["ground_truth_objects"], summary["ground_truth_objects"]);
  EXPECT_EQ(summary["holds_at_truth"], summary["at_truth"]["holds_at_truth"]);
  EXPECT_GE(summary["holds_at_truth"].get<int>(), 4);
  std::ifstream csv(dir_->File("out/poses_bop19.csv"));
  std::string header;
  std::getline(csv, header);
  EXPECT_EQ(header, "scene_id,im_id,obj_id,score,R,t,time");
  EXPECT_TRUE(fs::exists(dir_->File("out/figures/000000_000000_overlay.png")));
  EXPECT_TRUE(fs::exists(dir_->File("out/figures/000000_000000_object0_top.png")));
  // The same seed gives the same grasps, and the same exit code (0, as above).
  ASSERT_EQ(testing::RunCli("run --time-budget-ms 0 --scene " + dir_->File("ds/test/000000") +
                            " --cell " + cell + " --no-figures --out " + dir_->File("again"))
                .code,
            r.code);
  const json a = ReadJson(dir_->File("out/scenes/000000_000000.json"));
  const json b = ReadJson(dir_->File("again/scenes/000000_000000.json"));
  ASSERT_EQ(a["objects"].size(), b["objects"].size());
  for (size_t i = 0; i < a["objects"].size(); ++i)
    EXPECT_EQ(a["objects"][i].value("contacts", json()), b["objects"][i].value("contacts", json()));
}

TEST_F(RunCli, BadScenesAreReportedWhileTheOthersGoOn) {
  testing::TempDir d;
  fs::copy(dir_->File("ds"), d.File("ds"), fs::copy_options::recursive);
  // 000000: depth image missing; 000001: no tag image; 000002: nothing on the belt.
  fs::remove(d.File("ds/test/000000/depth/000000.png"));
  fs::remove_all(d.File("ds/test/000001/gray"));
  {
    const auto models = simulation::PrepareCatalogue("all");
    simulation::SceneParams sp;
    core::Rng rng(5);
    datasets::Scene scene = simulation::ComposeScene(models, sp, rng);
    scene.objects.clear();
    const auto frame = simulation::RenderScene(scene, models, simulation::DepthNoiseParams{}, rng);
    datasets::WriteBopScene(d.File("ds/test/000002"), scene, frame);
  }
  const auto r = testing::RunCli("run --time-budget-ms 0 --dataset " + d.File("ds") + " --out " +
                                 d.File("out"));
  EXPECT_EQ(r.code, 1) << r.out;
  const json s0 = ReadJson(d.File("out/scenes/000000_000000.json"));
  EXPECT_FALSE(s0["ok"].get<bool>());
  EXPECT_FALSE(s0["error"].get<std::string>().empty());
  const json s1 = ReadJson(d.File("out/scenes/000001_000000.json"));
  EXPECT_FALSE(s1["ok"].get<bool>());
  EXPECT_NE(s1["error"].get<std::string>().find("tag image"), std::string::npos) << s1.dump();
  const json s2 = ReadJson(d.File("out/scenes/000002_000000.json"));
  EXPECT_TRUE(s2["ok"].get<bool>()) << s2.dump();
  EXPECT_EQ(s2["objects"].size(), 0u);
  EXPECT_EQ(ReadJson(d.File("out/summary.json"))["scenes_failed"].get<int>(), 2);
}

// The evaluation at the truth must be able to fail: a calibration 15 mm off along the belt and
// across it moves every planned grasp 15 mm from its product (the rigid-motion metric it replaces
// stayed "robust" here), and the fingertips land elsewhere or on nothing.
TEST_F(RunCli, GraspsFromAShiftedCalibrationDoNotHoldAtTheTruth) {
  testing::TempDir d;
  const std::string scene = dir_->File("ds/test/000000");
  const auto good = testing::RunCli("run --time-budget-ms 0 --no-figures --scene " + scene +
                                    " --out " + d.File("good"));
  ASSERT_EQ(good.code, 0) << good.out;
  const json g = ReadJson(d.File("good/scenes/000000_000000.json"));
  core::Pose X_CK = Pose(g["X_CK"]);
  X_CK.translation() += Eigen::Vector3d(0.015, 0.015, 0);
  const json cams = ReadJson(scene + "/scene_camera.json");
  const std::string cal =
      d.Write("shifted.json",
              json({{"X_CK", datasets::PoseToJson(X_CK)}, {"intrinsics", cams["0"]}}).dump());
  const auto bad = testing::RunCli("run --time-budget-ms 0 --no-figures --scene " + scene +
                                   " --calibration " + cal + " --out " + d.File("bad"));
  ASSERT_EQ(bad.code, DocumentedRunCode(d.File("bad"))) << bad.out;
  const json sg = ReadJson(d.File("good/summary.json")), sb = ReadJson(d.File("bad/summary.json"));
  EXPECT_GE(sg["holds_at_truth"].get<int>(), 2) << sg.dump();
  EXPECT_LE(sb["holds_at_truth"].get<int>(), 1) << sb.dump();
  EXPECT_GE(sb["grasped"].get<int>(), 2) << sb.dump();  // planned and accepted, yet not holding
  // `evaluate` on the run folders reads the grasps back and finds the same.
  for (const char* out : {"good", "bad"}) {
    const auto e =
        testing::RunCli("evaluate --dataset " + dir_->File("ds") + " --results " + d.File(out));
    ASSERT_EQ(e.code, 0) << e.out;
    EXPECT_NE(e.out.find("at the truth"), std::string::npos) << e.out;
    const json ev = ReadJson(d.File(std::string(out) + "/evaluation.json"))["grasps"];
    const json summary = ReadJson(d.File(std::string(out) + "/summary.json"));
    EXPECT_EQ(ev["holds_at_truth"], summary["holds_at_truth"]) << out;
    EXPECT_EQ(ev["accessible_at_truth"], summary["accessible_at_truth"]) << out;
    EXPECT_EQ(ev["failures"].size(), 0u);
  }
}

/// The contacts of an object's grasp (cell frame) and their free paths (minus "approach").
void GraspContacts(const json& o, core::SurfaceNodes& contacts, core::Points3& free_path) {
  const json& c = o["contacts"]["C"];
  contacts.positions.resize(3, static_cast<Eigen::Index>(c.size()));
  contacts.normals.resize(3, static_cast<Eigen::Index>(c.size()));
  free_path.resize(3, static_cast<Eigen::Index>(c.size()));
  for (size_t k = 0; k < c.size(); ++k) {
    contacts.positions.col(static_cast<Eigen::Index>(k)) = Vec(c[k]["position"]);
    contacts.normals.col(static_cast<Eigen::Index>(k)) = Vec(c[k]["normal"]);
    free_path.col(static_cast<Eigen::Index>(k)) = -Vec(c[k]["approach"]);
  }
}

/// Fingers of a grasp whose path meets `obstacle` alone (touches it, or starts inside it).
int FingersMeeting(const geometry::Raycaster& obstacle, const json& o) {
  core::SurfaceNodes contacts;
  core::Points3 free_path;
  GraspContacts(o, contacts, free_path);
  grasp::AccessScene scene{&obstacle, {}, -1.0};
  grasp::LandingParams lp;  // in from the approach distance, to the contact and no further
  lp.travel_margin = 1e-4;
  int n = 0;
  for (const auto& f : grasp::LandFingertips(scene, contacts, free_path, lp))
    n += f.outcome == grasp::Landing::kMissed ? 0 : 1;
  return n;
}

// Something no model knows, on a finger's path: a post standing on the belt against the product
// where the first grasp of a clean run sends a fingertip in, put into the scan's depth image only
// (the run's models and the ground truth know nothing of it). No grasp the run then accepts may
// send a finger into it; the clean run's grasp does (the oracle can fail); the final check
// against the depth is what turns the planner's first choices down.
TEST_F(RunCli, NoAcceptedGraspMeetsAnObstacleOnlyTheDepthShows) {
  testing::TempDir d;
  fs::create_directories(d.File("scene"));
  fs::copy(dir_->File("ds/test/000000"), d.File("scene/000000"), fs::copy_options::recursive);
  const std::string scene = d.File("scene/000000"), models = dir_->File("ds/models");
  const auto clean = testing::RunCli("run --time-budget-ms 0 --no-figures --scene " + scene +
                                     " --models " + models + " --out " + d.File("clean"));
  ASSERT_EQ(clean.code, 0) << clean.out;
  const json c = ReadJson(d.File("clean/scenes/000000_000000.json"));
  const json* first = nullptr;
  for (const json& o : c["objects"])
    if (o.value("grasped", false)) {
      first = &o;
      break;
    }
  ASSERT_NE(first, nullptr);
  // The post: 10 mm along the finger's path, 14 mm across, from the belt to 8 mm above the
  // contact, its near face 1 mm out from the contact.
  const Eigen::Vector3d p = Vec((*first)["contacts"]["C"][0]["position"]);
  const Eigen::Vector3d out = -Vec((*first)["contacts"]["C"][0]["approach"]);
  Eigen::Vector3d along(out.x(), out.y(), 0);
  ASSERT_GT(along.norm(), 0.3) << "the first finger comes in from above";
  along.normalize();
  const double height = p.z() + 0.008;
  core::Pose X_CP = core::Pose::Identity();
  X_CP.linear() = Eigen::AngleAxisd(std::atan2(along.y(), along.x()), Eigen::Vector3d::UnitZ())
                      .toRotationMatrix();
  X_CP.translation() = p + 0.006 * along;
  X_CP.translation().z() = height / 2;
  geometry::Raycaster post;
  post.Add(geometry::MakeBox({0.010, 0.014, height}), X_CP);
  post.Commit();
  ASSERT_GE(FingersMeeting(post, *first), 1) << "the oracle must fail the clean grasp";
  // Into the depth image: nearer of the scan and the post.
  const datasets::SceneView view = datasets::ReadBopScene(scene, 0);
  const auto X_CK = datasets::ReadTrueCameraPose(scene);
  ASSERT_TRUE(X_CK.has_value());
  const geometry::RenderedView seen = geometry::RenderView(post, view.camera, *X_CK);
  const std::string png = scene + "/depth/000000.png";
  cv::Mat depth = cv::imread(png, cv::IMREAD_ANYDEPTH);
  ASSERT_EQ(depth.type(), CV_16U);
  int painted = 0;
  for (int y = 0; y < depth.rows; ++y)
    for (int x = 0; x < depth.cols; ++x) {
      const float z = seen.depth.at(x, y);
      if (!(z > 0)) continue;
      const auto units = static_cast<uint16_t>(std::lround(1e3 * z / view.depth_scale));
      uint16_t& v = depth.at<uint16_t>(y, x);
      if (v == 0 || units < v) v = units, ++painted;
    }
  ASSERT_GT(painted, 50);
  ASSERT_TRUE(cv::imwrite(png, depth));
  const auto with = testing::RunCli("run --time-budget-ms 0 --no-figures --scene " + scene +
                                    " --models " + models + " --out " + d.File("with"));
  ASSERT_EQ(with.code, DocumentedRunCode(d.File("with"))) << with.out;
  const json w = ReadJson(d.File("with/scenes/000000_000000.json"));
  ASSERT_TRUE(w["ok"].get<bool>()) << w.dump();
  int accepted = 0, depth_rejections = 0;
  for (const json& o : w["objects"]) {
    if (o.contains("grasp_verification"))
      for (const json& r : o["grasp_verification"]["rejected"])
        depth_rejections += r.get<std::string>().find("no model explains") != std::string::npos;
    if (!o.value("grasped", false)) continue;
    ++accepted;
    EXPECT_EQ(FingersMeeting(post, o), 0) << o["grasp_verification"].dump();
  }
  EXPECT_GE(accepted, 2) << with.out;
  // Touching its product, the post is in that product's cluster, not a model-free box of its
  // own: the scene the planner sees does not have it, the measured depth does.
  EXPECT_GE(depth_rejections, 1);
}

// Pick passes: a product boxed in by its neighbours on the scan as it is is planned again once
// the products grasped before it are taken off the belt, and evaluated at the truth without the
// true objects their grasps hold. The rule can fail: with those grasps not accepted, their true
// objects stay in the true scene and the later grasp meets them.
TEST(RunPickPasses, ProductsBoxedInAreGraspedOnceTheirNeighboursArePicked) {
  testing::TempDir d;
  // Touching products; 2 scenes, each with two products no grasp reaches on the scan as it is
  // within three replans (a found case, like the scene of RunStableGrasps below: seed 103 showed
  // it until the convex segmenter).
  ASSERT_EQ(testing::RunCli("generate --out " + d.File("ds") +
                            " --scenes 2 --seed 106 --objects 6 --clutter 1")
                .code,
            0);
  const std::string run =
      "run --time-budget-ms 0 --no-figures --max-replans 3 --dataset " + d.File("ds");
  const auto multi = testing::RunCli(run + " --out " + d.File("multi"));
  const auto single = testing::RunCli(run + " --pick-passes 1 --out " + d.File("single"));
  ASSERT_EQ(multi.code, DocumentedRunCode(d.File("multi"))) << multi.out;
  ASSERT_EQ(single.code, DocumentedRunCode(d.File("single"))) << single.out;
  const json sm = ReadJson(d.File("multi/summary.json"))["at_truth"];
  const json ss = ReadJson(d.File("single/summary.json"))["at_truth"];
  EXPECT_EQ(sm["holds_at_truth_first_pass"], ss["holds_at_truth"]);
  EXPECT_EQ(ss["holds_at_truth_first_pass"], ss["holds_at_truth"]);
  int later = 0;
  std::vector<std::pair<std::string, int>> later_objects;
  for (const char* image : {"000000_000000", "000001_000000"}) {
    const json m = ReadJson(d.File(std::string("multi/scenes/") + image + ".json"));
    const json s = ReadJson(d.File(std::string("single/scenes/") + image + ".json"));
    ASSERT_EQ(m["objects"].size(), s["objects"].size());
    for (size_t o = 0; o < m["objects"].size(); ++o) {
      const json& mo = m["objects"][o];
      const json& so = s["objects"][o];
      EXPECT_EQ(so["pick_pass"], 0);
      EXPECT_TRUE(mo.contains("grasped") && so.contains("grasped")) << mo.dump();
      if (mo["pick_pass"] == 0) {  // the first pass is the single pass, grasp for grasp
        EXPECT_EQ(mo.value("grasped", false), so.value("grasped", false)) << image << " " << o;
        EXPECT_EQ(mo.value("contacts", json()), so.value("contacts", json())) << image << " " << o;
        continue;
      }
      ++later;
      EXPECT_FALSE(so.value("grasped", false)) << so.dump();
      ASSERT_TRUE(mo.value("grasped", false)) << mo.dump();
      EXPECT_TRUE(mo["at_truth"]["holds_at_truth"].get<bool>()) << mo["at_truth"].dump();
      // Every product it waits for was grasped in a pass before its own.
      ASSERT_GE(mo["picked_before"].size(), 1u);
      for (const json& b : mo["picked_before"]) {
        const json& before = m["objects"][b.get<size_t>()];
        EXPECT_TRUE(before["grasped"].get<bool>());
        EXPECT_LT(before["pick_pass"].get<int>(), mo["pick_pass"].get<int>());
      }
      later_objects.emplace_back(image, static_cast<int>(o));
    }
  }
  // At least the two boxed-in products (a product whose first-pass grasp the verification turns
  // down may be grasped in a later pass too; each is checked above and below).
  EXPECT_GE(later, 2);
  EXPECT_EQ(sm["holds_at_truth"].get<int>(), ss["holds_at_truth"].get<int>() + later);
  // `evaluate` reads the order back and finds the same.
  const auto e =
      testing::RunCli("evaluate --dataset " + d.File("ds") + " --results " + d.File("multi"));
  ASSERT_EQ(e.code, 0) << e.out;
  const json ev = ReadJson(d.File("multi/evaluation.json"))["grasps"];
  EXPECT_EQ(ev["holds_at_truth"], sm["holds_at_truth"]);
  EXPECT_EQ(ev["holds_at_truth_first_pass"], sm["holds_at_truth_first_pass"]);
  // The same grasps with the first pass's grasps turned down: nothing was picked before them.
  fs::copy(d.File("multi"), d.File("unpicked"), fs::copy_options::recursive);
  for (const auto& [image, o] : later_objects) {
    const std::string file = d.File("unpicked/scenes/" + image + ".json");
    json r = ReadJson(file);
    for (const json& b : r["objects"][static_cast<size_t>(o)]["picked_before"])
      r["objects"][b.get<size_t>()]["grasped"] = false;
    std::ofstream(file) << r.dump();
  }
  const auto u =
      testing::RunCli("evaluate --dataset " + d.File("ds") + " --results " + d.File("unpicked"));
  ASSERT_EQ(u.code, 0) << u.out;
  size_t evaluated = 0;
  const json unpicked = ReadJson(d.File("unpicked/evaluation.json"));
  for (const json& rec : unpicked["grasps"]["per_object"])
    for (const auto& [image, o] : later_objects)
      if (rec["image"] == image && rec["object"] == o) {
        ++evaluated;
        EXPECT_FALSE(rec["holds_at_truth"].get<bool>()) << image << " " << o << " " << rec.dump();
      }
  EXPECT_EQ(evaluated, later_objects.size());
}

// Six products pushed together in one cluster (generate --seed 402 --clutter 1, scene 9): after
// the first one, none of the top-view k-means parts of the rest verified (each cut across
// products and held a neighbour's pixels), and five products were left unexplained. The
// segmentation's surfaces, one by one and in adjacent pairs, are the split's fallback: all six
// are found and hold at the truth (one of six without it).
TEST(RunTouchingSplit, ProductsNoKMeansPartExplainsAreSplitByTheirSurfaces) {
  testing::TempDir d;
  const auto r = RunScene(GenerateTouching(d, 402, 10), d.File("out"));
  ExpectEveryTrueObjectHeld(d.File("out"), 6, r.out);
}

// An extrusion-a boxed in by its neighbours (generate --seed 801 --clutter 1, scene 14): on the
// scan as it is, the best force-closed contacts its reachable nodes allow leave the centre of mass
// outside their support polygon (SSM -1.1 mm), a grasp the truth does not hold. It is refused as
// not stable, and once its neighbours are picked the next pass grasps it with the centre of mass
// inside. No accepted grasp has SSM <= 0. (Without the registration's twins, the point pairs
// and the crease check, as the scene was found with: with point pairs the extrusion's rough
// resting pose, score 0.67, is replaced by a free one on which no force closure is found. The scene is a found case: when segmentation or
// registration changes, the boxed-in product may find a stable first-pass grasp, and another
// scene of the touching dev pools that shows the refusal takes its place.)
TEST(RunStableGrasps, AGraspWithTheCentreOfMassOutsideItsSupportIsRefused) {
  testing::TempDir d;
  const std::string run =
      "run --time-budget-ms 0 --no-figures --no-half-turn --no-point-pairs --no-crease-check "
      "--scene " +
      GenerateTouching(d, 801, 15) + " --out ";
  const auto one = testing::RunCli(run + d.File("one") + " --pick-passes 1");
  const auto all = testing::RunCli(run + d.File("all"));
  ASSERT_EQ(one.code, DocumentedRunCode(d.File("one"))) << one.out;
  ASSERT_EQ(all.code, DocumentedRunCode(d.File("all"))) << all.out;
  int unstable = 0;
  for (const std::string out : {"one", "all"}) {
    const json scene = ReadJson(d.File(out + "/scenes/000014_000000.json"));
    for (const json& o : scene["objects"]) {
      if (o.value("grasped", false)) {
        EXPECT_GT(o["ssm"].get<double>(), 0) << o["best_model"];
      }
      unstable += o.value("grasp_reason", "").rfind("no stable grasp", 0) == 0 ? 1 : 0;
    }
  }
  EXPECT_EQ(unstable, 1) << one.out;  // the extrusion, on the first pass only
  EXPECT_EQ(ReadJson(d.File("one/summary.json"))["at_truth"]["holds_at_truth"], 4) << one.out;
  ExpectEveryTrueObjectHeld(d.File("all"), 5, all.out);
}

// A fingertip whose approach passes within the neighbour clearance of another part of its own
// object (an extrusion's spike next to the contact) reaches its contact on the planned scene, but
// a small pose error turns that into a collision: at the truth it meets the spike 2-8 mm early
// on a face turned 50-100 degrees, and the grasp does not close. The extrusion's first grasp
// does that and is turned down, and the replanned one holds: seed 75 (separated), scene 1 (seed
// 303, touching, scene 14, was the case until the crease check left the nodes between its
// spikes out and the first grasp no longer passed one).
TEST(RunSelfClearance, AFingerGrazingItsOwnObjectOnTheWayIsReplanned) {
  testing::TempDir d;
  ASSERT_EQ(testing::RunCli("generate --out " + d.File("ds") + " --scenes 2 --seed 75").code, 0);
  const auto r = RunScene(d.File("ds/test/000001"), d.File("out"));
  int grazing = 0;
  const json scene = ReadJson(d.File("out/scenes/000001_000000.json"));
  for (const json& o : scene["objects"]) {
    const json rejected =
        o.value("grasp_verification", json::object()).value("rejected", json::array());
    for (const json& reason : rejected)
      grazing += reason.get<std::string>().find("to its own object before its contact") !=
                 std::string::npos;
  }
  EXPECT_GE(grazing, 1) << r.out;
  ExpectEveryTrueObjectHeld(d.File("out"), 5, r.out);
}

// extrusion-a's outline (six long spikes and six short ones) nearly repeats itself turned half
// round: the search placed it 180 degrees from the truth in six of the tuned touching sets, and
// the grasp planned on that pose did not close on the true part. The winner's half-turn twin,
// refined, explains the depth better (0.84 against 0.80 here) and wins. Seed 32 (touching),
// scene 6: 180 degrees off with --no-half-turn, a degree or less without; all six held.
TEST(RunHalfTurn, ANearlySymmetricPartTurnedHalfRoundIsPosedTheRightWayRound) {
  ExpectTheTwinPosesIt(32, 7, "extrusion-a", 6);
}

// A k-means part of a touching cluster holds a few pixels of a neighbour besides its product:
// on seed 57 (touching), scene 1 (a bracket-l, a closure-round-22, an extrusion-b and a blob-b in
// one cluster) the blob-b's part of 124 points was posed well (likelihood 0.75) but missed 0.14
// of its pixels (max_missed 0.12), no part verified, and none of the four was reported. Tried
// again on the pixels its render covers, it verifies, and the others follow; all four are posed
// and held.
TEST(RunPieces, APartHoldingANeighboursFringeIsPosedWithoutIt) {
  testing::TempDir d;
  const auto r = RunScene(GenerateTouching(d, 57, 2), d.File("out"));
  const json scene = ReadJson(d.File("out/scenes/000001_000000.json"));
  int posed = 0;
  for (const json& o : scene["objects"])
    if (o.contains("pose_error") && o["pose_error"].is_object()) {
      ++posed;
      EXPECT_LT(o["pose_error"].at("mssd_mm").get<double>(), 3) << o.value("best_model", "");
    }
  EXPECT_EQ(posed, 4) << r.out;
  ExpectEveryTrueObjectHeld(d.File("out"), 4, r.out);
}

// A bracket-l lying on its side shows the top of its upright arm apart from its lower arm (the
// wall between them faces away from the camera): on seed 693 (touching; its misses read), scene
// 3, segmentation made them two clusters, one of them joined to a touching closure-ribbed-52,
// and the bracket was posed as a bracket-t on a piece (likelihood 0.24) beside a cluster no model
// explained. Registered together, the two clusters are one bracket-l; all four products are held.
// Without the merge (--merge-gap 0) no bracket-l is posed.
TEST(RunMerge, AProductSeenAsTwoClustersIsRegisteredWhole) {
  testing::TempDir d;
  const std::string scene = GenerateTouching(d, 693, 4);
  const auto on = RunScene(scene, d.File("on"));
  // (Without point pairs either: they would fit the fragment a free pose, a wrong one.)
  const auto off = RunScene(scene, d.File("off"), "--merge-gap 0 --no-point-pairs");
  auto scene_of = [&](const std::string& out) {
    return ReadJson(d.File(out + "/scenes/000003_000000.json"));
  };
  auto posed = [&](const std::string& out) {  // bracket-l posed within 3 deg
    int n = 0;
    const json s = scene_of(out);
    for (const json& o : s["objects"])
      n += o.value("best_model", "") == "bracket-l" && o.value("found", false) &&
           o.contains("pose_error") && o["pose_error"].at("rotation_deg").get<double>() < 3;
    return n;
  };
  EXPECT_EQ(posed("off"), 0) << off.out;
  EXPECT_EQ(MostJoinedClusters(scene_of("off"), "bracket-l"), 0);
  EXPECT_EQ(posed("on"), 1) << on.out;
  EXPECT_GE(MostJoinedClusters(scene_of("on"), "bracket-l"), 2);
  ExpectEveryTrueObjectHeld(d.File("on"), 4, on.out);
}

// The merge when the cluster with unexplained points comes after its partner (the clusters are
// renumbered): on seed 714 (touching, fresh until this case was read), scene 3, 85 points at a
// standing bracket-t were a cluster of their own that no model explained, beside the cluster of
// three products the bracket-t is posed in. Joined, every product keeps its own points: all five
// are held, as without the merge (a first version put
// the union's results on the wrong cluster, and none was grasped).
TEST(RunMerge, AClusterJoinedToOneBeforeItKeepsEveryProductWithItsPoints) {
  testing::TempDir d;
  const auto r = RunScene(GenerateTouching(d, 714, 4), d.File("out"));
  EXPECT_GE(MostJoinedClusters(ReadJson(d.File("out/scenes/000003_000000.json"))), 2) << r.out;
  ExpectEveryTrueObjectHeld(d.File("out"), 5, r.out);
}

// A node in a concave crease is left out of planning, not planned with a narrow cone: on seed 302
// (touching, a tuned set), scene 5, extrusion-a's third fingertip was planned on a spike's side
// 2.1 mm from the inner corner between two spikes, its sphere 0.14 mm from the next face, with
// the crease's floor cone (mu 0.05); at the truth (0.1 deg, 0.2 mm off) it landed on that face,
// its normal turned 52 deg, and the grasp did not close. Now no contact lies in a crease, every
// fingertip meets the face it was planned on, and both products are held.
TEST(RunCrease, NoFingertipIsPlannedInAConcaveCrease) {
  testing::TempDir d;
  const auto r = RunScene(GenerateTouching(d, 302, 6), d.File("out"));
  const json s = ReadJson(d.File("out/scenes/000005_000000.json"));
  int extrusions = 0;
  for (const json& o : s["objects"]) {
    if (o.value("best_model", "") != "extrusion-a" || !o.value("grasped", false)) continue;
    ++extrusions;
    EXPECT_GT(o.at("accessibility").value("reachable_in_crease", 0), 0);
    const json kept = o.at("grasp").value("contact_mu", json::array());
    EXPECT_EQ(kept.size(), 3);
    for (const json& mu : kept) EXPECT_GT(mu.get<double>(), 0.05) << o["grasp"].dump();
    for (const json& f : o["at_truth"]["fingers"])
      EXPECT_LT(f.at("normal_change_deg").get<double>(), 10) << o["at_truth"].dump();
  }
  EXPECT_EQ(extrusions, 1) << r.out;
  ExpectEveryTrueObjectHeld(d.File("out"), 2, r.out);
}

// An extrusion lying on its other face shows its outline mirrored, and extrusion-a's mirrored
// outline nearly repeats the true one: on seed 310 (touching), scene 15, registration placed the
// lone extrusion-a on the wrong face (a half turn about a horizontal axis from the truth; the
// truth explains the depth better, 0.81 against 0.76) and its grasp did not close on the true
// part. The winner's turned-over twin wins now; all five products are held.
TEST(RunHalfTurn, APartLyingOnItsOtherFaceIsTurnedOver) {
  ExpectTheTwinPosesIt(310, 16, "extrusion-a", 5);
}

// The verification under pose errors: with motions of zero size every landing is the nominal
// one, so every grasp closes in all of them and the grasps are those of the check switched off;
// with 25-degree turns a landing must come off its contact somewhere and that grasp is refused.
TEST(RunPosePerturbations, MotionsOfZeroSizeChangeNothingAndLargeOnesRefuseGrasps) {
  testing::TempDir d;
  ASSERT_EQ(
      testing::RunCli("generate --out " + d.File("ds") + " --scenes 1 --seed 104 --objects 4").code,
      0);
  const std::string run =
      "run --time-budget-ms 0 --no-figures --pick-passes 1 --dataset " + d.File("ds") + " --out ";
  const auto off = testing::RunCli(run + d.File("off") + " --pose-perturbations 0");
  const auto zero = testing::RunCli(
      run + d.File("zero") + " --pose-perturbations 8 --perturbation-deg 0 --perturbation-mm 0");
  const auto large = testing::RunCli(
      run + d.File("large") + " --pose-perturbations 8 --perturbation-deg 25 --perturbation-mm 3");
  ASSERT_EQ(off.code, DocumentedRunCode(d.File("off"))) << off.out;
  ASSERT_EQ(zero.code, DocumentedRunCode(d.File("zero"))) << zero.out;
  ASSERT_EQ(large.code, DocumentedRunCode(d.File("large"))) << large.out;
  const json o = ReadJson(d.File("off/scenes/000000_000000.json"));
  const json z = ReadJson(d.File("zero/scenes/000000_000000.json"));
  const json l = ReadJson(d.File("large/scenes/000000_000000.json"));
  ASSERT_EQ(o["objects"].size(), z["objects"].size());
  int grasped = 0, refused = 0;
  for (size_t i = 0; i < o["objects"].size(); ++i) {
    const json& oi = o["objects"][i];
    const json& zi = z["objects"][i];
    EXPECT_EQ(oi.value("contacts", json()), zi.value("contacts", json())) << i;
    if (!zi.value("grasped", false) || zi.value("model_free", false)) continue;
    ++grasped;
    EXPECT_EQ(zi["grasp_verification"]["perturbations_closed"], 8) << zi["grasp_verification"];
    EXPECT_EQ(oi["grasp_verification"]["perturbations_closed"], 0);
    for (const json& r : l["objects"][i]["grasp_verification"]["rejected"])
      refused +=
          r.get<std::string>().find("turned 25.0 deg and shifted 3.00 mm") != std::string::npos;
  }
  ASSERT_GE(grasped, 2);
  EXPECT_GE(refused, 1);
}

// The registration's alternative poses: a turned-over extrusion or an upside-down blob explains
// the depth about as well as the estimate. With --pose-alternatives each accepted grasp was
// landed on the product in every one of them and closed there, or is the kept first grasp that
// passed all else (alternatives_failed); at least one grasp is turned down by an alternative (the
// check can fail). Without the flag nothing is landed there.
TEST(RunPoseAlternatives, GraspsAreLandedOnTheAlternativesAndCanBeTurnedDown) {
  testing::TempDir d;
  ASSERT_EQ(testing::RunCli("generate --out " + d.File("ds") +
                            " --scenes 3 --seed 6 --objects 4 --products random")
                .code,
            0);
  const std::string run =
      "run --time-budget-ms 0 --no-figures --dataset " + d.File("ds") + " --out ";
  const auto with = testing::RunCli(run + d.File("with") + " --pose-alternatives");
  const auto without = testing::RunCli(run + d.File("without"));
  ASSERT_EQ(with.code, DocumentedRunCode(d.File("with"))) << with.out;
  ASSERT_EQ(without.code, DocumentedRunCode(d.File("without"))) << without.out;
  int with_alternatives = 0, checked = 0, turned_down = 0;
  for (const char* image : {"000000_000000", "000001_000000", "000002_000000"}) {
    const json w = ReadJson(d.File(std::string("with/scenes/") + image + ".json"));
    const json n = ReadJson(d.File(std::string("without/scenes/") + image + ".json"));
    for (const json& o : n["objects"])
      if (o.contains("grasp_verification") &&
          o["grasp_verification"].contains("pose_alternatives")) {
        EXPECT_EQ(o["grasp_verification"]["pose_alternatives"], 0);
      }
    for (const json& o : w["objects"]) {
      const size_t alternatives = o.value("alternative_X_CO", json::array()).size();
      with_alternatives += alternatives > 0;
      if (!o.value("grasped", false) || alternatives == 0) continue;
      const json& v = o["grasp_verification"];
      ++checked;
      EXPECT_EQ(v["pose_alternatives"].get<size_t>(), std::min<size_t>(alternatives, 2));
      if (!v.contains("alternatives_failed")) {
        EXPECT_EQ(v["alternatives_closed"], v["pose_alternatives"]) << v.dump();
      }
      for (const json& r : v["rejected"])
        turned_down += r.get<std::string>().find("alternative pose") != std::string::npos;
    }
  }
  EXPECT_GE(with_alternatives, 3);
  EXPECT_GE(checked, 2);
  EXPECT_GE(turned_down, 1);
}

// A cell file with a truth in it (a camera pose, objects) is configuration only: the robot base
// is read from it, the camera's pose still comes from the tags and the objects are ignored.
TEST_F(RunCli, ACellFileWithATruthPoseIsReadAsConfigurationOnly) {
  testing::TempDir d;
  const std::string scene = dir_->File("ds/test/000000");
  const auto plain = testing::RunCli("run --time-budget-ms 0 --no-figures --scene " + scene +
                                     " --out " + d.File("plain"));
  ASSERT_EQ(plain.code, 0) << plain.out;
  core::Pose far = core::Pose::Identity();
  far.translation() = Eigen::Vector3d(0.5, -0.3, 2.0);
  core::Pose X_RC = core::Pose::Identity();
  X_RC.translation() = Eigen::Vector3d(0.7, 0, 0);
  const std::string cell = d.Write(
      "cell.json", json({{"X_RC", datasets::PoseToJson(X_RC)},
                         {"X_CK", datasets::PoseToJson(far)},
                         {"objects", {{{"obj_id", 1}, {"X_CO", datasets::PoseToJson(far)}}}}})
                       .dump());
  const auto r = testing::RunCli("run --time-budget-ms 0 --no-figures --scene " + scene +
                                 " --cell " + cell + " --out " + d.File("cell"));
  ASSERT_EQ(r.code, 0) << r.out;
  const json a = ReadJson(d.File("plain/scenes/000000_000000.json"));
  const json b = ReadJson(d.File("cell/scenes/000000_000000.json"));
  EXPECT_EQ(b["calibration"]["source"], "tags");
  EXPECT_LT((Pose(a["X_CK"]).matrix() - Pose(b["X_CK"]).matrix()).norm(), 1e-12);
  EXPECT_LT((Pose(b["X_RC"]).matrix() - X_RC.matrix()).norm(), 1e-12);
  ASSERT_EQ(a["objects"].size(), b["objects"].size());
  for (size_t o = 0; o < a["objects"].size(); ++o)
    EXPECT_EQ(a["objects"][o]["X_CO"], b["objects"][o]["X_CO"]) << o;
}

// A generated scene carries no world pose unless asked; asked (generate --world-pose), the cell
// frame taken from it is named an oracle in the scene's calibration report.
TEST_F(RunCli, TheWorldPoseOfAGeneratedSceneIsAnOracleOnlyWhenAskedFor) {
  testing::TempDir d;
  ASSERT_EQ(testing::RunCli("generate --out " + d.File("plain") + " --scenes 1 --seed 3").code, 0);
  EXPECT_EQ(ReadJson(d.File("plain/test/000000/scene_camera.json"))["0"].count("cam_R_w2c"), 0u);
  const auto refused = testing::RunCli("run --time-budget-ms 0 --no-figures --cell-frame world "
                                       "--dataset " + d.File("plain") + " --out " + d.File("a"));
  EXPECT_NE(refused.code, 0);
  ASSERT_EQ(
      testing::RunCli("generate --out " + d.File("world") + " --scenes 1 --seed 3 --world-pose")
          .code,
      0);
  const auto r = testing::RunCli("run --time-budget-ms 0 --no-figures --cell-frame world "
                                 "--dataset " + d.File("world") + " --out " + d.File("b"));
  ASSERT_LE(r.code, 1) << r.out;
  const json j = ReadJson(d.File("b/scenes/000000_000000.json"));
  EXPECT_EQ(j["calibration"]["source"], "world");
  EXPECT_TRUE(j["calibration"].contains("oracle")) << j["calibration"].dump();
}

// Inference never sees the truth: a copy of the dataset whose ground truth files are moved (every
// object 40 mm along x in scene_gt.json, the true camera and objects of scene_cell.json 50 mm
// off) gives the same poses and grasps; only the evaluation at the truth may change.
TEST_F(RunCli, MovingTheGroundTruthChangesNoGrasp) {
  testing::TempDir d;
  fs::copy(dir_->File("ds"), d.File("ds"), fs::copy_options::recursive);
  const std::string scene = d.File("ds/test/000000");
  json gt = ReadJson(scene + "/scene_gt.json");
  for (auto& [im, objects] : gt.items())
    for (auto& o : objects) o["cam_t_m2c"][0] = o["cam_t_m2c"][0].get<double>() + 40.0;
  std::ofstream(scene + "/scene_gt.json") << gt.dump();
  json cell = ReadJson(scene + "/scene_cell.json");
  cell["X_CK"][0][3] = cell["X_CK"][0][3].get<double>() + 0.05;
  for (auto& o : cell["objects"]) o["X_CO"][1][3] = o["X_CO"][1][3].get<double>() + 0.05;
  std::ofstream(scene + "/scene_cell.json") << cell.dump();
  const auto moved = testing::RunCli("run --time-budget-ms 0 --no-figures --scene " + scene +
                                     " --out " + d.File("moved"));
  const auto plain = testing::RunCli("run --time-budget-ms 0 --no-figures --scene " +
                                     dir_->File("ds/test/000000") + " --out " + d.File("plain"));
  ASSERT_EQ(plain.code, 0) << plain.out;
  ASSERT_EQ(moved.code, plain.code) << moved.out;
  const json a = ReadJson(d.File("plain/scenes/000000_000000.json"));
  const json b = ReadJson(d.File("moved/scenes/000000_000000.json"));
  EXPECT_EQ(a["X_CK"], b["X_CK"]);
  ASSERT_EQ(a["objects"].size(), b["objects"].size());
  for (size_t o = 0; o < a["objects"].size(); ++o)
    for (const char* key : {"X_CO", "best_model", "score", "grasped", "contacts", "ssm"})
      EXPECT_EQ(a["objects"][o].value(key, json()), b["objects"][o].value(key, json()))
          << "object " << o << ", " << key;
  // The evaluation did see the move: the moved truth is far from the estimates.
  bool evaluation_changed = false;
  for (size_t o = 0; o < a["objects"].size(); ++o)
    evaluation_changed |= a["objects"][o].value("pose_error", json()) !=
                          b["objects"][o].value("pose_error", json());
  EXPECT_TRUE(evaluation_changed);
}

// A malformed scene_gt.json costs that image's evaluation, never its grasps, and never the other
// images' evaluation: in `run` and in `evaluate` alike.
TEST_F(RunCli, AMalformedGroundTruthCostsOnlyThatImagesEvaluation) {
  testing::TempDir d;
  fs::copy(dir_->File("ds"), d.File("ds"), fs::copy_options::recursive);
  d.Write("ds/test/000001/scene_gt.json", "{\"0\": [{\"obj_id\": 1, \"cam_R_m2c\": [1, 2]");
  const auto r = testing::RunCli("run --time-budget-ms 0 --no-figures --dataset " + d.File("ds") +
                                 " --out " + d.File("out"));
  ASSERT_EQ(r.code, DocumentedRunCode(d.File("out"))) << r.out;
  const json bad = ReadJson(d.File("out/scenes/000001_000000.json"));
  ASSERT_TRUE(bad["ok"].get<bool>()) << bad.dump();
  EXPECT_NE(bad["ground_truth_error"].get<std::string>().find("scene_gt.json"), std::string::npos)
      << bad["ground_truth_error"];
  int grasped = 0;
  for (const json& o : bad["objects"]) {
    grasped += o.value("grasped", false) ? 1 : 0;
    EXPECT_FALSE(o.contains("at_truth"));
  }
  EXPECT_GE(grasped, 2);
  const json good = ReadJson(d.File("out/scenes/000000_000000.json"));
  EXPECT_TRUE(good["objects"][0].contains("at_truth"));
  const auto e =
      testing::RunCli("evaluate --dataset " + d.File("ds") + " --results " + d.File("out"));
  ASSERT_EQ(e.code, 0) << e.out;
  const json ev = ReadJson(d.File("out/evaluation.json"));
  ASSERT_EQ(ev["failures"].size(), 1u) << ev["failures"].dump();
  EXPECT_EQ(ev["failures"][0]["image"], "000001_000000");
  ASSERT_EQ(ev["grasps"]["failures"].size(), 1u);
  EXPECT_EQ(ev["grasps"]["images"], 1);
  EXPECT_GE(ev["objects"].get<int>(), 3);  // scene 000000's
}

// A public dataset's world that is not level with the table (cam_R_w2c turned a quarter about
// the camera's x), no cell file: run, like localize, falls back to the measured plane's frame,
// says so, and grasps.
TEST_F(RunCli, AWorldThatIsNotLevelFallsBackToTheMeasuredPlane) {
  testing::TempDir d;
  fs::create_directories(d.File("ds/test"));
  fs::copy(dir_->File("ds/test/000000"), d.File("ds/test/000000"), fs::copy_options::recursive);
  fs::copy(dir_->File("ds/models"), d.File("ds/models"), fs::copy_options::recursive);
  fs::remove(d.File("ds/test/000000/scene_cell.json"));
  json cams = ReadJson(d.File("ds/test/000000/scene_camera.json"));
  cams["0"]["cam_R_w2c"] = {1, 0, 0, 0, 0, -1, 0, 1, 0};
  cams["0"]["cam_t_w2c"] = {0, 0, 0};
  d.Write("ds/test/000000/scene_camera.json", cams.dump());
  const auto r = testing::RunCli("run --time-budget-ms 0 --no-figures --dataset " + d.File("ds") +
                                 " --out " + d.File("out"));
  ASSERT_EQ(r.code, DocumentedRunCode(d.File("out"))) << r.out;
  const json j = ReadJson(d.File("out/scenes/000000_000000.json"));
  ASSERT_TRUE(j["ok"].get<bool>()) << j.dump();
  EXPECT_EQ(j["calibration"]["source"], "plane") << j["calibration"].dump();
  EXPECT_NE(j["calibration"].value("note", "").find("cam_R_w2c"), std::string::npos);
  int grasped = 0;
  for (const json& o : j["objects"]) grasped += o.value("grasped", false) ? 1 : 0;
  EXPECT_GE(grasped, 2);
}

TEST_F(RunCli, CalibrationOfAnotherCameraIsRefused) {
  testing::TempDir d;
  std::string error;
  const std::string other = testing::OtherCameraCalibration(d, &error);
  ASSERT_FALSE(other.empty()) << error;
  const auto r = testing::RunCli("run --time-budget-ms 0 --dataset " + dir_->File("ds") +
                                 " --calibration " + other + " --out " + d.File("out"));
  EXPECT_EQ(r.code, 1) << r.out;
  const json s0 = ReadJson(d.File("out/scenes/000000_000000.json"));
  EXPECT_NE(s0["error"].get<std::string>().find("another camera"), std::string::npos) << s0.dump();
}

TEST_F(RunCli, EmptyModelsFolderAndUnreachableNodesAreClearErrors) {
  testing::TempDir d;
  fs::create_directories(d.File("empty"));
  const auto r = testing::RunCli("run --time-budget-ms 0 --dataset " + dir_->File("ds") +
                                 " --models " + d.File("empty") + " --out " + d.File("o"));
  EXPECT_EQ(r.code, 3) << r.out;
  EXPECT_NE(r.out.find("no models"), std::string::npos) << r.out;
  // A fingertip wider than any product: nothing is reachable, every object says why.
  const auto big =
      testing::RunCli("run --time-budget-ms 0 --scene " + dir_->File("ds/test/000000") +
                      " --fingertip-radius 0.05 --no-figures --out " + d.File("big"));
  EXPECT_EQ(big.code, 1) << big.out;
  const json s = ReadJson(d.File("big/scenes/000000_000000.json"));
  ASSERT_TRUE(s["ok"].get<bool>()) << s.dump();
  for (const json& o : s["objects"]) {
    EXPECT_FALSE(o.value("grasped", false));
    EXPECT_FALSE(o["grasp_reason"].get<std::string>().empty());
  }
}

TEST(DemoCli, RunsTheBuiltInDatasetAndPrintsTheTable) {
  testing::TempDir d;
  // No time budget: under load (CI's two cores, other tests beside) a cut registration would
  // leave a product without a pose and fail the demo for a reason that is not the demo's.
  const auto r = testing::RunCli("demo --scenes 1 --time-budget-ms 0 --out " + d.File("demo"));
  EXPECT_EQ(r.code, 0) << r.out;
  for (const char* column : {"model", "rot[deg]", "SSM[mm]", "epsilon", "accessible", "time[ms]"})
    EXPECT_NE(r.out.find(column), std::string::npos) << column;
  EXPECT_TRUE(fs::exists(d.File("demo/results/summary.json")));
  // Again into the same folder: the demo replaces its own outputs.
  EXPECT_EQ(testing::RunCli("demo --scenes 1 --time-budget-ms 0 --out " + d.File("demo")).code, 0);
  // But never a folder it did not write.
  fs::create_directories(d.File("mine"));
  d.Write("mine/file.txt", "x");
  EXPECT_EQ(testing::RunCli("demo --scenes 1 --out " + d.File("mine")).code, 3);
}

}  // namespace
}  // namespace stablegrasp
