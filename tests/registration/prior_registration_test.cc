#include "registration/prior_registration.h"

#include <gtest/gtest.h>

#include <iostream>

#include <cmath>
#include <filesystem>
#include <map>
#include <numbers>

#include "simulation/scene.h"
#include "perception/segmentation.h"
#include "tests/test_util.h"
#include "geometry/primitives.h"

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
  auto models = simulation::PrepareCatalogue("closures");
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
  // A foreign file under this library's name: another pair of models' cache, as complete and
  // well-formed as this one's, copied over it. It is not used.
  auto others = simulation::PrepareCatalogue("closures");
  others.erase(others.begin(), others.begin() + 2);
  others.resize(2);
  const ModelLibrary foreign(others, 0.0015, {}, dir.File("cache"));
  ASSERT_NE(foreign.cache_file(), built.cache_file());
  std::filesystem::copy_file(foreign.cache_file(), built.cache_file(),
                             std::filesystem::copy_options::overwrite_existing);
  const ModelLibrary again(models, 0.0015, {}, dir.File("cache"));
  EXPECT_FALSE(again.from_cache());
  EXPECT_EQ(again.model(0).samples.positions, built.model(0).samples.positions);
}

// Exact depth of one product at a random resting pose: the prior search must find the model and
// put its centre of mass within 1 mm, for every product of the catalogue (brackets included).
TEST(PriorRegistration, FindsSingleProductsFromExactDepth) {
  const auto models = simulation::PrepareCatalogue("all");
  const ModelLibrary library(models);
  int checked = 0, right = 0;
  for (uint64_t seed = 1; seed <= 12; ++seed) {
    simulation::SceneParams p;
    p.min_objects = p.max_objects = 1;
    core::Rng rng(seed);
    const datasets::Scene scene = simulation::ComposeScene(models, p, rng);
    const auto& obj = scene.objects[0];
    simulation::DepthNoiseParams none;
    none.enabled = false;
    const auto frame = simulation::RenderScene(scene, models, none, rng);
    const auto seg = perception::SegmentScene(frame.depth, scene.camera, scene.X_CK,
                                              perception::ForBelt(scene.belt));
    ASSERT_EQ(seg.clusters.size(), 1u) << seg.reason;
    const PriorRegistration r = RegisterWithRestingPrior(seg.clusters[0], library,
                                                         {&frame.depth, scene.camera, scene.X_CK});
    ++checked;
    const Eigen::Vector3d com = models[static_cast<size_t>(obj.model)].center_of_mass;
    const double err = ((r.X_CO * com) - (obj.X_CO * com)).norm();
    right += r.found && r.model == obj.model && err < 1e-3 ? 1 : 0;
  }
  EXPECT_EQ(right, checked);
}

// A hand-made scan: the first scene of `seed` (for its camera and belt) with `objects` instead.
struct Scan {
  datasets::Scene scene;
  datasets::SceneFrame frame;
  std::vector<perception::Cloud> clusters;
  Observation observation() const { return {&frame.depth, scene.camera, scene.X_CK}; }
};
/// `back` m: the camera moved that far back along its optical axis.
Scan MakeScan(const std::vector<geometry::PreparedModel>& models,
              const std::vector<datasets::SceneObject>& objects, uint64_t seed, double back = 0) {
  simulation::SceneParams p;
  p.min_objects = p.max_objects = 1;
  core::Rng rng(seed);
  Scan s;
  s.scene = simulation::ComposeScene(models, p, rng);
  s.scene.objects = objects;
  s.scene.X_CK.translation() -= back * s.scene.X_CK.linear().col(2);
  s.frame = simulation::RenderScene(s.scene, models, simulation::DepthNoiseParams{}, rng);
  s.clusters = perception::SegmentScene(s.frame.depth, s.scene.camera, s.scene.X_CK,
                                         perception::ForBelt(s.scene.belt)).clusters;
  return s;
}

int ModelIndex(const std::vector<geometry::PreparedModel>& models, const std::string& name) {
  for (size_t i = 0; i < models.size(); ++i)
    if (models[i].model.name == name) return static_cast<int>(i);
  return -1;
}

/// The resting pose lying on the face with this outward normal (object frame).
int RestOnFace(const geometry::PreparedModel& m, const Eigen::Vector3d& normal_O) {
  for (size_t r = 0; r < m.resting_poses.size(); ++r)
    if ((m.resting_poses[r].normal_O - normal_O).norm() < 1e-6) return static_cast<int>(r);
  return -1;
}

datasets::SceneObject Lying(const std::vector<geometry::PreparedModel>& models, int model,
                            int rest, double x, double y, double yaw) {
  return {model, rest,
          geometry::PlaceOnPlane(models[static_cast<size_t>(model)].resting_poses[static_cast<size_t>(rest)],
                                 x, y, yaw)};
}

double RotationErrorDeg(const core::Pose& a, const core::Pose& b) {
  return Eigen::AngleAxisd(a.linear().transpose() * b.linear()).angle() * 180 / std::numbers::pi;
}

