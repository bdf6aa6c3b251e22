#include "datasets/bop.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>

#include "core/error.h"
#include "datasets/json_io.h"
#include "tests/test_util.h"
#include "geometry/primitives.h"
#include "simulation/scene.h"

namespace stablegrasp::datasets {
// Tests of the readers beside the geometry and the simulator that make their inputs.
using namespace stablegrasp::geometry;    // NOLINT
using namespace stablegrasp::simulation;  // NOLINT

namespace {

/// Distance from p to triangle (a, b, c) (Ericson, Real-Time Collision Detection 5.1.5).
double PointTriangle(const Eigen::Vector3d& p, const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                     const Eigen::Vector3d& c) {
  const Eigen::Vector3d ab = b - a, ac = c - a, ap = p - a;
  const double d1 = ab.dot(ap), d2 = ac.dot(ap);
  if (d1 <= 0 && d2 <= 0) return (p - a).norm();
  const Eigen::Vector3d bp = p - b;
  const double d3 = ab.dot(bp), d4 = ac.dot(bp);
  if (d3 >= 0 && d4 <= d3) return (p - b).norm();
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0 && d1 >= 0 && d3 <= 0) return (p - (a + d1 / (d1 - d3) * ab)).norm();
  const Eigen::Vector3d cp = p - c;
  const double d5 = ab.dot(cp), d6 = ac.dot(cp);
  if (d6 >= 0 && d5 <= d6) return (p - c).norm();
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0 && d2 >= 0 && d6 <= 0) return (p - (a + d2 / (d2 - d6) * ac)).norm();
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0)
    return (p - (b + (d4 - d3) / ((d4 - d3) + (d5 - d6)) * (c - b))).norm();
  const double denom = 1 / (va + vb + vc);
  return (p - (a + ab * vb * denom + ac * vc * denom)).norm();
}

TEST(Bop, BackProjectedDepthLiesOnTheModelAtTheGroundTruthPose) {
  const std::vector<PreparedModel> models = PrepareCatalogue("all");
  testing::TempDir dir;
  WriteBopModels(dir.File("ds"), models);
  SceneParams p;
  p.min_objects = p.max_objects = 4;
  core::Rng rng(17);
  const Scene scene = ComposeScene(models, p, rng);
  DepthNoiseParams none;
  none.enabled = false;
  const SceneFrame frame = RenderScene(scene, models, none, rng);
  WriteBopScene(dir.File("ds/test/000000"), scene, frame);

  const SceneView view = ReadBopScene(dir.File("ds/test/000000"));
  const std::vector<GroundTruth> truth = ReadBopGroundTruth(dir.File("ds/test/000000"));
  ASSERT_EQ(truth.size(), scene.objects.size());
  ASSERT_TRUE(view.cell.has_value());
  const std::optional<core::Pose> X_CK = ReadTrueCameraPose(dir.File("ds/test/000000"));
  ASSERT_TRUE(X_CK.has_value());
  EXPECT_TRUE(X_CK->isApprox(scene.X_CK, 1e-9));
  // No truth through the back door: the true camera pose is no world pose by default. Asked for
  // (generate --world-pose), BOP's world-to-camera pose is ours cell-to-camera, marked as the
  // truth.
  EXPECT_FALSE(view.X_WK.has_value());
  EXPECT_FALSE(view.world_is_truth);
  WriteBopScene(dir.File("world/test/000000"), scene, frame, 0.1, true);
  const SceneView world = ReadBopScene(dir.File("world/test/000000"));
  ASSERT_TRUE(world.X_WK.has_value());
  EXPECT_TRUE(world.X_WK->isApprox(scene.X_CK, 1e-6));
  EXPECT_TRUE(world.world_is_truth);
  EXPECT_EQ(view.cell->board.tags.size(), scene.board.tags.size());
  EXPECT_EQ(ListBopModels(dir.File("ds")).size(), models.size());
  std::vector<double> residuals;
  for (size_t i = 0; i < truth.size(); ++i) {
    const GroundTruth& gt = truth[i];
    const core::TriangleMesh& mesh = models[static_cast<size_t>(gt.obj_id - 1)].model.mesh;
    EXPECT_TRUE(gt.X_CO->isApprox(scene.objects[i].X_CO, 1e-9));
    EXPECT_TRUE((*X_CK * gt.X_KO).isApprox(*gt.X_CO, 1e-6));
    const core::Pose X_OK_ = gt.X_KO.inverse();  // X_OK is a macro of <unistd.h>
    int used = 0;
    for (int y = 0; y < view.depth.height && used < 60; y += 2)
      for (int x = 0; x < view.depth.width && used < 60; x += 2) {
        if (frame.labels.at(x, y) != static_cast<int>(i) || view.depth.at(x, y) <= 0) continue;
        const Eigen::Vector3d p_O = X_OK_ * (view.depth.at(x, y) * view.camera.Ray({x, y}));
        double best = 1e9;
        for (Eigen::Index f = 0; f < mesh.faces.cols(); ++f)
          best = std::min(best, PointTriangle(p_O, mesh.vertices.col(mesh.faces(0, f)),
                                              mesh.vertices.col(mesh.faces(1, f)),
                                              mesh.vertices.col(mesh.faces(2, f))));
        residuals.push_back(best);
        ++used;
      }
  }
  ASSERT_GT(residuals.size(), 50u);
  std::nth_element(residuals.begin(), residuals.begin() + residuals.size() / 2, residuals.end());
  EXPECT_LT(residuals[residuals.size() / 2], 0.5e-3);
}

