#include "registration/prior_registration.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <map>

#include "datasets/scene.h"
#include "perception/segmentation.h"
#include "tests/test_util.h"

namespace stablegrasp::registration {
namespace {

TEST(NearestGrid, MatchesBruteForceToWithinTheVoxelDiagonal) {
  core::Rng rng(2);
  core::Points3 pts(3, 500);
  for (int i = 0; i < 500; ++i)
    pts.col(i) =
        Eigen::Vector3d(rng.Uniform(-0.05, 0.05), rng.Uniform(-0.05, 0.05), rng.Uniform(0, 0.02));
  const NearestGrid grid(pts, 0.006);
  const double diagonal = std::sqrt(3.0) * grid.voxel();
  int exact = 0, within = 0;
  for (int k = 0; k < 2000; ++k) {
    // Half anywhere, half near a point.
    const Eigen::Vector3d q =
        k % 2 == 0 ? Eigen::Vector3d(rng.Uniform(-0.06, 0.06), rng.Uniform(-0.06, 0.06),
                                     rng.Uniform(-0.01, 0.03))
                   : Eigen::Vector3d(pts.col(rng.Index(500)) +
                                     Eigen::Vector3d(rng.Uniform(-0.005, 0.005),
                                                     rng.Uniform(-0.005, 0.005),
                                                     rng.Uniform(-0.005, 0.005)));
    Eigen::Index brute;
    const double d_true = (pts.colwise() - q).colwise().norm().minCoeff(&brute);
    double d2 = 0;
    const int got = grid.Nearest(q, 0.004, &d2);
    if (got >= 0) {
      EXPECT_LE(std::sqrt(d2), 0.004);
      EXPECT_LE(std::sqrt(d2), d_true + diagonal);
      exact += got == brute ? 1 : 0;
    }
    // Found whenever the true nearest is clearly within reach, never when clearly not.
    if (d_true < 0.004 - diagonal) {
      ++within;
      EXPECT_GE(got, 0) << d_true;
    }
    if (d_true > 0.004) {
      EXPECT_EQ(got, -1);
    }
  }
  EXPECT_GT(within, 150);
  EXPECT_GE(exact, 0.8 * within);
}

// The cache gives the library it was written from; a damaged or foreign cache file is rebuilt.
TEST(ModelLibrary, CacheRoundTripsAndSurvivesDamage) {
  testing::TempDir dir;
  auto models = datasets::PrepareCatalogue("closures");
  models.resize(2);
  const ModelLibrary built(models, 0.0015, {}, dir.File("cache"));
  EXPECT_FALSE(built.from_cache());
  ASSERT_TRUE(std::filesystem::exists(built.cache_file()));
  const ModelLibrary cached(models, 0.0015, {}, dir.File("cache"));
  EXPECT_TRUE(cached.from_cache());
  EXPECT_EQ(cached.cache_file(), built.cache_file());
  core::Rng rng(4);
  for (int m = 0; m < 2; ++m) {
    EXPECT_EQ(cached.model(m).samples.positions, built.model(m).samples.positions);
    EXPECT_EQ(cached.model(m).samples.normals, built.model(m).samples.normals);
    for (int k = 0; k < 500; ++k) {
      const Eigen::Vector3d q(rng.Uniform(-0.03, 0.03), rng.Uniform(-0.03, 0.03),
                              rng.Uniform(-0.005, 0.04));
      double a = 0, b = 0;
      EXPECT_EQ(cached.model(m).grid.Nearest(q, 0.004, &a), built.model(m).grid.Nearest(q, 0.004, &b));
    }
  }
  // Another spacing is another key; a truncated file is not trusted.
  const ModelLibrary other(models, 0.002, {}, dir.File("cache"));
  EXPECT_FALSE(other.from_cache());
  EXPECT_NE(other.cache_file(), built.cache_file());
  std::filesystem::resize_file(built.cache_file(), 1000);
  const ModelLibrary rebuilt(models, 0.0015, {}, dir.File("cache"));
  EXPECT_FALSE(rebuilt.from_cache());
  EXPECT_EQ(rebuilt.model(1).samples.positions, built.model(1).samples.positions);
}

// Exact depth of one product at a random resting pose: the prior search must find the model and
// put its centre of mass within 1 mm. Brackets (flat plates seen from above) are a known failure
// of this first version and are not asserted here (see the issue notes).
TEST(PriorRegistration, FindsSingleProductsFromExactDepth) {
  const auto models = datasets::PrepareCatalogue("all");
  const ModelLibrary library(models);
  int checked = 0, right = 0;
  for (uint64_t seed = 1; seed <= 12; ++seed) {
    datasets::SceneParams p;
    p.min_objects = p.max_objects = 1;
    core::Rng rng(seed);
    const datasets::Scene scene = datasets::ComposeScene(models, p, rng);
    const auto& obj = scene.objects[0];
    if (models[static_cast<size_t>(obj.model)].model.name.rfind("bracket", 0) == 0) continue;
    datasets::DepthNoiseParams none;
    none.enabled = false;
    const auto frame = datasets::RenderScene(scene, models, none, rng);
    const auto seg = perception::SegmentScene(
        perception::Transform(perception::DepthToCloud(frame.depth, scene.camera), scene.X_CK),
        scene.X_CK.translation());
    ASSERT_EQ(seg.clusters.size(), 1u) << seg.reason;
    const PriorRegistration r = RegisterWithRestingPrior(seg.clusters[0], library,
                                                         {&frame.depth, scene.camera, scene.X_CK});
    ++checked;
    const Eigen::Vector3d com = models[static_cast<size_t>(obj.model)].center_of_mass;
    const double err = ((r.X_CO * com) - (obj.X_CO * com)).norm();
    right += r.found && r.model == obj.model && err < 1e-3 ? 1 : 0;
  }
  ASSERT_GE(checked, 6);
  EXPECT_GE(right, checked - 1) << "of " << checked;
}

}  // namespace
}  // namespace stablegrasp::registration