// The likelihood is highest at the true pose of a noisy scan, falls as the pose moves off, and is
// below zero for a model placed over bare belt (it predicts depth the belt contradicts).
TEST(VerifyByRendering, LikelihoodPeaksAtTheTruePoseAndIsNegativeOverBareBelt) {
  const auto models = simulation::PrepareCatalogue("random");
  const ModelLibrary library(models);
  const int ex = ModelIndex(models, "extrusion-a");
  const int rest = RestOnFace(models[static_cast<size_t>(ex)], {0, 0, -1});
  ASSERT_GE(rest, 0);
  const Scan scan = MakeScan(models, {Lying(models, ex, rest, 0.01, -0.02, 0.5)}, 4);
  ASSERT_EQ(scan.clusters.size(), 1u);
  const std::vector<int> pixels = ClusterPixels(scan.clusters[0], scan.observation());
  const core::Pose X = scan.scene.objects[0].X_CO;
  auto likelihood = [&](const core::Pose& Y) {
    return VerifyByRendering(library.model(ex), Y, scan.observation(), pixels).likelihood;
  };
  auto shifted = [&](double dx) {
    core::Pose Y = X;
    Y.translation().x() += dx;
    return Y;
  };
  const double at_truth = likelihood(X);
  EXPECT_GT(at_truth, 0.5);
  EXPECT_GT(at_truth, likelihood(shifted(0.001)));
  EXPECT_GT(likelihood(shifted(0.001)), likelihood(shifted(0.003)));
  EXPECT_LT(likelihood(shifted(0.2)), 0);
  // Nothing of the cluster is left uncovered at the truth; everything is 20 cm away.
  EXPECT_LT(VerifyByRendering(library.model(ex), X, scan.observation(), pixels).missed, 0.05);
  EXPECT_EQ(VerifyByRendering(library.model(ex), shifted(0.2), scan.observation(), pixels).missed,
            1.0);
  // The pixels missed are named: the cluster's own, as many as `missed` counts, and all of them
  // when the model is 20 cm away.
  const Verification near =
      VerifyByRendering(library.model(ex), shifted(0.004), scan.observation(), pixels);
  EXPECT_GT(near.missed, 0.01);
  EXPECT_EQ(near.missed_pixels.size(),
            static_cast<size_t>(std::lround(near.missed * pixels.size())));
  for (const int q : near.missed_pixels)
    EXPECT_TRUE(std::binary_search(pixels.begin(), pixels.end(), q)) << q;
  EXPECT_EQ(
      VerifyByRendering(library.model(ex), shifted(0.2), scan.observation(), pixels).missed_pixels,
      pixels);
}

// A pixel without a return (a dark or shiny surface on a real sensor) says nothing about the pose:
// with every other row of the part blanked, the true pose explains as much of the rest as before
// (these pixels used to count as unexplained: a black drill on YCB-Video explained 0.67, not 0.8).
TEST(VerifyByRendering, PixelsWithoutAReturnAreLeftOut) {
  const auto models = simulation::PrepareCatalogue("random");
  const ModelLibrary library(models);
  const int ex = ModelIndex(models, "extrusion-a");
  const int rest = RestOnFace(models[static_cast<size_t>(ex)], {0, 0, -1});
  Scan scan = MakeScan(models, {Lying(models, ex, rest, 0.01, -0.02, 0.5)}, 4);
  ASSERT_EQ(scan.clusters.size(), 1u);
  const std::vector<int> pixels = ClusterPixels(scan.clusters[0], scan.observation());
  const core::Pose X = scan.scene.objects[0].X_CO;
  const Verification full = VerifyByRendering(library.model(ex), X, scan.observation(), pixels);
  for (const int pixel : pixels)
    if (pixel / scan.scene.camera.width % 2 == 0) scan.frame.depth.data[static_cast<size_t>(pixel)] = 0;
  const Verification holed = VerifyByRendering(library.model(ex), X, scan.observation(), pixels);
  EXPECT_GT(full.explained, 0.9);
  EXPECT_GT(holed.no_return, full.rendered / 3);
  EXPECT_NEAR(holed.explained, full.explained, 0.03);
  EXPECT_LE(holed.contradicted, full.contradicted + 0.03);
}

