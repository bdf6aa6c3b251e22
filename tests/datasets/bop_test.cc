#include "datasets/bop.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>

#include "core/error.h"
#include "tests/test_util.h"

namespace stablegrasp::datasets {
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
  ASSERT_EQ(view.ground_truth.size(), scene.objects.size());
  ASSERT_TRUE(view.cell.has_value());
  EXPECT_TRUE(view.cell->X_CK.isApprox(scene.X_CK, 1e-9));
  EXPECT_EQ(view.cell->board.tags.size(), scene.board.tags.size());
  EXPECT_EQ(ListBopModels(dir.File("ds")).size(), models.size());
  std::vector<double> residuals;
  for (size_t i = 0; i < view.ground_truth.size(); ++i) {
    const GroundTruth& gt = view.ground_truth[i];
    const core::TriangleMesh& mesh = models[static_cast<size_t>(gt.obj_id - 1)].model.mesh;
    EXPECT_TRUE(gt.X_CO->isApprox(scene.objects[i].X_CO, 1e-9));
    EXPECT_TRUE((view.cell->X_CK * gt.X_KO).isApprox(*gt.X_CO, 1e-6));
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

TEST(Bop, ReadsAPublicBopSceneWithoutOurExtras) {
  // As public BOP datasets lay out a scene: no size in scene_camera.json, rgb/ as jpg, no
  // scene_cell.json.
  testing::TempDir dir;
  dir.Write("scene_camera.json",
            R"({"0": {"cam_K": [572.4, 0, 325.3, 0, 573.6, 242.0, 0, 0, 1], "depth_scale": 1.0}})");
  dir.Write(
      "scene_gt.json",
      R"({"0": [{"cam_R_m2c": [1,0,0,0,1,0,0,0,1], "cam_t_m2c": [10, -20, 800], "obj_id": 5}]})");
  std::filesystem::create_directories(dir.File("depth"));
  std::filesystem::create_directories(dir.File("rgb"));
  Scene scene;
  scene.camera = core::CameraIntrinsics::Preset("640x480");
  SceneFrame frame;
  frame.depth = core::DepthImage(640, 480, 0.8f);
  frame.gray = core::GrayImage(640, 480, 90);
  frame.labels = core::LabelImage(640, 480, -1);
  WriteBopScene(dir.File("ours"), scene, frame,
                1.0);  // borrow our writer for the PNG, then move it
  std::filesystem::rename(dir.File("ours/depth/000000.png"), dir.File("depth/000000.png"));
  std::filesystem::copy_file(dir.File("ours/gray/000000.png"),
                             dir.File("rgb/000000.jpg"));  // OpenCV reads by content
  const SceneView v = ReadBopScene(dir.File(""));
  EXPECT_EQ(v.camera.width, 640);
  EXPECT_DOUBLE_EQ(v.camera.fx, 572.4);
  EXPECT_NEAR(v.depth.at(10, 10), 0.8, 1e-3);
  EXPECT_EQ(v.gray.width, 640);
  ASSERT_EQ(v.ground_truth.size(), 1u);
  EXPECT_EQ(v.ground_truth[0].obj_id, 5);
  EXPECT_NEAR(v.ground_truth[0].X_KO.translation().z(), 0.8, 1e-12);
  EXPECT_FALSE(v.cell.has_value());
  EXPECT_FALSE(v.ground_truth[0].X_CO.has_value());
}

TEST(Bop, MissingAndCorruptFilesAreNamed) {
  testing::TempDir dir;
  EXPECT_THROW(ReadBopScene(dir.File("nothing")), core::InputError);
  dir.Write("scene_camera.json", "{ not json");
  try {
    ReadBopScene(dir.File(""));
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
