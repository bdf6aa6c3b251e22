#include "registration/several_products.h"

#include <gtest/gtest.h>

#include <iostream>
#include <set>

#include "perception/segmentation.h"
#include "simulation/pile.h"
#include "simulation/scene.h"

namespace stablegrasp::registration {
namespace {

const std::vector<geometry::PreparedModel>& Models() {
  static const auto* models =
      new std::vector<geometry::PreparedModel>(simulation::PrepareCatalogue("all"));
  return *models;
}

const ModelLibrary& Library() {
  static const auto* library = new ModelLibrary(Models());
  return *library;
}

/// A pile of `n` products (seed `seed`) rendered with the sensor model, segmented in its bin.
struct PileScan {
  datasets::Scene scene;
  datasets::SceneFrame frame;
  std::vector<perception::Cloud> clusters;
  Observation observation() const { return {&frame.depth, scene.camera, scene.X_CK}; }
};

PileScan MakePile(int n, uint64_t seed) {
  simulation::SceneParams p;
  p.pile = n;
  p.pile_physics.bin = {0.16, 0.12, 0.08, 0.01};
  core::Rng rng(seed);
  PileScan s;
  s.scene = simulation::ComposeScene(Models(), p, rng);
  s.frame = simulation::RenderScene(s.scene, Models(), simulation::DepthNoiseParams{}, rng);
  perception::SegmentationParams sp = perception::ForBelt(s.scene.belt);
  sp.LimitToBin(s.scene.belt.bin->width, s.scene.belt.bin->depth);
  s.clusters = perception::SegmentScene(s.frame.depth, s.scene.camera, s.scene.X_CK, sp).clusters;
  return s;
}

/// The true object a found product is (same model, centre of mass within 3 mm), or -1.
int TrueObject(const PileScan& s, const PriorRegistration& r) {
  const Eigen::Vector3d com = Models()[static_cast<size_t>(r.model)].center_of_mass;
  for (size_t i = 0; i < s.scene.objects.size(); ++i) {
    const datasets::SceneObject& o = s.scene.objects[i];
    if (o.model == r.model && (o.X_CO * com - r.X_CO * com).norm() < 3e-3)
      return static_cast<int>(i);
  }
  return -1;
}

// Products piled on each other in free poses, several to a cluster, three piles of 5: most of
// what is reported is a product of the pile at its pose, most of the products at least half
// visible are found, none twice;
// one product per cluster at most finds fewer (the rounds after the first find the others).
TEST(RegisterSeveralByPointPairs, FindsPiledProductsInFreePoses) {
  int products = 0, found = 0, reported = 0, wrong = 0, one_each = 0;
  for (const uint64_t seed : {21, 22, 23}) {
    const PileScan s = MakePile(5, seed);
    std::set<int> right;
    for (const perception::Cloud& cluster : s.clusters) {
      const SeveralProducts all = RegisterSeveralByPointPairs(cluster, Library(), s.observation());
      for (const PriorRegistration& r : all.products) {
        ++reported;
        EXPECT_TRUE(r.found && r.by_point_pairs);
        const int truth = TrueObject(s, r);
        wrong += truth < 0 ? 1 : 0;
        EXPECT_FALSE(truth >= 0 && right.count(truth)) << "seed " << seed << ": twice";
        if (truth >= 0) right.insert(truth);
      }
      SeveralProductsParams one;
      one.max_products = 1;
      one_each += static_cast<int>(
          RegisterSeveralByPointPairs(cluster, Library(), s.observation(), {}, one).products.size());
    }
    for (size_t i = 0; i < s.scene.objects.size(); ++i) {
      int seen = 0;
      for (const int label : s.frame.labels.data) seen += label == static_cast<int>(i) ? 1 : 0;
      if (seen < 0.5 * s.frame.px_count_all[i]) continue;  // mostly hidden: not counted
      ++products;
      found += right.count(static_cast<int>(i)) ? 1 : 0;
    }
  }
  std::cout << "piles: " << found << " of " << products << " half-visible products found, "
            << wrong << " of "
            << reported << " reported wrong\n";
  EXPECT_GE(found, 0.7 * products);
  EXPECT_LE(wrong, 0.2 * reported);
  EXPECT_LT(one_each, found);
}

// The true poses explain a cluster better than the same products shifted by 1 cm; no products
// explain nothing.
TEST(ExplanationScore, TheTruePosesExplainBetterThanShiftedOnes) {
  const PileScan s = MakePile(3, 5);
  perception::Cloud all;
  for (const perception::Cloud& c : s.clusters) all = perception::Concatenate(all, c);
  std::vector<PriorRegistration> truth, shifted;
  for (const datasets::SceneObject& o : s.scene.objects) {
    PriorRegistration r;
    r.found = true, r.model = o.model, r.X_CO = o.X_CO, r.score = 0.8;
    truth.push_back(r);
    r.X_CO.translation().x() += 0.01;
    shifted.push_back(r);
  }
  const double t = ExplanationScore(all, Library(), truth, s.observation(), {});
  EXPECT_GT(t, 1.2 * ExplanationScore(all, Library(), shifted, s.observation(), {}));
  EXPECT_GT(t, 0.5 * 0.8 * all.size());
  EXPECT_EQ(ExplanationScore(all, Library(), {}, s.observation(), {}), 0.0);
}

}  // namespace
}  // namespace stablegrasp::registration