// Seen from about 1.6 m (the camera moved back from a generated cell's): the belt, not the floor
// 0.75 m below it that fills more of the view, is the plane (fails without max_plane_offset), and
// a Kinect's sigma there (about 3.5 mm) puts right poses' RMSE over the 3 mm that suits 0.6-1 m
// (2 of 3 fail with it): the bound follows the sensor's noise at the cluster's distance.
TEST(PriorRegistration, FindsPartsSeenFromFarAway) {
  const auto models = simulation::PrepareCatalogue("all");
  const ModelLibrary library(models);
  int right = 0, checked = 0;
  for (const std::string name : {"closure-tall-head-45", "closure-knurled-60", "bracket-t"}) {
    const int ex = ModelIndex(models, name);
    const Scan scan = MakeScan(models, {Lying(models, ex, 0, 0.0, 0.0, 0.7)}, 3, 0.7);
    const double distance =
        (scan.scene.X_CK.translation() - scan.scene.objects[0].X_CO.translation()).norm();
    EXPECT_GT(distance, 1.5) << name;
    ASSERT_EQ(scan.clusters.size(), 1u) << name << " at " << distance << " m";
    const PriorRegistration r =
        RegisterWithRestingPrior(scan.clusters[0], library, scan.observation());
    const Eigen::Vector3d com = models[static_cast<size_t>(ex)].center_of_mass;
    const double error = (r.X_CO * com - scan.scene.objects[0].X_CO * com).norm();
    ++checked;
    right += r.found && r.model == ex && error < 0.004 ? 1 : 0;
    EXPECT_TRUE(r.found && r.model == ex && error < 0.004)
        << name << " at " << distance << " m: found " << r.found << " model " << r.model
        << " error " << error << " RMSE " << r.rmse << " " << r.reason;
  }
  EXPECT_EQ(right, checked);
}

// From 2 mm and 3 degrees off, the image refinement returns to within half a millimetre and half
// a degree of the truth (where depth-only ICP leaves a flat top's outline loose).
TEST(RefineOnImage, ReturnsAPerturbedPoseToTheTruth) {
  const auto models = simulation::PrepareCatalogue("random");
  const ModelLibrary library(models);
  for (const std::string name : {"extrusion-a", "extrusion-b"}) {
    const int ex = ModelIndex(models, name);
    const int rest = RestOnFace(models[static_cast<size_t>(ex)], {0, 0, 1});  // turned over
    ASSERT_GE(rest, 0) << name;
    const Scan scan = MakeScan(models, {Lying(models, ex, rest, -0.03, 0.01, 2.0)}, 5);
    ASSERT_EQ(scan.clusters.size(), 1u);
    const core::Pose X = scan.scene.objects[0].X_CO;
    const Eigen::Vector3d c = X.translation();
    core::Pose off = core::Pose::Identity();
    off.linear() = Eigen::AngleAxisd(3 * std::numbers::pi / 180, Eigen::Vector3d::UnitZ())
                       .toRotationMatrix();
    off.translation() = c - off.linear() * c + Eigen::Vector3d(0.0015, -0.0013, 0);
    const core::Pose refined =
        RefineOnImage(library.model(ex), off * X, scan.observation(),
                      ClusterPixels(scan.clusters[0], scan.observation()), c);
    EXPECT_LT((refined.translation() - X.translation()).norm(), 5e-4) << name;
    EXPECT_LT(RotationErrorDeg(refined, X), 0.5) << name;
  }
}

// An extrusion lying on its top shows the mirror image of its outline, which differs from the
// outline only by a few millimetres here and there; registration must tell the two apart (the
// turned-over pose was the commonest miss before the likelihood score) on noisy scans.
TEST(PriorRegistration, TellsTurnedOverExtrusionsApart) {
  const auto models = simulation::PrepareCatalogue("all");
  const ModelLibrary library(models);
  int checked = 0, right = 0;
  for (const std::string name : {"extrusion-a", "extrusion-b"})
    for (const double up : {-1.0, 1.0})
      for (const double yaw : {0.3, 2.5, 4.4}) {
        const int ex = ModelIndex(models, name);
        const int rest = RestOnFace(models[static_cast<size_t>(ex)], {0, 0, up});
        ASSERT_GE(rest, 0);
        const Scan scan =
            MakeScan(models, {Lying(models, ex, rest, 0.04 * std::cos(yaw), 0.02, yaw)}, 7);
        ASSERT_EQ(scan.clusters.size(), 1u);
        const PriorRegistration r =
            RegisterWithRestingPrior(scan.clusters[0], library, scan.observation());
        ++checked;
        const core::Pose& X = scan.scene.objects[0].X_CO;
        const bool ok = r.found && r.model == ex && RotationErrorDeg(r.X_CO, X) < 2 &&
                        (r.X_CO.translation() - X.translation()).norm() < 1e-3;
        right += ok ? 1 : 0;
        EXPECT_TRUE(ok) << name << " up " << up << " yaw " << yaw << ": found " << r.found
                        << " model " << r.model << " rotation error "
                        << RotationErrorDeg(r.X_CO, X);
      }
  EXPECT_EQ(right, checked);
}

