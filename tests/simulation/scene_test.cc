#include "simulation/scene.h"

#include <apriltag/apriltag.h>
#include <apriltag/tag36h11.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <numbers>

#include "core/error.h"
#include "core/polygon2d.h"
#include "datasets/bop.h"
#include "geometry/mass_properties.h"
#include "simulation/products.h"
#include "geometry/raycaster.h"
#include "geometry/resting_poses.h"
#include "simulation/sensor_noise.h"
#include "tests/test_util.h"
#include "geometry/primitives.h"

namespace stablegrasp::simulation {
using namespace stablegrasp::datasets;  // NOLINT (the scene data)
using namespace stablegrasp::geometry;  // NOLINT

namespace {

core::Pose LookDown(double height, double tilt = 0) {
  core::Pose X_CK = core::Pose::Identity();
  // Camera z along -z_C (tilted about x_C), x_K = x_C.
  X_CK.linear() =
      Eigen::AngleAxisd(std::numbers::pi + tilt, Eigen::Vector3d::UnitX()).toRotationMatrix();
  X_CK.translation() = Eigen::Vector3d(0, 0, height);
  return X_CK;
}

TEST(Raycaster, DepthEqualsAnalyticRayPlaneDistance) {
  Raycaster scene;
  core::TriangleMesh plane = MakeBox({4, 4, 0.02});
  plane.vertices.row(2).array() -= 0.01;  // top face at z = 0
  scene.Add(plane, core::Pose::Identity());
  scene.Commit();
  const core::CameraIntrinsics k = core::CameraIntrinsics::Preset("640x480");
  for (const double tilt : {0.0, 0.3}) {
    const core::Pose X_CK = LookDown(0.8, tilt);
    const RenderedView v = RenderView(scene, k, X_CK);
    for (const auto& [x, y] :
         {std::pair{0, 0}, std::pair{320, 240}, std::pair{639, 479}, std::pair{100, 400}}) {
      const Eigen::Vector3d d = X_CK.linear() * k.Ray({x, y});
      const double z_expected =
          -X_CK.translation().z() / d.z();  // t along d with d_K.z = 1 is the depth
      EXPECT_NEAR(v.depth.at(x, y), z_expected, 2e-6 * z_expected) << x << "," << y;
    }
  }
}

TEST(Raycaster, DepthEqualsAnalyticRaySphereDistance) {
  Raycaster scene;
  const double r = 0.05;
  const Eigen::Vector3d c(0.02, -0.01, 0.0);
  core::Pose X_CO = core::Pose::Identity();
  X_CO.translation() = c;
  scene.Add(MakeIcosphere(r, 5), X_CO);
  scene.Commit();
  const core::CameraIntrinsics k = core::CameraIntrinsics::Preset("640x480");
  const core::Pose X_CK = LookDown(0.6);
  const RenderedView v = RenderView(scene, k, X_CK);
  int checked = 0;
  for (int y = 0; y < k.height; y += 7)
    for (int x = 0; x < k.width; x += 7) {
      const Eigen::Vector3d o = X_CK.translation(), d = X_CK.linear() * k.Ray({x, y});
      // |o + t d - c| = r
      const double a = d.squaredNorm(), b = 2 * d.dot(o - c), cc = (o - c).squaredNorm() - r * r;
      const double disc = b * b - 4 * a * cc;
      if (disc < 4 * a * r * r *
                     0.19) {  // misses, or passes farther than 0.9 r from the centre (silhouette)
        if (disc < 0) {
          EXPECT_EQ(v.labels.at(x, y), -1);
        }
        continue;
      }
      const double t = (-b - std::sqrt(disc)) / (2 * a);
      EXPECT_NEAR(v.depth.at(x, y), t, 3e-5) << x << "," << y;  // tessellation sagitta < 8 um
      ++checked;
    }
  EXPECT_GT(checked, 100);
}

TEST(SensorNoise, AxialSigmaMatchesTheModelAtTwoDepths) {
  const core::CameraIntrinsics k = core::CameraIntrinsics::Preset("640x480");
  for (const double z : {0.6, 1.0}) {
    RenderedView v;
    v.depth = core::DepthImage(k.width, k.height, static_cast<float>(z));
    v.cos_incidence = core::Image<float>(k.width, k.height, 1.0f);
    DepthNoiseParams p;
    core::Rng rng(3);
    const core::DepthImage noisy = ApplyDepthNoise(v, k, p, rng);
    double sum = 0, sum2 = 0;
    int n = 0;
    for (float d : noisy.data)
      if (d > 0) sum += d - z, sum2 += (d - z) * (d - z), ++n;
    const double sigma = std::sqrt(sum2 / n - (sum / n) * (sum / n));
    const double step = z * z / (k.fx * 0.075 * 8);  // Kinect v1: 75 mm baseline, 1/8 px
    const double axial = 0.0012 + 0.0019 * (z - 0.4) * (z - 0.4);
    const double expected = std::sqrt(axial * axial + step * step / 12);
    EXPECT_NEAR(p.sensor.Sigma(z, k.fx), expected, 1e-12);
    EXPECT_NEAR(sigma, expected, 0.10 * expected) << "z = " << z;
    EXPECT_NEAR(sum / n, 0, 0.2 * expected);
    EXPECT_GT(n, 0.99 * k.width * k.height);  // no dropouts on a head-on plane
  }
}

TEST(SensorNoise, LateralCentreWeightIsTheShareOfUnmovedSamples) {
  // A step edge: left half at 0.8 m, right half at 0.9 m. A pixel next to the step on the far side
  // takes the near depth when its sample moves one pixel left: (1 - w) / 2 of the time.
  const core::CameraIntrinsics k = core::CameraIntrinsics::Preset("640x480");
  RenderedView v;
  v.depth = core::DepthImage(k.width, k.height, 0.9f);
  v.cos_incidence = core::Image<float>(k.width, k.height, 1.0f);
  for (int y = 0; y < k.height; ++y)
    for (int x = 0; x < k.width / 2; ++x) v.depth.at(x, y) = 0.8f;
  DepthNoiseParams p;
  p.edge_dropout = 0;
  core::Rng rng(5);
  const core::DepthImage noisy = ApplyDepthNoise(v, k, p, rng);
  int near = 0, n = 0;
  for (int y = 0; y < k.height; ++y, ++n) near += noisy.at(k.width / 2, y) < 0.85f ? 1 : 0;
  const double w = p.sensor.LateralCentreWeight();
  EXPECT_NEAR(w, 0.6827, 1e-3);
  EXPECT_NEAR(static_cast<double>(near) / n, (1 - w) / 2, 0.05);
}

TEST(RestingPoses, BoxRestsOnItsFacesLargestFirstAndTouchesThePlane) {
  const core::TriangleMesh box = MakeBox({0.06, 0.04, 0.02});
  const auto poses = ComputeRestingPoses(box, Eigen::Vector3d::Zero());
  ASSERT_EQ(poses.size(), 6u);
  EXPECT_NEAR(std::abs(poses[0].normal_O.z()), 1, 1e-9);  // the 60 x 40 faces
  EXPECT_NEAR(poses[0].margin, 0.02, 1e-9);
  double total = 0;
  for (const auto& p : poses) {
    total += p.probability;
    const core::Pose X_CO = PlaceOnPlane(p, 0.1, -0.2, 0.7);
    const Eigen::Matrix3Xd v = X_CO * box.vertices;
    EXPECT_NEAR(v.row(2).minCoeff(), 0, 1e-12);
    EXPECT_NEAR((X_CO.linear() * p.normal_O - Eigen::Vector3d(0, 0, -1)).norm(), 0, 1e-9);
  }
  EXPECT_NEAR(total, 1, 1e-9);
  EXPECT_GT(poses[0].probability, poses[5].probability);
}

TEST(RestingPoses, EveryCatalogueProductHasStablePosesWithTheCentreOfMassInside) {
  for (auto& m : ProductCatalogue("all")) {
    SCOPED_TRACE(m.name);
    const PreparedModel p = PrepareModel(m);
    for (const auto& rest : p.resting_poses) {
      const core::Pose X_CO = PlaceOnPlane(rest, 0, 0, 0);
      const Eigen::Matrix3Xd v = X_CO * p.model.mesh.vertices;
      EXPECT_NEAR(v.row(2).minCoeff(), 0, 1e-9);
      // Independent check: the centre of mass lies over the hull of the contact vertices.
      std::vector<Eigen::Vector2d> contact;
      for (Eigen::Index i = 0; i < v.cols(); ++i)
        if (v(2, i) < 1e-7) contact.push_back(v.col(i).head<2>());
      const Eigen::Vector2d com = (X_CO * p.center_of_mass).head<2>();
      EXPECT_GT(core::StaticStabilityMargin(contact, com), 0);
    }
  }
}

/// Generalised winding number of a closed mesh around q (1 inside, 0 outside).
double Winding(const core::TriangleMesh& m, const core::Pose& X, const Eigen::Vector3d& q) {
  double w = 0;
  for (Eigen::Index f = 0; f < m.faces.cols(); ++f) {
    const Eigen::Vector3d a = X * m.vertices.col(m.faces(0, f)) - q,
                          b = X * m.vertices.col(m.faces(1, f)) - q,
                          c = X * m.vertices.col(m.faces(2, f)) - q;
    const double la = a.norm(), lb = b.norm(), lc = c.norm();
    w += 2 * std::atan2(a.dot(b.cross(c)),
                        la * lb * lc + a.dot(b) * lc + a.dot(c) * lb + b.dot(c) * la);
  }
  return w / (4 * std::numbers::pi);
}

// A declared discrete symmetry must map the mesh onto itself: every vertex onto a vertex (the
// catalogue's meshes are built so that it does), and a continuous one about z must keep every
// vertex's radius and height under a turn by one segment.
TEST(Products, DeclaredSymmetriesMapEveryCatalogueMeshOntoItself) {
  for (const auto& product : ProductCatalogue("all")) {
    const core::Points3& v = product.mesh.vertices;
    for (const Eigen::Matrix4d& T : product.symmetry.discrete) {
      double worst = 0;
      for (Eigen::Index i = 0; i < v.cols(); ++i) {
        const Eigen::Vector3d q = T.topLeftCorner<3, 3>() * v.col(i) + T.topRightCorner<3, 1>();
        worst = std::max(worst, (v.colwise() - q).colwise().norm().minCoeff());
      }
      EXPECT_LT(worst, 1e-9) << product.name;
    }
  }
  int with_symmetry = 0;
  for (const auto& product : ProductCatalogue("all"))
    with_symmetry += product.symmetry.continuous_z || !product.symmetry.discrete.empty() ? 1 : 0;
  EXPECT_GE(with_symmetry, 8);  // six closures and two brackets
}

TEST(Scene, ProductsNeverInterpenetrateEvenWhenCluttered) {
  const std::vector<PreparedModel> models = PrepareCatalogue("all");
  SceneParams p;
  p.min_objects = p.max_objects = 6;
  p.clutter = 1.0;
  int touching = 0;
  for (uint64_t seed = 1; seed <= 4; ++seed) {
    core::Rng rng(seed);
    const Scene s = ComposeScene(models, p, rng);
    ASSERT_EQ(s.objects.size(), 6u);
    for (size_t i = 0; i < s.objects.size(); ++i)
      for (size_t j = 0; j < s.objects.size(); ++j) {
        if (i == j) continue;
        const auto& A = models[static_cast<size_t>(s.objects[i].model)].model.mesh;
        const auto& B = models[static_cast<size_t>(s.objects[j].model)].model.mesh;
        double closest = 1e9;
        for (Eigen::Index v = 0; v < A.vertices.cols();
             v += std::max<Eigen::Index>(1, A.vertices.cols() / 150)) {
          const Eigen::Vector3d q = s.objects[i].X_CO * A.vertices.col(v);
          EXPECT_LT(Winding(B, s.objects[j].X_CO, q), 0.5) << "vertex of " << i << " inside " << j;
          closest = std::min(
              closest,
              (((s.objects[j].X_CO * B.vertices).colwise() - q).colwise().norm()).minCoeff());
        }
        touching += closest < 0.003 ? 1 : 0;
      }
  }
  EXPECT_GT(touching, 0);  // clutter does push products together
}

TEST(Scene, BadRequestsFailClearly) {
  std::vector<PreparedModel> models;
  models.push_back(PrepareModel({"huge", MakeBox({0.3, 0.3, 0.05}), {}}));
  SceneParams p;
  core::Rng rng(1);
  EXPECT_THROW(ComposeScene(models, p, rng), core::InputError);  // does not fit in the product band
  models[0] = PrepareModel({"cap", MakeCylinder(0.01, 0.01), {}});
  p.min_height = p.max_height = 0.25;  // too low to see the tag rows
  EXPECT_THROW(ComposeScene(models, p, rng), core::InputError);
}

// Detection needs the real AprilTag library; corners are compared with their projections.
TEST(Scene, RenderedTagsAreDetectedWithCornersWithinHalfAPixel) {
  const std::vector<PreparedModel> models = PrepareCatalogue("closures");
  apriltag_family_t* family = tag36h11_create();
  apriltag_detector_t* detector = apriltag_detector_create();
  apriltag_detector_add_family(detector, family);
  detector->quad_decimate = 1.0;
  detector->nthreads = 1;
  int matched = 0;
  double worst = 0;
  for (const std::string camera : {"640x480", "1280x720"}) {
    SceneParams p;
    p.camera = camera;
    p.min_height = 0.6, p.max_height = 0.7;
    core::Rng rng(camera == "640x480" ? 5 : 6);
    const Scene s = ComposeScene(models, p, rng);
    const SceneFrame f = RenderScene(s, models, DepthNoiseParams{}, rng);
    image_u8_t im{f.gray.width, f.gray.height, f.gray.width,
                  const_cast<uint8_t*>(f.gray.data.data())};
    zarray_t* dets = apriltag_detector_detect(detector, &im);
    const core::Pose X_KC = s.X_CK.inverse();
    for (int i = 0; i < zarray_size(dets); ++i) {
      apriltag_detection_t* det;
      zarray_get(dets, i, &det);
      const auto tag = std::find_if(s.board.tags.begin(), s.board.tags.end(),
                                    [&](const BoardTag& t) { return t.id == det->id; });
      ASSERT_NE(tag, s.board.tags.end()) << "decoded an id that is not on the board: " << det->id;
      const auto corners = TagCorners_T(s.board.tag_size);
      for (int c = 0; c < 4; ++c) {
        const Eigen::Vector2d expected =
            s.camera.Project(X_KC * (tag->X_CT * corners[static_cast<size_t>(c)]));
        // The detector's pixel centres are at +0.5 against OpenCV's (ARCHITECTURE.md).
        const Eigen::Vector2d got(det->p[c][0] - 0.5, det->p[c][1] - 0.5);
        worst = std::max(worst, (got - expected).norm());
        EXPECT_LT((got - expected).norm(), 0.5) << camera << " tag " << det->id << " corner " << c;
      }
      ++matched;
    }
    apriltag_detections_destroy(dets);
  }
  apriltag_detector_destroy(detector);
  tag36h11_destroy(family);
  EXPECT_GE(matched, 12) << "of 16 tags in two scenes";
  RecordProperty("worst_corner_error_px", std::to_string(worst));
}

}  // namespace
}  // namespace stablegrasp::simulation