/// A public-BOP-like scene folder `dir` (no scene_cell.json, rgb/ as jpg, no size in
/// scene_camera.json) with images `ims` of 640x480 at 0.8 m; the depth of `missing` is left out.
void WritePublicScene(const testing::TempDir& dir, const std::string& scene,
                      const std::vector<int>& ims, int missing = -1) {
  std::string cams = "{", gts = "{";
  for (size_t i = 0; i < ims.size(); ++i) {
    const std::string key = "\"" + std::to_string(ims[i]) + "\"";
    cams += (i ? "," : "") + key + R"(: {"cam_K": [572.4, 0, 325.3, 0, 573.6, 242.0, 0, 0, 1], "depth_scale": )" +
            (i == 0 ? "1.0" : "0.1") + "}";
    gts += (i ? "," : "") + key +
           R"(: [{"cam_R_m2c": [1,0,0,0,1,0,0,0,1], "cam_t_m2c": [10, -20, 800], "obj_id": 5}])";
  }
  dir.Write(scene + "/scene_camera.json", cams + "}");
  dir.Write(scene + "/scene_gt.json", gts + "}");
  std::filesystem::create_directories(dir.File(scene + "/depth"));
  std::filesystem::create_directories(dir.File(scene + "/rgb"));
  Scene s;
  s.camera = core::CameraIntrinsics::Preset("640x480");
  for (size_t i = 0; i < ims.size(); ++i) {
    SceneFrame frame;
    frame.depth = core::DepthImage(640, 480, 0.8f);
    frame.gray = core::GrayImage(640, 480, 90);
    frame.labels = core::LabelImage(640, 480, -1);
    WriteBopScene(dir.File("ours"), s, frame, i == 0 ? 1.0 : 0.1);  // borrow our PNG writer
    char name[32];
    std::snprintf(name, sizeof(name), "%06d", ims[i]);
    if (ims[i] != missing)
      std::filesystem::rename(dir.File("ours/depth/000000.png"),
                              dir.File(scene + "/depth/" + name + ".png"));
    std::filesystem::copy_file(dir.File("ours/gray/000000.png"),
                               dir.File(scene + "/rgb/" + name + ".jpg"),
                               std::filesystem::copy_options::overwrite_existing);
    std::filesystem::remove_all(dir.File("ours"));
  }
}

TEST(Bop, ReadsEveryImageOfAPublicBopSceneWithItsOwnIntrinsicsAndScale) {
  testing::TempDir dir;
  WritePublicScene(dir, "ds/test/000048", {3, 10});
  const BopImageList list = ListBopImages(dir.File("ds"));
  ASSERT_EQ(list.images.size(), 2u);
  EXPECT_TRUE(list.problems.empty());
  EXPECT_EQ(list.images[0].scene_id, 48);
  EXPECT_EQ(list.images[0].im_id, 3);
  EXPECT_EQ(list.images[1].im_id, 10);
  EXPECT_EQ(list.images[1].name(), "000048_000010");
  for (const BopImage& image : list.images) {
    const SceneView v = ReadBopScene(image.scene_dir, image.im_id);
    EXPECT_EQ(v.scene_id, 48);
    EXPECT_EQ(v.im_id, image.im_id);
    EXPECT_EQ(v.camera.width, 640);
    EXPECT_DOUBLE_EQ(v.camera.fx, 572.4);
    // Image 3 at depth_scale 1 and image 10 at 0.1: each read with its own scale.
    EXPECT_DOUBLE_EQ(v.depth_scale, image.im_id == 3 ? 1.0 : 0.1);
    EXPECT_NEAR(v.depth.at(10, 10), 0.8, 1e-3);
    EXPECT_EQ(v.gray.width, 640);
    EXPECT_FALSE(v.cell.has_value());
    EXPECT_FALSE(v.X_WK.has_value());
    const std::vector<GroundTruth> truth = ReadBopGroundTruth(image.scene_dir, image.im_id);
    ASSERT_EQ(truth.size(), 1u);
    EXPECT_EQ(truth[0].obj_id, 5);
    EXPECT_NEAR(truth[0].X_KO.translation().z(), 0.8, 1e-12);
    EXPECT_FALSE(truth[0].X_CO.has_value());
  }
  EXPECT_THROW(ReadBopScene(list.images[0].scene_dir, 4), core::InputError);  // not listed
}