// A smooth part has dozens of resting poses, most of them the same few views a few degrees
// apart, and the coarse (distance-only) score ranks a blob lying upside down with them: when the
// candidates were the best resting poses by that score, they were often all one wrong view. The
// candidates keep views min_view_separation_deg apart. blob-b (28 mm, 85-110 points here) in its
// common resting poses (probability >= 0.025) under two cameras: 24 of 68 were more than 10 deg
// off with min_view_separation_deg = 0, 16 with 15; most of those left are turned over, where
// the depth at this resolution tells the two sides apart by less than the sensor's noise (the
// flipped pose often explains it better than the truth).
TEST(PriorRegistration, TriesDistinctViewsOfASmoothPart) {
  const auto models = simulation::PrepareCatalogue("all");
  const ModelLibrary library(models);
  const int b = ModelIndex(models, "blob-b");
  ASSERT_GE(b, 0);
  const auto& rests = models[static_cast<size_t>(b)].resting_poses;
  int checked = 0, off = 0;
  for (const uint64_t camera_seed : {13, 14})
    for (size_t rest = 0; rest < rests.size(); ++rest) {
      if (rests[rest].probability < 0.025) continue;
      for (const double yaw : {0.7, 3.9}) {
        const Scan scan =
            MakeScan(models, {Lying(models, b, static_cast<int>(rest), 0.02, -0.01, yaw)},
                     camera_seed);
        ASSERT_EQ(scan.clusters.size(), 1u);
        const PriorRegistration r =
            RegisterWithRestingPrior(scan.clusters[0], library, scan.observation());
        ++checked;
        off += r.found && r.model == b && RotationErrorDeg(r.X_CO, scan.scene.objects[0].X_CO) < 10
                   ? 0
                   : 1;
      }
    }
  EXPECT_EQ(checked, 68);
  EXPECT_LE(off, 17) << "of " << checked;
}

/// Every object of the scan is among `parts`: found, its model, its position within `tolerance` (m).
void ExpectEveryObjectFound(const std::vector<PriorRegistration>& parts, const Scan& scan,
                            const std::vector<geometry::PreparedModel>& models, double tolerance) {
  for (const auto& obj : scan.scene.objects) {
    bool matched = false;
    for (const auto& r : parts)
      matched |= r.found && r.model == obj.model &&
                 (r.X_CO.translation() - obj.X_CO.translation()).norm() < tolerance;
    EXPECT_TRUE(matched) << models[static_cast<size_t>(obj.model)].model.name;
  }
}

// Two caps pushed together are one cluster; RegisterTouching must return both, each with the
// right model and its position to a millimetre.
TEST(RegisterTouching, SplitsTwoTouchingCaps) {
  const auto models = simulation::PrepareCatalogue("all");
  const ModelLibrary library(models);
  const int a = ModelIndex(models, "closure-round-30"), b = ModelIndex(models, "closure-faceted-36");
  const int rest_a = RestOnFace(models[static_cast<size_t>(a)], {0, 0, -1});
  const int rest_b = RestOnFace(models[static_cast<size_t>(b)], {0, 0, -1});
  ASSERT_GE(rest_a, 0);
  ASSERT_GE(rest_b, 0);
  // Radii 15 and 18 mm (the faceted cap's across flats is less): 33 mm apart they touch.
  const Scan scan =
      MakeScan(models, {Lying(models, a, rest_a, -0.0165, 0, 0), Lying(models, b, rest_b, 0.0165, 0, 0.2)}, 8);
  ASSERT_EQ(scan.clusters.size(), 1u) << "the caps should touch";
  const std::vector<PriorRegistration> parts =
      RegisterTouching(scan.clusters[0], library, scan.observation());
  ASSERT_EQ(parts.size(), 2u);
  ExpectEveryObjectFound(parts, scan, models, 1e-3);
}

// The smallest product (blob-b, 28 mm) pushed against two large caps: its points are under a
// tenth of the cluster, which the split once left as "fringe". RegisterTouching must return all
// three, the blob with its position to 2 mm.
TEST(RegisterTouching, FindsASmallPartBesideLargeOnes) {
  const auto models = simulation::PrepareCatalogue("all");
  const ModelLibrary library(models);
  const int a = ModelIndex(models, "closure-knurled-60"), b = ModelIndex(models, "closure-ribbed-52");
  const int blob = ModelIndex(models, "blob-b");
  const int rest_a = RestOnFace(models[static_cast<size_t>(a)], {0, 0, -1});
  const int rest_b = RestOnFace(models[static_cast<size_t>(b)], {0, 0, -1});
  ASSERT_GE(rest_a, 0);
  ASSERT_GE(rest_b, 0);
  ASSERT_GE(blob, 0);
  // Each part's top-view centre and radius lying at the origin, so that they can be placed
  // 0.5 mm into each other (the sensor's noise closes the gap): a and b side by side, the blob
  // in the notch between them.
  auto footprint = [&](int m, int rest) {
    const datasets::SceneObject o = Lying(models, m, rest, 0, 0, 0);
    const auto& v = models[static_cast<size_t>(m)].model.mesh.vertices;
    Eigen::Vector2d lo(1, 1), hi(-1, -1);
    for (Eigen::Index i = 0; i < v.cols(); ++i) {
      const Eigen::Vector2d q = (o.X_CO * Eigen::Vector3d(v.col(i))).head<2>();
      lo = lo.cwiseMin(q), hi = hi.cwiseMax(q);
    }
    const Eigen::Vector2d centre = 0.5 * (lo + hi);
    double r = 0;
    for (Eigen::Index i = 0; i < v.cols(); ++i)
      r = std::max(r, ((o.X_CO * Eigen::Vector3d(v.col(i))).head<2>() - centre).norm());
    return std::pair{centre, r};
  };
  const auto [ca, ra] = footprint(a, rest_a);
  const auto [cb, rb] = footprint(b, rest_b);
  const auto [cc, rc] = footprint(blob, 0);
  const double overlap = 0.0005;
  const double xa = -(ra - overlap / 2), xb = rb - overlap / 2;
  // The blob's centre on the perpendicular above the contact, at ra + rc - overlap from a's.
  const double d = ra + rc - overlap, yc = std::sqrt(std::max(0.0, d * d - xa * xa));
  const Scan scan = MakeScan(models,
                             {Lying(models, a, rest_a, xa - ca.x(), -ca.y(), 0),
                              Lying(models, b, rest_b, xb - cb.x(), -cb.y(), 0),
                              Lying(models, blob, 0, -cc.x(), yc - cc.y(), 0)},
                             9);
  ASSERT_EQ(scan.clusters.size(), 1u) << "the three should touch";
  const core::Pose& X_blob = scan.scene.objects[2].X_CO;
  int blob_points = 0;
  for (int i = 0; i < scan.clusters[0].size(); ++i)
    blob_points += (scan.clusters[0].points.col(i) - X_blob.translation()).head<2>().norm() < 0.012;
  ASSERT_LT(blob_points, 0.1 * scan.clusters[0].size()) << "the blob should be under a tenth";
  ExpectEveryObjectFound(RegisterTouching(scan.clusters[0], library, scan.observation()), scan,
                         models, 2e-3);
}

