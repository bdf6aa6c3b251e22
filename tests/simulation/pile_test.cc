#include "simulation/pile.h"

#include <gtest/gtest.h>

#include "core/error.h"
#include "geometry/primitives.h"
#include "geometry/raycaster.h"
#include "simulation/scene.h"
#include "tests/test_util.h"

namespace stablegrasp::simulation {
namespace {

const std::vector<geometry::PreparedModel>& Catalogue() {
  static const auto* models = new std::vector<geometry::PreparedModel>(PrepareCatalogue("all"));
  return *models;
}

std::vector<datasets::SceneObject> Drop(const PileParams& p, uint64_t seed) {
  core::Rng rng(seed);
  return DropPile(Catalogue(), p, rng);
}

/// The lowest point of each product (m, cell z).
std::vector<double> Bottoms(const std::vector<datasets::SceneObject>& objects) {
  std::vector<double> out;
  for (const auto& o : objects)
    out.push_back((o.X_CO * Catalogue()[static_cast<size_t>(o.model)].model.mesh.vertices)
                      .row(2)
                      .minCoeff());
  return out;
}

/// The share of `a`'s vertices inside product `b` (the first surface straight up from a vertex
/// faces up: the ray leaves b there).
double ShareInside(const datasets::SceneObject& a, const datasets::SceneObject& b) {
  geometry::Raycaster caster;
  caster.Add(Catalogue()[static_cast<size_t>(b.model)].model.mesh, b.X_CO);
  caster.Commit();
  const core::Points3 v = a.X_CO * Catalogue()[static_cast<size_t>(a.model)].model.mesh.vertices;
  Eigen::Matrix3Xf origins = v.cast<float>(), directions(3, v.cols());
  directions.colwise() = Eigen::Vector3f::UnitZ();
  std::vector<geometry::RayHit> hits;
  caster.Cast(origins, directions, hits);
  int inside = 0;
  for (const auto& h : hits) inside += h.geometry >= 0 && h.normal.z() > 0 ? 1 : 0;
  return static_cast<double>(inside) / static_cast<double>(v.cols());
}

TEST(DropPile, ProductsSettleInsideTheBinOnTheBeltAndOnEachOther) {
  PileParams p;
  p.objects = 8;
  p.bin = {0.15, 0.12, 0.08, 0.01};  // small: they must stack
  const auto objects = Drop(p, 11);
  ASSERT_EQ(objects.size(), 8u);
  const std::vector<double> bottoms = Bottoms(objects);
  int on_others = 0;
  for (size_t i = 0; i < objects.size(); ++i) {
    EXPECT_EQ(objects[i].resting_pose, -1);
    EXPECT_GT(bottoms[i], -0.001) << "product " << i << " sinks into the belt";
    on_others += bottoms[i] > 0.005 ? 1 : 0;
    const core::Points3 v =
        objects[i].X_CO * Catalogue()[static_cast<size_t>(objects[i].model)].model.mesh.vertices;
    EXPECT_LT(v.row(0).cwiseAbs().maxCoeff(), p.bin.width / 2 + 0.001) << "product " << i;
    EXPECT_LT(v.row(1).cwiseAbs().maxCoeff(), p.bin.depth / 2 + 0.001) << "product " << i;
    for (size_t j = 0; j < objects.size(); ++j) {
      if (j != i) {
        EXPECT_LT(ShareInside(objects[i], objects[j]), 0.05) << i << " in " << j;
      }
    }
  }
  EXPECT_GE(on_others, 2) << "a pile, not a layer";
}

TEST(DropPile, TheSameSeedGivesTheSamePileAndAnotherSeedAnother) {
  PileParams p;
  p.objects = 5;
  const auto a = Drop(p, 3), b = Drop(p, 3), c = Drop(p, 4);
  ASSERT_EQ(a.size(), b.size());
  for (size_t i = 0; i < a.size(); ++i) {
    EXPECT_EQ(a[i].model, b[i].model);
    EXPECT_TRUE(a[i].X_CO.matrix() == b[i].X_CO.matrix()) << i;
  }
  EXPECT_FALSE(a[0].X_CO.matrix() == c[0].X_CO.matrix());
}

TEST(DropPile, ABinTooSmallOrTooFullIsRefusedNamingTheProduct) {
  PileParams tiny;
  tiny.objects = 1;
  tiny.bin = {0.01, 0.01, 0.05, 0.01};
  // Two parts of the message, one drop each (a one-product drop is refused at once).
  testing::ExpectThrowContaining<core::InputError>([&] { Drop(tiny, 1); }, "product 1 of 1 ('");
  testing::ExpectThrowContaining<core::InputError>([&] { Drop(tiny, 1); }, "larger than the bin");
  PileParams full;
  full.objects = 10;
  full.max_settle_s = 1.5;
  full.bin = {0.07, 0.07, 0.02, 0.01};  // 10 products cannot fit in 7 cm, 2 cm deep
  testing::ExpectThrowContaining<core::InputError>([&] { Drop(full, 1); }, "pile: product");
  PileParams none;
  none.objects = 0;
  EXPECT_THROW(Drop(none, 1), core::InputError);
}

TEST(ComposeScene, APileSceneHasItsBinInTheCellAndRendersOnlyProductsAsLabels) {
  SceneParams p;
  p.pile = 6;
  core::Rng rng(5);
  const datasets::Scene scene = ComposeScene(Catalogue(), p, rng);
  ASSERT_TRUE(scene.belt.bin.has_value());
  EXPECT_EQ(scene.objects.size(), 6u);
  EXPECT_EQ(geometry::BeltMeshes(scene.belt).size(), 8u);  // belt, floor, rails, four walls
  const datasets::SceneFrame frame = RenderScene(scene, Catalogue(), {}, rng);
  int wall_pixels = 0, labelled = 0;
  for (size_t i = 0; i < frame.labels.data.size(); ++i) {
    const int label = frame.labels.data[i];
    EXPECT_LT(label, 6);
    labelled += label >= 0 ? 1 : 0;
  }
  // The walls are seen, not labelled as products: unlabelled points above the belt at the bin.
  const geometry::Bin& bin = *scene.belt.bin;
  for (int y = 0; y < frame.labels.height; ++y)
    for (int x = 0; x < frame.labels.width; ++x) {
      const float z = frame.depth_true.at(x, y);
      if (frame.labels.at(x, y) >= 0 || z <= 0) continue;
      const Eigen::Vector3d p_C = scene.X_CK * (scene.camera.Ray({x, y}) * z);
      wall_pixels += p_C.z() > 0.01 && std::abs(p_C.x()) < bin.width / 2 + bin.wall + 0.002 &&
                             std::abs(p_C.y()) < bin.depth / 2 + bin.wall + 0.002
                         ? 1
                         : 0;
    }
  EXPECT_GT(labelled, 500);
  EXPECT_GT(wall_pixels, 500);
}

}  // namespace
}  // namespace stablegrasp::simulation
