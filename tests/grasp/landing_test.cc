// Where fingertips land, against analytic contacts: a face (the sphere stops a radius above it),
// a sphere (centres a sum of radii apart), an edge (the patch's normal between the two faces), and
// what gets in the way (belt, a neighbour, a solid at the start, the path above). Then whole
// grasps: holding at the pose they were planned on, and failing where they must (fingers that
// miss, a centre of mass outside the landed support polygon).

#include "grasp/landing.h"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "core/error.h"
#include "simulation/products.h"
#include "geometry/primitives.h"

namespace stablegrasp::grasp {
namespace {

constexpr double kS = 0.04;  // m, the test cube's edge

core::Pose At(double x, double y, double z) {
  core::Pose X = core::Pose::Identity();
  X.translation() = Eigen::Vector3d(x, y, z);
  return X;
}

double AngleDeg(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return std::acos(std::clamp(a.normalized().dot(b.normalized()), -1.0, 1.0)) * 180 /
         std::numbers::pi;
}

/// A belt (geometry 0, top at z = 0) and a cube standing on it at (x, y) (geometry 1).
struct CubeScene {
  geometry::Raycaster caster;
  HoldingScene scene;
  explicit CubeScene(double x = 0, double y = 0, bool commit = true) {
    scene.access.scene = &caster;
    scene.access.belt_geometries.push_back(
        caster.Add(geometry::MakeBox({1.0, 1.0, 0.01}), At(0, 0, -0.005)));
    caster.Add(geometry::MakeBox({kS, kS, kS}), At(x, y, kS / 2));
    scene.center_of_mass = {std::nullopt, Eigen::Vector3d(x, y, kS / 2)};
    if (commit) caster.Commit();
  }
};

core::SurfaceNodes One(const Eigen::Vector3d& p, const Eigen::Vector3d& n) {
  core::SurfaceNodes s;
  s.positions = p;
  s.normals = n.normalized();
  return s;
}

TEST(Landing, OnAFaceStopsWhereTheSphereMeetsIt) {
  CubeScene cell;
  const LandingParams lp;
  // Planned 2 mm above the true top face: the fingertip goes 2 mm further.
  const core::SurfaceNodes planned = One({0.005, 0.003, kS + 0.002}, {0, 0, 1});
  const auto f = LandFingertips(cell.scene.access, planned, Eigen::Vector3d(0, 0, 1), lp);
  ASSERT_EQ(f.size(), 1u);
  EXPECT_EQ(ToString(f[0].outcome), "touched");
  EXPECT_EQ(f[0].geometry, 1);
  EXPECT_NEAR(f[0].centre.z(), kS + lp.radius, 2e-5);
  EXPECT_NEAR(f[0].contact.z(), kS, 2e-5);
  EXPECT_NEAR(f[0].contact.x(), 0.005, 3e-4);
  EXPECT_NEAR(f[0].shortfall, -0.002, 2e-5);
  EXPECT_LT(AngleDeg(f[0].normal, {0, 0, 1}), 0.5);
  EXPECT_GT(f[0].patch_rays, 10);
}

TEST(Landing, OnASphereMatchesTheAnalyticContact) {
  const double R = 0.02;
  const Eigen::Vector3d O(0, 0, 0.03);
  geometry::Raycaster caster;
  AccessScene access{&caster, {}, 0.0};
  caster.Add(geometry::MakeIcosphere(R, 5), At(O.x(), O.y(), O.z()));
  caster.Commit();
  const LandingParams lp;
  // Lines of approach offset from the centre, straight down and tilted; the planned contact is a
  // point on the line well outside the sphere, so the fingertip travels to the surface.
  struct Case {
    Eigen::Vector3d free_path;
    double offset;
  };
  for (const Case& c : {Case{{0, 0, 1}, 0.0}, Case{{0, 0, 1}, 0.012},
                        Case{Eigen::Vector3d(1, 0, 2).normalized(), 0.008},
                        Case{Eigen::Vector3d(0, 1, 1).normalized(), 0.015}}) {
    const Eigen::Vector3d d = c.free_path;
    const Eigen::Vector3d side = d.cross(Eigen::Vector3d(1, 1, 0)).normalized();
    // The fingertip's centre moves on the line O + offset * side + s * d.
    const Eigen::Vector3d on_line = O + c.offset * side;
    const double s_true = std::sqrt(std::pow(R + lp.radius, 2) - c.offset * c.offset);
    const Eigen::Vector3d centre_true = on_line + s_true * d;
    const Eigen::Vector3d normal_true = (centre_true - O).normalized();
    // Planned 3 mm short of the truth (the contact believed higher up the line).
    const Eigen::Vector3d planned_centre = on_line + (s_true + 0.003) * d;
    const core::SurfaceNodes planned = One(planned_centre - lp.radius * d, d);
    const auto f = LandFingertips(access, planned, d, lp);
    ASSERT_EQ(ToString(f[0].outcome), "touched") << c.offset;
    EXPECT_LT((f[0].centre - centre_true).norm(), 6e-5) << c.offset;
    EXPECT_LT((f[0].contact - (O + R * normal_true)).norm(), 2.5e-4) << c.offset;
    EXPECT_LT(AngleDeg(f[0].normal, normal_true), 1.0) << c.offset;
    EXPECT_NEAR(f[0].shortfall, -0.003, 6e-5) << c.offset;
  }
}

TEST(Landing, OnAnEdgeTheNormalIsThePatchsMeanNotAFace) {
  CubeScene cell;
  const LandingParams lp;
  // Coming in at 45 degrees onto the cube's top +x edge.
  const Eigen::Vector3d d = Eigen::Vector3d(1, 0, 1).normalized();
  const Eigen::Vector3d edge(kS / 2, 0.004, kS);
  const auto f = LandFingertips(cell.scene.access, One(edge, d), d, lp);
  ASSERT_EQ(ToString(f[0].outcome), "touched");
  EXPECT_LT((f[0].contact - edge).norm(), 2e-4);
  EXPECT_LT((f[0].centre - (edge + lp.radius * d)).norm(), 3e-5);
  EXPECT_LT(AngleDeg(f[0].normal, d), 6.0);
  EXPECT_GT(AngleDeg(f[0].normal, {0, 0, 1}), 39.0);
  EXPECT_GT(AngleDeg(f[0].normal, {1, 0, 0}), 39.0);
}

TEST(Landing, ReportsWhatIsInTheWay) {
  const LandingParams lp;
  const Eigen::Vector3d up(0, 0, 1);
  {  // Beside the cube: low enough to reach the belt, or high enough to miss everything.
    CubeScene cell;
    EXPECT_EQ(ToString(LandFingertips(cell.scene.access, One({0.04, 0, 0.005}, up), up, lp)[0]
                           .outcome),
              "blocked_by_belt");
    EXPECT_EQ(ToString(LandFingertips(cell.scene.access, One({0.04, 0, 0.02}, up), up, lp)[0]
                           .outcome),
              "missed");
  }
  {  // A block above the top face: between start and contact, or around the start.
    CubeScene between(0, 0, false);
    const int block = between.caster.Add(geometry::MakeBox({0.02, 0.02, 0.01}), At(0, 0, kS + 0.025));
    between.caster.Commit();
    const auto f = LandFingertips(between.scene.access, One({0, 0, kS}, up), up, lp);
    EXPECT_EQ(ToString(f[0].outcome), "touched");
    EXPECT_EQ(f[0].geometry, block);
    CubeScene around(0, 0, false);
    const int start_block =
        around.caster.Add(geometry::MakeBox({0.02, 0.02, 0.02}), At(0, 0, kS + 0.044));
    around.caster.Commit();
    const auto g = LandFingertips(around.scene.access, One({0, 0, kS}, up), up, lp);
    EXPECT_EQ(ToString(g[0].outcome), "starts_inside");
    EXPECT_EQ(g[0].geometry, start_block);
  }
  {  // Planned 15 mm too low: it lands early, and the finger above it must be free too.
    CubeScene cell(0, 0, false);
    const double start_z = kS - 0.015 + lp.radius + lp.approach_distance;
    const int block =
        cell.caster.Add(geometry::MakeBox({0.02, 0.02, 0.01}), At(0, 0, start_z + 0.011));
    cell.caster.Commit();
    const auto f = LandFingertips(cell.scene.access, One({0, 0, kS - 0.015}, up), up, lp);
    EXPECT_EQ(ToString(f[0].outcome), "path_blocked");
    EXPECT_EQ(f[0].geometry, block);
    EXPECT_NEAR(f[0].shortfall, 0.015, 3e-5);
    CubeScene free;
    EXPECT_EQ(ToString(LandFingertips(free.scene.access, One({0, 0, kS - 0.015}, up), up, lp)[0]
                           .outcome),
              "touched");
  }
}

/// Three contacts on the cube at the origin: one on +x, two on -x, at different heights.
core::SurfaceNodes ThreeOnTheSides() {
  core::SurfaceNodes c;
  c.positions.resize(3, 3);
  c.normals.resize(3, 3);
  c.positions << kS / 2, -kS / 2, -kS / 2, 0, 0.01, -0.01, 0.02, 0.015, 0.025;
  c.normals << 1, -1, -1, 0, 0, 0, 0, 0, 0;
  return c;
}

TEST(GraspHolds, WhereItWasPlannedAndNotWhereTheFingersMiss) {
  const core::SurfaceNodes planned = ThreeOnTheSides();
  GraspProblem problem;
  problem.nodes = planned;
  problem.center_of_mass = {0, 0, kS / 2};
  problem.mu = 0.4;
  const ContactQuality at_plan = EvaluateContacts(problem, {0, 1, 2});
  ASSERT_TRUE(at_plan.force_closure);
  ASSERT_GT(at_plan.ssm, 0);
  HoldParams hp;
  hp.mu = problem.mu;
  {
    CubeScene truth;
    const HoldCheck h = CheckGraspHolds(truth.scene, planned, planned.normals, at_plan.ssm, hp);
    EXPECT_TRUE(h.holds) << h.reason;
    EXPECT_TRUE(h.accessible);
    EXPECT_TRUE(h.landed);
    EXPECT_EQ(h.object, 1);
    EXPECT_NEAR(h.ssm_kept, 1.0, 0.02);
    EXPECT_NEAR(h.quality.hull.epsilon, at_plan.hull.epsilon, 0.05 * at_plan.hull.epsilon);
  }
  {  // Shifted 6 mm along x: the fingers still land on the faces and it still holds.
    CubeScene truth(0.006, 0);
    const HoldCheck h = CheckGraspHolds(truth.scene, planned, planned.normals, at_plan.ssm, hp);
    EXPECT_TRUE(h.holds) << h.reason;
    EXPECT_NEAR(h.fingers[0].shortfall, 0.006, 3e-5);  // its face came nearer
    EXPECT_NEAR(h.fingers[1].shortfall, -0.006, 3e-5);
  }
  {  // Shifted 25 mm along y: two fingers pass beside it.
    CubeScene truth(0, 0.025);
    const HoldCheck h = CheckGraspHolds(truth.scene, planned, planned.normals, at_plan.ssm, hp);
    EXPECT_FALSE(h.holds);
    EXPECT_FALSE(h.landed);
    EXPECT_EQ(ToString(h.fingers[2].outcome), "missed");
    EXPECT_NE(h.reason.find("touched nothing"), std::string::npos) << h.reason;
  }
  {  // Shifted 12 mm along y: all land, but the centre of mass is outside their triangle.
    CubeScene truth(0, 0.012);
    const HoldCheck h = CheckGraspHolds(truth.scene, planned, planned.normals, at_plan.ssm, hp);
    EXPECT_FALSE(h.holds);
    EXPECT_TRUE(h.landed);
    EXPECT_LT(h.quality.ssm, 0);
  }
  {  // A neighbour standing where the +x finger comes in from.
    CubeScene truth(0, 0, false);
    truth.caster.Add(geometry::MakeBox({0.02, 0.04, 0.04}), At(kS / 2 + 0.03, 0, 0.02));
    truth.scene.center_of_mass.push_back(Eigen::Vector3d(kS / 2 + 0.03, 0, 0.02));
    truth.caster.Commit();
    const HoldCheck h = CheckGraspHolds(truth.scene, planned, planned.normals, at_plan.ssm, hp);
    EXPECT_FALSE(h.holds);
    EXPECT_FALSE(h.accessible);
    EXPECT_NE(h.reason.find("finger 0"), std::string::npos) << h.reason;
  }
}

TEST(GraspHolds, RejectsTooFewContacts) {
  CubeScene truth;
  const core::SurfaceNodes two = One({kS / 2, 0, 0.02}, {1, 0, 0});
  EXPECT_THROW(CheckGraspHolds(truth.scene, two, two.normals, 0.01), core::InputError);
}

}  // namespace
}  // namespace stablegrasp::grasp