TEST(Bop, TargetsPickImagesAndNameTheMissingOnes) {
  testing::TempDir dir;
  WritePublicScene(dir, "ds/test/000001", {0, 1, 2});
  dir.Write("targets.json", R"([{"scene_id": 1, "im_id": 2, "obj_id": 5, "inst_count": 1},
                                 {"scene_id": 1, "im_id": 2, "obj_id": 7, "inst_count": 1},
                                 {"scene_id": 1, "im_id": 9, "obj_id": 5, "inst_count": 1},
                                 {"scene_id": 4, "im_id": 0, "obj_id": 5, "inst_count": 1}])");
  const BopImageList list = ListBopImages(dir.File("ds"), "test", dir.File("targets.json"));
  ASSERT_EQ(list.images.size(), 1u);  // image 2 once, though named for two objects
  EXPECT_EQ(list.images[0].im_id, 2);
  ASSERT_EQ(list.problems.size(), 2u);
  EXPECT_EQ(list.problems[0].first, "000001_000009");
  EXPECT_NE(list.problems[1].second.find("scene 4"), std::string::npos);
  dir.Write("bad_targets.json", R"({"scene_id": 1})");
  EXPECT_THROW(ListBopImages(dir.File("ds"), "test", dir.File("bad_targets.json")),
               core::InputError);
}

TEST(Bop, AMissingDepthFailsOnlyItsImageAndAFolderThatIsNoIdIsReported) {
  testing::TempDir dir;
  WritePublicScene(dir, "ds/test/000002", {0, 1}, /*missing=*/1);
  WritePublicScene(dir, "ds/test/extra", {0});
  const BopImageList list = ListBopImages(dir.File("ds"));
  ASSERT_EQ(list.images.size(), 2u);
  ASSERT_EQ(list.problems.size(), 1u);
  EXPECT_EQ(list.problems[0].first, "extra");
  EXPECT_NO_THROW(ReadBopScene(list.images[0].scene_dir, 0));
  try {
    ReadBopScene(list.images[1].scene_dir, 1);
    ADD_FAILURE();
  } catch (const core::InputError& e) {
    EXPECT_NE(std::string(e.what()).find("000001.png"), std::string::npos) << e.what();
  }
  dir.Write("ds/test/000002/scene_gt.json", R"({"0": [{"obj_id": 5}]})");
  EXPECT_THROW(ReadBopGroundTruth(dir.File("ds/test/000002"), 0), core::InputError);
}

// A scene that lists many images of which one is present: each missing one fails on its own,
// and the scene's JSON files are parsed once for all of them (the same parse comes back while
// the file is unchanged, a new one once it is rewritten).
TEST(Bop, AManyImageSceneIsParsedOnceAndItsMissingImagesFailEachOnItsOwn) {
  testing::TempDir dir;
  WritePublicScene(dir, "ds/test/000003", {0});
  std::string cams = "{", gts = "{";
  for (int i = 0; i < 2000; ++i) {
    const std::string key = "\"" + std::to_string(i) + "\"";
    cams += (i ? "," : "") + key +
            R"(: {"cam_K": [572.4, 0, 325.3, 0, 573.6, 242.0, 0, 0, 1], "depth_scale": 1.0})";
    gts += (i ? "," : "") + key +
           R"(: [{"cam_R_m2c": [1,0,0,0,1,0,0,0,1], "cam_t_m2c": [10, -20, 800], "obj_id": 5}])";
  }
  const std::string cam_file = dir.Write("ds/test/000003/scene_camera.json", cams + "}");
  dir.Write("ds/test/000003/scene_gt.json", gts + "}");
  const BopImageList list = ListBopImages(dir.File("ds"));
  ASSERT_EQ(list.images.size(), 2000u);
  int read = 0, failed = 0;
  for (const BopImage& image : list.images) {
    try {
      ReadBopScene(image.scene_dir, image.im_id);
      ++read;
    } catch (const core::InputError& e) {
      ++failed;
      EXPECT_NE(std::string(e.what()).find("depth image"), std::string::npos) << e.what();
    }
    EXPECT_EQ(ReadBopGroundTruth(image.scene_dir, image.im_id).size(), 1u);
  }
  EXPECT_EQ(read, 1);
  EXPECT_EQ(failed, 1999);
  const auto first = ReadJsonFileCached(cam_file);
  EXPECT_EQ(ReadJsonFileCached(cam_file).get(), first.get());
  ASSERT_GE(std::filesystem::file_size(cam_file), 64u * 1024);  // large enough to be kept
  dir.Write("ds/test/000003/scene_camera.json", R"({"0": {"cam_K": [1, 0, 1, 0, 1, 1, 0, 0, 1]}})");
  const auto rewritten = ReadJsonFileCached(cam_file);
  EXPECT_NE(rewritten.get(), first.get());
  EXPECT_EQ(rewritten->size(), 1u);
  EXPECT_NE(ReadJsonFileCached(cam_file).get(), rewritten.get());  // small files: parsed each time
  EXPECT_EQ(first->size(), 2000u);  // a parse handed out stays valid
}