/// Model mi in resting pose `rest`, then tilted 0.35 rad (20 degrees) about the cell's x out of
/// it, its lowest sample back on the belt (as if leaning on something).
core::Pose Tilted(const std::vector<geometry::PreparedModel>& models, const ModelLibrary& library,
                  int mi, int rest) {
  core::Pose X = Lying(models, mi, rest, 0.02, -0.01, 0.7).X_CO;
  core::Pose tilt = core::Pose::Identity();
  tilt.linear() = Eigen::AngleAxisd(0.35, Eigen::Vector3d::UnitX()).toRotationMatrix();
  X = tilt * X;
  X.translation().z() -= (X * library.model(mi).samples.positions).row(2).minCoeff();
  return X;
}

// A part tilted out of every resting pose (as if leaning on something), its lowest point on the
// belt, for every resting pose: the FPFH fallback must find it with the right model and its
// centre of mass to 2 mm (measured 0.6-1.7 mm on extrusion-b, 0.1-0.2 mm on the tall cap), or say
// "unknown", never report a wrong model. (The bracket, a thin plate, is not found: few features;
// one rest of it only, the fallback takes seconds a scan.)
TEST(RegisterByFeatures, FindsATiltedPartOrSaysUnknown) {
  const auto models = simulation::PrepareCatalogue("all");
  const ModelLibrary library(models);
  int found = 0;
  for (const std::string name : {"extrusion-b", "closure-tall-head-45", "bracket-t"}) {
    const int mi = ModelIndex(models, name);
    const int rests = name == "bracket-t"
                          ? 1
                          : static_cast<int>(models[static_cast<size_t>(mi)].resting_poses.size());
    for (int rest = 0; rest < rests; ++rest) {
      const core::Pose X = Tilted(models, library, mi, rest);
      const Scan scan = MakeScan(models, {{mi, rest, X}}, 9 + rest);
      ASSERT_EQ(scan.clusters.size(), 1u) << name << " rest " << rest;
      const PriorRegistration r = RegisterByFeatures(scan.clusters[0], library, scan.observation());
      EXPECT_TRUE(r.by_features);
      if (name == "bracket-t" || !r.found) {
        EXPECT_FALSE(r.found && r.model != mi) << name << " rest " << rest << " reported as "
                                               << library.model(r.model).name;
        continue;
      }
      EXPECT_EQ(r.model, mi) << name << " rest " << rest << " reported as "
                             << library.model(r.model).name;
      const Eigen::Vector3d com = models[static_cast<size_t>(mi)].center_of_mass;
      const double error = (r.X_CO * com - X * com).norm();
      std::cout << name << " rest " << rest << ": centre of mass " << 1e3 * error << " mm\n";
      EXPECT_LT(error, 2e-3) << name << " rest " << rest;
      ++found;
    }
  }
  EXPECT_GE(found, 6);  // of 10 rests of extrusion-b and the tall cap
}

