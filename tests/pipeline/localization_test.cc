// The localization stage as a library (LocalizeInCellFrame), beside the CLI tests of run:
// merging two clusters that are one product's surfaces apart in depth.

#include "pipeline/localization.h"

#include <gtest/gtest.h>

#include "datasets/bop.h"
#include "evaluation/pose_errors.h"
#include "pipeline/generate.h"
#include "tests/test_util.h"

namespace stablegrasp::pipeline {
namespace {

/// A generated touching set of `scenes` scenes (the generator's seed `seed`).
std::string Touching(testing::TempDir& d, uint64_t seed, int scenes) {
  GenerateParams g;
  g.out_dir = d.File("ds");
  g.scenes = scenes;
  g.seed = seed;
  g.scene.clutter = 1;
  GenerateDataset(g);
  return d.File("ds");
}

/// The bracket-l's posed within 3 degrees of its true pose in the localization, and the most
/// clusters one was registered from.
struct BracketL {
  int posed{0};
  int joined{0};
};
BracketL Localize(const std::string& dataset, int scene, double merge_gap, bool point_pairs) {
  char dir[32];
  std::snprintf(dir, sizeof dir, "/test/%06d", scene);
  const datasets::SceneView view = datasets::ReadBopScene(dataset + dir, 0);
  const registration::LoadedModels models = registration::LoadModels(dataset + "/models");
  const registration::ModelLibrary library(models.prepared, 0.0015, models.ids, "");
  LocalizeParams p;
  p.time_budget_ms = 0;
  p.merge_gap = merge_gap;
  p.registration.point_pair_fallback = point_pairs;
  const FramedLocalization framed = LocalizeInCellFrame(view, {}, library, p);
  // The truth, read here by the test (evaluation), never by the stage.
  const auto truth = datasets::ReadBopGroundTruth(dataset + dir, 0);
  BracketL out;
  for (const LocalizedObject& o : framed.localization.objects) {
    const registration::PriorRegistration& r = o.registration;
    if (!r.found || library.model(r.model).name != "bracket-l") continue;
    out.joined = std::max(out.joined, o.joined_clusters);
    const auto& model = models.prepared[static_cast<size_t>(r.model)].model;
    for (const datasets::GroundTruth& g : truth) {
      if (g.obj_id != library.model(r.model).obj_id) continue;
      const core::Pose X_true = g.X_CO ? *g.X_CO : framed.cell.X_CK * g.X_KO;
      const auto e = evaluation::ComparePoses(evaluation::PoseErrorPoints(model.mesh),
                                              model.symmetry, r.X_CO, X_true);
      out.posed += e.rotation_deg < 3 && e.translation_mm < 5 ? 1 : 0;
    }
  }
  return out;
}

// A bracket-l lying on its side shows the top of its upright arm apart from its lower arm (the
// wall between them faces away from the camera): in scene 3 of the touching set of seed 693,
// segmentation makes them two clusters. Registered together they are one bracket-l at its true
// pose; without the merge (merge_gap 0, and no point pairs, which would fit the upright arm's
// fragment a free pose, a wrong one) no bracket-l is posed. With point pairs on, the merge still
// comes first. (RunMerge in run_cli_test is the same through `stablegrasp run`.)
TEST(Localization, AProductSeenAsTwoClustersIsRegisteredWhole) {
  testing::TempDir d;
  const std::string dataset = Touching(d, 693, 4);
  const BracketL off = Localize(dataset, 3, 0, false);
  EXPECT_EQ(off.posed, 0);
  EXPECT_EQ(off.joined, 0);
  const BracketL on = Localize(dataset, 3, LocalizeParams{}.merge_gap, true);
  EXPECT_EQ(on.posed, 1);
  EXPECT_GE(on.joined, 2);
}

}  // namespace
}  // namespace stablegrasp::pipeline