TEST(Bop, AContinuousSymmetryAboutAnotherAxisIsNamedNotSilentlyDropped) {
  testing::TempDir dir;
  WriteBopModels(dir.File("ds"), {PrepareModel({"cylinder", MakeCylinder(0.015, 0.02), {}})});
  dir.Write("ds/models/models_info.json",
            R"({"1": {"diameter": 30, "symmetries_continuous": [{"axis": [1, 0, 0], "offset": [0, 0, 0]}]}})");
  std::vector<std::string> skipped, warnings;
  const auto models = ReadBopModels(dir.File("ds/models"), &skipped, &warnings);
  ASSERT_EQ(models.size(), 1u);
  EXPECT_FALSE(models.begin()->second.symmetry.continuous_z);
  ASSERT_EQ(warnings.size(), 1u);
  EXPECT_NE(warnings[0].find("obj_000001"), std::string::npos) << warnings[0];
  dir.Write("ds/models/models_info.json",
            R"({"1": {"diameter": 30, "symmetries_continuous": [{"axis": [0, 0, 1], "offset": [0, 0, 0]}]}})");
  warnings.clear();
  EXPECT_TRUE(ReadBopModels(dir.File("ds/models"), &skipped, &warnings).begin()->second.symmetry.continuous_z);
  EXPECT_TRUE(warnings.empty());
}

TEST(Bop, MissingAndCorruptFilesAreNamed) {
  testing::TempDir dir;
  EXPECT_THROW(ReadBopScene(dir.File("nothing")), core::InputError);
  dir.Write("000003/scene_camera.json", "{ not json");
  try {
    ReadBopScene(dir.File("000003"));
    ADD_FAILURE();
  } catch (const core::InputError& e) {
    EXPECT_NE(std::string(e.what()).find("scene_camera.json"), std::string::npos);
  }
  EXPECT_THROW(ListBopScenes(dir.File("")), core::InputError);
}

}  // namespace
}  // namespace stablegrasp::datasets

namespace stablegrasp::datasets {
namespace {

// Models read back from the BOP folder (PLY in mm, float) must rest as the catalogue's do: the
// registration's resting-pose prior relies on it (a tilted rest of closure-round-30 was lost to
// two sliver hull facets before the hull merged float-noise facets).
TEST(Bop, ModelsReadBackHaveTheCatalogueRestingPoses) {
  testing::TempDir dir;
  const std::vector<PreparedModel> catalogue = PrepareCatalogue("all");
  WriteBopModels(dir.File("ds"), catalogue);
  const auto read = ReadBopModels(dir.File("ds/models"));
  ASSERT_EQ(read.size(), catalogue.size());
  for (size_t i = 0; i < catalogue.size(); ++i) {
    const PreparedModel back = PrepareModel(read.at(static_cast<int>(i) + 1));
    const auto& a = catalogue[i].resting_poses;
    const auto& b = back.resting_poses;
    ASSERT_EQ(a.size(), b.size()) << catalogue[i].model.name;
    // Equally likely rests may come in either order, and a symmetric model's merged rests may
    // keep another member of their class: match by probability and height.
    for (const RestingPose& pa : a) {
      auto distance = [&](const RestingPose& x) {
        return std::abs(x.probability - pa.probability) + 100 * std::abs(x.height - pa.height);
      };
      const auto pb = std::min_element(b.begin(), b.end(), [&](const auto& x, const auto& y) {
        return distance(x) < distance(y);
      });
      EXPECT_NEAR(pa.probability, pb->probability, 1e-3) << catalogue[i].model.name;
      EXPECT_NEAR(pa.height, pb->height, 1e-5) << catalogue[i].model.name;
    }
  }
}

}  // namespace
}  // namespace stablegrasp::datasets