// The point pair fallback on the same tilted parts (20 degrees off every resting pose): a model
// reported is the right one, at its pose; most are found. A cluster of a part the library does
// not hold is not reported as one of the others.
TEST(RegisterByPointPairs, FindsATiltedPartOrSaysUnknown) {
  const auto models = simulation::PrepareCatalogue("all");
  const ModelLibrary library(models);
  int found = 0, tried = 0;
  for (const std::string name : {"extrusion-b", "closure-tall-head-45"}) {
    const int mi = ModelIndex(models, name);
    const int rests = static_cast<int>(models[static_cast<size_t>(mi)].resting_poses.size());
    for (int rest = 0; rest < rests; ++rest, ++tried) {
      const core::Pose X = Tilted(models, library, mi, rest);
      const Scan scan = MakeScan(models, {{mi, rest, X}}, 9 + rest);
      ASSERT_EQ(scan.clusters.size(), 1u) << name << " rest " << rest;
      const PriorRegistration r =
          RegisterByPointPairs(scan.clusters[0], library, scan.observation());
      EXPECT_TRUE(r.by_point_pairs);
      if (!r.found) continue;
      EXPECT_EQ(r.model, mi) << name << " rest " << rest << " reported as "
                             << library.model(r.model).name;
      const Eigen::Vector3d com = models[static_cast<size_t>(mi)].center_of_mass;
      EXPECT_LT((r.X_CO * com - X * com).norm(), 2e-3) << name << " rest " << rest;
      found += r.model == mi ? 1 : 0;
    }
  }
  std::cout << "point pairs found " << found << " of " << tried << " tilted rests\n";
  EXPECT_GE(found, tried - 2) << found << " of " << tried;
  // Without the part's model, nothing else is reported in its place.
  std::vector<geometry::PreparedModel> others;
  for (const auto& m : simulation::PrepareCatalogue("all"))
    if (m.model.name != "extrusion-b") others.push_back(m);
  const ModelLibrary without(others);
  const int mi = ModelIndex(models, "extrusion-b");
  core::Pose X = Lying(models, mi, 0, 0.02, -0.01, 0.7).X_CO;
  const Scan scan = MakeScan(models, {{mi, 0, X}}, 9);
  EXPECT_FALSE(RegisterByPointPairs(scan.clusters[0], without, scan.observation()).found);
}

// A part leaning a few degrees (on a neighbour, a seam, a plane fitted with an error), its lowest
// point on the belt: the resting-pose search finds its rest, the bounded tilt refinement takes
// the lean out and reports it. Its centre of mass is right to 1.5 mm and its axis (the object's z,
// the symmetry axis of the round and faceted caps) to 3 degrees; without the refinement
// (max_tilt_deg 0) the axis stays off by the whole lean. The smooth blob's orientation is barely
// observable: only its centre of mass is checked.
TEST(PriorRegistration, TakesALeanOfAFewDegreesOut) {
  const auto models = simulation::PrepareCatalogue("all");
  const ModelLibrary library(models);
  const std::vector<std::string> names{"extrusion-b", "closure-faceted-36", "bracket-t",
                                       "blob-a",      "closure-round-30",   "extrusion-a"};
  auto axis_error_deg = [](const core::Pose& a, const core::Pose& b) {
    const double c = a.linear().col(2).dot(b.linear().col(2));
    return std::acos(std::clamp(c, -1.0, 1.0)) * 180 / std::numbers::pi;
  };
  for (size_t k = 0; k < names.size(); ++k) {
    const std::string& name = names[k];
    const double lean_deg = 4 + 0.5 * static_cast<double>(k % 5);
    const double heading = 0.7 + 1.1 * static_cast<double>(k);  // of the lean's axis, radians
    const int mi = ModelIndex(models, name);
    ASSERT_GE(mi, 0) << name;
    const LibraryModel& lm = library.model(mi);
    core::Pose X = Lying(models, mi, 0, 0.01, -0.01, 0.4).X_CO;
    const Eigen::Vector3d centre = X * lm.samples.positions.rowwise().mean();
    core::Pose lean = core::Pose::Identity();
    lean.linear() = Eigen::AngleAxisd(lean_deg * std::numbers::pi / 180,
                                      Eigen::Vector3d(std::cos(heading), std::sin(heading), 0))
                        .toRotationMatrix();
    lean.translation() = centre - lean.linear() * centre;
    X = lean * X;
    X.translation().z() -= (X * lm.samples.positions).row(2).minCoeff();
    const Scan scan = MakeScan(models, {{mi, 0, X}}, 13);
    ASSERT_EQ(scan.clusters.size(), 1u) << name;
    const Eigen::Vector3d com = models[static_cast<size_t>(mi)].center_of_mass;
    const PriorRegistration r =
        RegisterWithRestingPrior(scan.clusters[0], library, scan.observation());
    ASSERT_TRUE(r.found) << name << ": " << r.reason;
    EXPECT_EQ(r.model, mi) << name;
    EXPECT_LT((r.X_CO * com - X * com).norm(), 1.5e-3) << name;
    if (name == "blob-a") continue;
    EXPECT_NEAR(r.tilt_deg, lean_deg, 2.0) << name;
    EXPECT_LT(axis_error_deg(r.X_CO, X), 3.0) << name;
    PriorRegistrationParams upright;
    upright.max_tilt_deg = 0;
    const PriorRegistration u =
        RegisterWithRestingPrior(scan.clusters[0], library, scan.observation(), upright);
    EXPECT_EQ(u.tilt_deg, 0) << name;
    EXPECT_GT(axis_error_deg(u.X_CO, X), lean_deg - 1.5) << name;
  }
}

// A part propped on a real neighbour (a generated scene, not a lean made up): a part standing
// 2-2.5 mm beside a lying neighbour tips towards it about its bottom edge until it first touches it
// (found on a 1 mm height map of the neighbour) and leans there. Both are found; the propped
// part's tilt is reported to within 2 degrees, its centre of mass to 2 mm and its axis to 3
// degrees; with max_tilt_deg 0 its centre of mass is further off.
TEST(RegisterTouching, FindsAPartProppedOnItsNeighbour) {
  const auto models = simulation::PrepareCatalogue("all");
  const ModelLibrary library(models);
  struct Case {
    std::string part, neighbour;
    double yaw, gap;  ///< m
  };
  for (const Case& c : {Case{"closure-tall-head-45", "extrusion-a", 0.3, 0.0025},
                        Case{"extrusion-b", "extrusion-a", -0.5, 0.002},
                        Case{"closure-faceted-36", "extrusion-b", 2.0, 0.002}}) {
    const int pi = ModelIndex(models, c.part), ni = ModelIndex(models, c.neighbour);
    ASSERT_GE(pi, 0);
    ASSERT_GE(ni, 0);
    const LibraryModel& pm = library.model(pi);
    const LibraryModel& nm = library.model(ni);
    // A cap standing in its tallest resting pose, another part in its first; the neighbour in its
    // lowest.
    auto rest_by_top = [&](int mi, bool tallest) {
      int best = 0;
      double best_top = tallest ? 0 : 1;
      for (size_t r = 0; r < models[static_cast<size_t>(mi)].resting_poses.size(); ++r) {
        const core::Pose X = Lying(models, mi, static_cast<int>(r), 0, 0, 0).X_CO;
        const double top = (X * library.model(mi).samples.positions).row(2).maxCoeff();
        if (tallest ? top > best_top : top < best_top) best_top = top, best = static_cast<int>(r);
      }
      return best;
    };
    const int part_rest = c.part.rfind("closure", 0) == 0 ? rest_by_top(pi, true) : 0, low = rest_by_top(ni, false);
    const core::Pose X_p = Lying(models, pi, part_rest, 0, 0, c.yaw).X_CO;
    const core::Points3 p0 = X_p * pm.samples.positions;
    core::Pose X_n = Lying(models, ni, low, 0, 0, 0.2).X_CO;
    core::Points3 n0 = X_n * nm.samples.positions;
    // The neighbour `gap` from the part's +x side, centred on it in y.
    const double dx = p0.row(0).maxCoeff() + c.gap - n0.row(0).minCoeff();
    const double dy = p0.row(1).mean() - n0.row(1).mean();
    X_n.translation() += Eigen::Vector3d(dx, dy, 0);
    n0 = X_n * nm.samples.positions;
    std::map<std::pair<int, int>, double> top;  // the neighbour's height map
    auto cell = [](const Eigen::Vector3d& q) {
      return std::make_pair(static_cast<int>(std::floor(q.x() / 1e-3)),
                            static_cast<int>(std::floor(q.y() / 1e-3)));
    };
    for (Eigen::Index i = 0; i < n0.cols(); ++i) {
      double& t = top[cell(n0.col(i))];
      t = std::max(t, n0(2, i));
    }
    // Tipping about the bottom's +x edge, the last tilt before the part meets the neighbour.
    const Eigen::Vector3d hinge(p0.row(0).maxCoeff(), 0, 0);
    double tilt_deg = 0;
    core::Pose X_propped = X_p;
    for (double t = 0.05; t <= 12; t += 0.05) {
      core::Pose turn = core::Pose::Identity();
      turn.linear() =
          Eigen::AngleAxisd(t * std::numbers::pi / 180, Eigen::Vector3d::UnitY()).toRotationMatrix();
      turn.translation() = hinge - turn.linear() * hinge;
      const core::Points3 q = turn * p0;
      bool touches = false;
      for (Eigen::Index i = 0; i < q.cols() && !touches; ++i) {
        const auto it = top.find(cell(q.col(i)));
        touches = it != top.end() && q(2, i) < it->second;
      }
      if (touches) break;
      tilt_deg = t, X_propped = turn * X_p;
    }
    ASSERT_GT(tilt_deg, 2) << c.part << " against " << c.neighbour;
    ASSERT_LT(tilt_deg, 8) << c.part << " against " << c.neighbour << ": does not reach it";
    X_propped.translation().z() -= (X_propped * pm.samples.positions).row(2).minCoeff();
    const Scan scan = MakeScan(models, {{pi, part_rest, X_propped}, {ni, low, X_n}}, 17);
    ASSERT_FALSE(scan.clusters.empty());
    std::vector<PriorRegistration> results, upright_results;
    PriorRegistrationParams upright;
    upright.max_tilt_deg = 0;
    for (const perception::Cloud& cluster : scan.clusters) {
      for (auto& r : RegisterTouching(cluster, library, scan.observation())) results.push_back(r);
      for (auto& r : RegisterTouching(cluster, library, scan.observation(), upright))
        upright_results.push_back(r);
    }
    const Eigen::Vector3d com = models[static_cast<size_t>(pi)].center_of_mass;
    auto find = [&](const std::vector<PriorRegistration>& rs, int model) -> const PriorRegistration* {
      for (const auto& r : rs)
        if (r.found && r.model == model) return &r;
      return nullptr;
    };
    const PriorRegistration* part = find(results, pi);
    ASSERT_NE(part, nullptr) << c.part << " propped at " << tilt_deg << " degrees not found";
    EXPECT_NE(find(results, ni), nullptr) << c.neighbour << " under " << c.part << " not found";
    const double com_error = (part->X_CO * com - X_propped * com).norm();
    // The object's z (the caps' symmetry axis).
    const double axis_error =
        std::acos(std::clamp(part->X_CO.linear().col(2).dot(X_propped.linear().col(2)), -1.0, 1.0)) *
        180 / std::numbers::pi;
    std::cout << c.part << " against " << c.neighbour << ": propped " << tilt_deg << " deg, reported "
              << part->tilt_deg << " deg, centre of mass " << 1e3 * com_error << " mm, axis "
              << axis_error << " deg\n";
    EXPECT_NEAR(part->tilt_deg, tilt_deg, 2.0) << c.part;
    EXPECT_LT(com_error, 2e-3) << c.part;
    EXPECT_LT(axis_error, 3.0) << c.part;
    const PriorRegistration* flat = find(upright_results, pi);
    if (flat) {
      EXPECT_GT((flat->X_CO * com - X_propped * com).norm(), com_error) << c.part;
    }
  }
}

// A deadline already past: nothing is searched, the result says the budget cut it (the anytime
// contract localize relies on: a cluster reached late costs nothing).
TEST(RegisterTouching, APastDeadlineCutsTheSearchAtOnce) {
  const auto models = simulation::PrepareCatalogue("closures");
  const ModelLibrary library(models);
  const int mi = ModelIndex(models, "closure-round-30");
  const Scan scan = MakeScan(models, {Lying(models, mi, 0, 0, 0, 0)}, 8);
  ASSERT_EQ(scan.clusters.size(), 1u);
  PriorRegistrationParams late;
  late.deadline = core::Clock::now() - std::chrono::milliseconds(1);
  const std::vector<PriorRegistration> cut =
      RegisterTouching(scan.clusters[0], library, scan.observation(), late);
  ASSERT_EQ(cut.size(), 1u);
  EXPECT_FALSE(cut[0].found);
  EXPECT_TRUE(cut[0].budget_cut);
  EXPECT_EQ(cut[0].times.search + cut[0].times.icp + cut[0].times.verify, 0);
  const std::vector<PriorRegistration> in_time =
      RegisterTouching(scan.clusters[0], library, scan.observation());
  ASSERT_EQ(in_time.size(), 1u);
  EXPECT_TRUE(in_time[0].found && in_time[0].model == mi && !in_time[0].budget_cut);
}

// A tall part standing 12 mm lower than the measured plane (beyond the edge of a board the plane
// was fitted to: the plane hides its foot, as in the ycbv-629 frame): no pose on the plane fits,
// the search with the part sunk finds it, centre to 3 mm; max_sink 0 does not find it.
TEST(RegisterTouching, FindsAPartStandingLowerThanThePlane) {
  std::vector<geometry::PreparedModel> models;
  models.push_back(geometry::PrepareModel({"tall-box", geometry::MakeBox({0.07, 0.05, 0.12}), {}}));
  models.push_back(geometry::PrepareModel({"can", geometry::MakeCylinder(0.03, 0.1), {}}));
  const ModelLibrary library(models);
  int standing = -1;
  for (size_t r = 0; r < models[0].resting_poses.size(); ++r) {
    const core::Pose X = Lying(models, 0, static_cast<int>(r), 0, 0, 0).X_CO;
    if ((X * library.model(0).samples.positions).row(2).maxCoeff() > 0.11) standing = static_cast<int>(r);
  }
  ASSERT_GE(standing, 0);
  datasets::SceneObject box = Lying(models, 0, standing, 0.005, 0.01, 0.5);
  box.X_CO.translation().z() -= 0.012;
  const Scan scan = MakeScan(models, {box}, 8);
  ASSERT_EQ(scan.clusters.size(), 1u);
  const std::vector<PriorRegistration> found =
      RegisterTouching(scan.clusters[0], library, scan.observation());
  ASSERT_EQ(found.size(), 1u);
  ASSERT_TRUE(found[0].found) << found[0].reason;
  EXPECT_EQ(found[0].model, 0);
  const Eigen::Vector3d centre = library.model(0).samples.positions.rowwise().mean();
  const Eigen::Vector3d error = found[0].X_CO * centre - box.X_CO * centre;
  std::cout << "sunk box: centre off by " << 1e3 * error.transpose() << " mm\n";
  EXPECT_LT(error.norm(), 3e-3);
  PriorRegistrationParams on_plane;
  on_plane.max_sink = 0;
  const std::vector<PriorRegistration> plane_only =
      RegisterTouching(scan.clusters[0], library, scan.observation(), on_plane);
  EXPECT_FALSE(plane_only[0].found && (plane_only[0].X_CO * centre - box.X_CO * centre).norm() < 3e-3);
}

}  // namespace
}  // namespace stablegrasp::registration
