#include "simulation/pile.h"

#include <btBulletDynamicsCommon.h>
#include <LinearMath/btConvexHullComputer.h>

#include <Eigen/Eigenvalues>
#include <cmath>
#include <memory>
#include <numbers>
#include <sstream>
#include <unordered_map>

#include "core/error.h"
#include "core/point_grid.h"
#include "geometry/mass_properties.h"
#include "geometry/primitives.h"
#include "geometry/raycaster.h"

namespace stablegrasp::simulation {
namespace {

/// m, Bullet's collision margin on every shape (a convex hull is shrunk by it, so hull and margin
/// together are the product's surface).
constexpr double kMargin = 0.0003;
/// m, the grid a collision hull's vertices are thinned on.
constexpr double kHullCell = 0.002;
/// m, the voxels a non-convex product's collision boxes are made of (finer in a thin product).
constexpr double kVoxel = 0.002;
/// Bullet's rolling and spinning friction (a length): a round cap on its side comes to rest.
constexpr double kRollingFriction = 0.01;
constexpr int kSolverIterations = 40;

btVector3 Bt(const Eigen::Vector3d& v) { return {v.x(), v.y(), v.z()}; }
Eigen::Vector3d Ei(const btVector3& v) { return {v.x(), v.y(), v.z()}; }

core::Pose PoseOf(const btTransform& t) {
  core::Pose X = core::Pose::Identity();
  const btMatrix3x3& R = t.getBasis();
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) X.linear()(r, c) = R[r][c];
  X.translation() = Ei(t.getOrigin());
  return X;
}

btTransform TransformOf(const core::Pose& X) {
  const Eigen::Matrix3d& R = X.linear();
  btMatrix3x3 basis(R(0, 0), R(0, 1), R(0, 2), R(1, 0), R(1, 1), R(1, 2), R(2, 0), R(2, 1),
                    R(2, 2));
  return btTransform(basis, Bt(X.translation()));
}

/// Volume of a convex hull from Bullet's hull computer (faces fanned from their first vertex).
double HullVolume(const btConvexHullComputer& hull) {
  double volume = 0;
  for (int f = 0; f < hull.faces.size(); ++f) {
    const btConvexHullComputer::Edge* first = &hull.edges[hull.faces[f]];
    const btVector3 a = hull.vertices[first->getSourceVertex()];
    const btConvexHullComputer::Edge* e = first->getNextEdgeOfFace();
    for (; e->getNextEdgeOfFace() != first; e = e->getNextEdgeOfFace()) {
      const btVector3 b = hull.vertices[e->getSourceVertex()];
      const btVector3 c = hull.vertices[e->getTargetVertex()];
      volume += a.dot(b.cross(c)) / 6;
    }
  }
  return std::abs(volume);
}

/// The vertices of `hull`, the one farthest from the origin (the centre of mass) in each cube of
/// side `cell`.
core::Points3 ThinHull(const btConvexHullComputer& hull, double cell) {
  std::unordered_map<int64_t, int> farthest;
  for (int i = 0; i < hull.vertices.size(); ++i) {
    const Eigen::Vector3d v = Ei(hull.vertices[i]);
    const int64_t key = core::PointGrid::CellKey((v / cell).array().floor().cast<int>());
    const auto [it, fresh] = farthest.emplace(key, i);
    if (!fresh && v.norm() > Ei(hull.vertices[it->second]).norm()) it->second = i;
  }
  std::vector<int> kept;
  for (const auto& [key, i] : farthest) kept.push_back(i);
  std::sort(kept.begin(), kept.end());  // the map's order is not the same everywhere
  core::Points3 out(3, static_cast<Eigen::Index>(kept.size()));
  for (size_t j = 0; j < kept.size(); ++j)
    out.col(static_cast<Eigen::Index>(j)) = Ei(hull.vertices[kept[j]]);
  return out;
}

/// Voxels of side `h` over the box of `points`: filled where the centre is inside the mesh (the
/// first surface a ray from it meets faces away from it).
struct Voxels {
  Eigen::Vector3d origin;
  double h{0};
  Eigen::Array3i n;
  std::vector<uint8_t> filled;
  size_t At(int x, int y, int z) const { return static_cast<size_t>((z * n.y() + y) * n.x() + x); }
  bool Free(const std::vector<uint8_t>& used, int x, int y, int z) const {
    return filled[At(x, y, z)] && !used[At(x, y, z)];
  }
};

Voxels Voxelize(const core::Points3& points, const core::TriangleMesh& mesh, double h) {
  Voxels v;
  v.h = h;
  v.origin = points.rowwise().minCoeff();
  const Eigen::Vector3d size = points.rowwise().maxCoeff() - v.origin;
  v.n = (size / h).array().ceil().cast<int>().max(1);
  geometry::Raycaster caster;
  core::TriangleMesh posed = mesh;
  posed.vertices = points;
  caster.Add(posed, core::Pose::Identity());
  caster.Commit();
  const int count = v.n.prod();
  Eigen::Matrix3Xf origins(3, count), directions(3, count);
  directions.colwise() = Eigen::Vector3f(0.0123f, 0.0231f, 1.0f);  // off the mesh's edges
  for (int z = 0; z < v.n.z(); ++z)
    for (int y = 0; y < v.n.y(); ++y)
      for (int x = 0; x < v.n.x(); ++x)
        origins.col(static_cast<Eigen::Index>(v.At(x, y, z))) =
            (v.origin + h * Eigen::Vector3d(x + 0.5, y + 0.5, z + 0.5)).cast<float>();
  std::vector<geometry::RayHit> hits;
  caster.Cast(origins, directions, hits);
  v.filled.resize(static_cast<size_t>(count));
  for (size_t i = 0; i < hits.size(); ++i)
    v.filled[i] = hits[i].geometry >= 0 && hits[i].normal.dot(directions.col(0)) > 0;
  return v;
}

/// The solid of `mesh` (its vertices `points`) as boxes (low and high corners): its voxels of
/// side `h`, merged greedily into runs along x, then rectangles in y, then blocks in z.
std::vector<std::pair<Eigen::Vector3d, Eigen::Vector3d>> SolidBoxes(const core::Points3& points,
                                                                    const core::TriangleMesh& mesh,
                                                                    double h) {
  const Voxels v = Voxelize(points, mesh, h);
  std::vector<uint8_t> used(v.filled.size(), 0);
  std::vector<std::pair<Eigen::Vector3d, Eigen::Vector3d>> boxes;
  for (int z = 0; z < v.n.z(); ++z)
    for (int y = 0; y < v.n.y(); ++y)
      for (int x = 0; x < v.n.x(); ++x) {
        if (!v.Free(used, x, y, z)) continue;
        int x1 = x + 1, y1 = y + 1, z1 = z + 1;
        while (x1 < v.n.x() && v.Free(used, x1, y, z)) ++x1;
        auto row_free = [&](int yy, int zz) {
          for (int xx = x; xx < x1; ++xx)
            if (!v.Free(used, xx, yy, zz)) return false;
          return true;
        };
        while (y1 < v.n.y() && row_free(y1, z)) ++y1;
        auto slab_free = [&](int zz) {
          for (int yy = y; yy < y1; ++yy)
            if (!row_free(yy, zz)) return false;
          return true;
        };
        while (z1 < v.n.z() && slab_free(z1)) ++z1;
        for (int zz = z; zz < z1; ++zz)
          for (int yy = y; yy < y1; ++yy)
            for (int xx = x; xx < x1; ++xx) used[v.At(xx, yy, zz)] = 1;
        boxes.emplace_back(v.origin + h * Eigen::Vector3d(x, y, z),
                           v.origin + h * Eigen::Vector3d(x1, y1, z1));
      }
  return boxes;
}

/// One product as a rigid body: the body frame B is its principal frame (origin at the centre
/// of mass), the shape is in B.
struct Body {
  int model{0};
  core::Pose X_BO{core::Pose::Identity()};
  double radius{0};  ///< m, of the product about its centre of mass.
  std::vector<std::unique_ptr<btCollisionShape>> pieces;  ///< A compound shape's, owned here.
  std::unique_ptr<btCollisionShape> shape;
  std::unique_ptr<btDefaultMotionState> motion;
  std::unique_ptr<btRigidBody> body;
};

/// The collision shape of the product's vertices in B (`points`, 3 x n): its hull when nearly
/// convex, else boxes of its voxels (SolidBoxes).
void MakeShape(const core::Points3& points, const core::TriangleMesh& mesh, double volume,
               double convex_share, Body& b) {
  btConvexHullComputer hull;
  hull.compute(points.data(), 3 * sizeof(double), static_cast<int>(points.cols()), 0, 0);
  if (volume >= convex_share * HullVolume(hull)) {
    // GJK's cost grows with the hull's vertices (a fine cap's rim has hundreds): the hull of one
    // extreme vertex per cell of a coarse grid, within a cell's size of the exact hull.
    const core::Points3 extremes = ThinHull(hull, kHullCell);
    btConvexHullComputer shrunk;
    shrunk.compute(extremes.data(), 3 * sizeof(double), static_cast<int>(extremes.cols()),
                   kMargin, 0.25);
    auto shape = std::make_unique<btConvexHullShape>();
    for (int i = 0; i < shrunk.vertices.size(); ++i) shape->addPoint(shrunk.vertices[i], false);
    shape->recalcLocalAabb();
    shape->setMargin(kMargin);
    b.shape = std::move(shape);
    return;
  }
  // Not convex: the solid as boxes (convex pieces, so contacts are GJK's: steadier and cheaper
  // than a triangle mesh's).
  const double extent = (points.rowwise().maxCoeff() - points.rowwise().minCoeff()).minCoeff();
  auto compound = std::make_unique<btCompoundShape>();
  for (const auto& [lo, hi] : SolidBoxes(points, mesh, std::min(kVoxel, extent / 4))) {
    auto box = std::make_unique<btBoxShape>(Bt(0.5 * (hi - lo)));
    box->setMargin(std::min(kMargin, 0.25 * (hi - lo).minCoeff()));
    compound->addChildShape(btTransform(btMatrix3x3::getIdentity(), Bt(0.5 * (lo + hi))),
                            box.get());
    b.pieces.push_back(std::move(box));
  }
  b.shape = std::move(compound);
}

/// The body of `m` (shape, mass, principal inertia), not yet in a world.
std::unique_ptr<Body> MakeBody(const geometry::PreparedModel& m, int model, const PileParams& p) {
  auto b = std::make_unique<Body>();
  b->model = model;
  const geometry::MassProperties mp = geometry::ComputeMassProperties(m.model.mesh);
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(mp.unit_inertia);
  Eigen::Matrix3d R_OB = eig.eigenvectors();
  if (R_OB.determinant() < 0) R_OB.col(2) *= -1;
  core::Pose X_OB = core::Pose::Identity();
  X_OB.linear() = R_OB;
  X_OB.translation() = mp.center_of_mass;
  b->X_BO = X_OB.inverse();
  const core::Points3 points = b->X_BO * m.model.mesh.vertices;
  b->radius = points.colwise().norm().maxCoeff();
  MakeShape(points, m.model.mesh, mp.volume, p.convex_share, *b);
  const double mass = p.density * mp.volume;
  const btVector3 inertia = Bt(p.density * eig.eigenvalues().cwiseMax(1e-12));
  b->motion = std::make_unique<btDefaultMotionState>();
  btRigidBody::btRigidBodyConstructionInfo info(mass, b->motion.get(), b->shape.get(), inertia);
  info.m_friction = p.friction;
  info.m_rollingFriction = kRollingFriction;
  info.m_spinningFriction = kRollingFriction;
  info.m_restitution = 0.1;
  info.m_linearDamping = 0.1;
  info.m_angularDamping = 0.5;
  b->body = std::make_unique<btRigidBody>(info);
  // Bodies slower than this for Bullet's deactivation time sleep (until something hits them):
  // a loaded pile's contacts let it creep, slower than at rest counts.
  b->body->setSleepingThresholds(p.rest_motion / p.rest_s, p.rest_turn_deg * std::numbers::pi / 180 / p.rest_s);
  return b;
}

/// A uniformly random rotation (Shoemake's method).
Eigen::Matrix3d RandomRotation(core::Rng& rng) {
  const double u1 = rng.Uniform(), u2 = rng.Uniform(), u3 = rng.Uniform();
  const double a = std::sqrt(1 - u1), c = std::sqrt(u1), tau = 2 * std::numbers::pi;
  return Eigen::Quaterniond(a * std::sin(tau * u2), a * std::cos(tau * u2), c * std::sin(tau * u3),
                            c * std::cos(tau * u3))
      .normalized()
      .toRotationMatrix();
}

/// The world: the belt as a plane at z = 0 and the bin's walls, static; the products dropped.
class PileWorld {
 public:
  explicit PileWorld(const PileParams& p) : p_(p) {
    dispatcher_ = std::make_unique<btCollisionDispatcher>(&config_);
    world_ = std::make_unique<btDiscreteDynamicsWorld>(dispatcher_.get(), &broadphase_, &solver_,
                                                       &config_);
    world_->setGravity({0, 0, -9.81});
    // More solver iterations than Bullet's 10: a loaded pile's friction holds instead of creeping.
    world_->getSolverInfo().m_numIterations = kSolverIterations;
    world_->getSolverInfo().m_splitImpulse = true;
    AddStatic(std::make_unique<btStaticPlaneShape>(btVector3(0, 0, 1), 0), core::Pose::Identity());
    for (const geometry::WallBox& wall : geometry::BinWalls(p.bin))
      AddStatic(std::make_unique<btBoxShape>(Bt(wall.half_extents)), Shifted(wall.center));
  }
  ~PileWorld() {
    for (auto& b : bodies_) world_->removeRigidBody(b->body.get());
    for (auto& s : statics_) world_->removeRigidBody(s.body.get());
  }
  PileWorld(const PileWorld&) = delete;
  PileWorld& operator=(const PileWorld&) = delete;

  /// Adds `b` with its centre of mass at `p_C` and orientation R_CB.
  void Drop(std::unique_ptr<Body> b, const Eigen::Vector3d& p_C, const Eigen::Matrix3d& R_CB) {
    core::Pose X_CB = core::Pose::Identity();
    X_CB.linear() = R_CB;
    X_CB.translation() = p_C;
    b->body->setWorldTransform(TransformOf(X_CB));
    b->motion->setWorldTransform(TransformOf(X_CB));
    world_->addRigidBody(b->body.get());
    bodies_.push_back(std::move(b));
  }

  /// Steps until no body moves more than rest_motion nor turns more than rest_turn_deg in rest_s
  /// (contacts of meshes jitter in velocity while the poses stay); false when max_settle_s
  /// passes first.
  bool Settle() {
    const int max_steps = static_cast<int>(std::ceil(p_.max_settle_s / p_.time_step_s));
    const int window = std::max(1, static_cast<int>(std::ceil(p_.rest_s / p_.time_step_s)));
    std::vector<core::Pose> before = Poses();
    for (int step = 1; step <= max_steps; ++step) {
      world_->stepSimulation(p_.time_step_s, 0, p_.time_step_s);
      if (step % window != 0) continue;
      std::vector<core::Pose> now = Poses();
      if (Still(before, now)) return true;
      before = std::move(now);
    }
    return false;
  }

  /// The fastest body's speed (m/s) and spin (rad/s).
  std::pair<double, double> Fastest() const {
    double v = 0, w = 0;
    for (const auto& b : bodies_) {
      v = std::max(v, static_cast<double>(b->body->getLinearVelocity().length()));
      w = std::max(w, static_cast<double>(b->body->getAngularVelocity().length()));
    }
    return {v, w};
  }

  /// m, the highest point of the bodies' bounding boxes (0 when there are none).
  double Top() const {
    double top = 0;
    for (const auto& b : bodies_) {
      btVector3 lo, hi;
      b->body->getAabb(lo, hi);
      top = std::max(top, static_cast<double>(hi.z()));
    }
    return top;
  }

  const std::vector<std::unique_ptr<Body>>& bodies() const { return bodies_; }
  core::Pose X_CO(const Body& b) const {
    return PoseOf(b.body->getCenterOfMassTransform()) * b.X_BO;
  }

 private:
  struct Static {
    std::unique_ptr<btCollisionShape> shape;
    std::unique_ptr<btRigidBody> body;
  };
  static core::Pose Shifted(const Eigen::Vector3d& t) {
    core::Pose X = core::Pose::Identity();
    X.translation() = t;
    return X;
  }
  void AddStatic(std::unique_ptr<btCollisionShape> shape, const core::Pose& X_CS) {
    shape->setMargin(kMargin);
    btRigidBody::btRigidBodyConstructionInfo info(0, nullptr, shape.get());
    info.m_friction = p_.friction;
    info.m_rollingFriction = kRollingFriction;
    info.m_spinningFriction = kRollingFriction;
    info.m_startWorldTransform = TransformOf(X_CS);
    auto body = std::make_unique<btRigidBody>(info);
    world_->addRigidBody(body.get());
    statics_.push_back({std::move(shape), std::move(body)});
  }
  std::vector<core::Pose> Poses() const {
    std::vector<core::Pose> out;
    for (const auto& b : bodies_) out.push_back(PoseOf(b->body->getCenterOfMassTransform()));
    return out;
  }
  bool Still(const std::vector<core::Pose>& a, const std::vector<core::Pose>& b) const {
    for (size_t i = 0; i < a.size(); ++i) {
      const double turn = Eigen::AngleAxisd(a[i].linear().transpose() * b[i].linear()).angle();
      if ((a[i].translation() - b[i].translation()).norm() > p_.rest_motion ||
          turn > p_.rest_turn_deg * std::numbers::pi / 180)
        return false;
    }
    return true;
  }

  const PileParams& p_;
  btDefaultCollisionConfiguration config_;
  btDbvtBroadphase broadphase_;
  btSequentialImpulseConstraintSolver solver_;
  std::unique_ptr<btCollisionDispatcher> dispatcher_;
  std::unique_ptr<btDiscreteDynamicsWorld> world_;
  std::vector<Static> statics_;
  std::vector<std::unique_ptr<Body>> bodies_;
};

void ValidatePileParams(const std::vector<geometry::PreparedModel>& models, const PileParams& p) {
  core::ThrowInputErrorUnless(!models.empty(), "no product models to drop into the bin");
  core::ThrowInputErrorUnless(p.objects >= 1 && p.objects <= 40,
                              "a pile takes 1..40 products");
  const geometry::Bin& b = p.bin;
  core::ThrowInputErrorUnless(b.width > 0 && b.depth > 0 && b.height > 0 && b.wall > 0,
                              "the bin's width, depth, height and wall must be > 0");
  core::ThrowInputErrorUnless(p.time_step_s > 0 && p.max_settle_s > p.rest_s,
                              "the pile's time step and settling time must be > 0");
  core::ThrowInputErrorUnless(p.drop_spread >= 0 && p.drop_spread <= 1,
                              "the pile's drop spread must be in 0..1");
}

std::string Named(const std::vector<geometry::PreparedModel>& models, int k, int n, int model) {
  std::ostringstream s;
  s << "pile: product " << k + 1 << " of " << n << " ('"
    << models[static_cast<size_t>(model)].model.name << "')";
  return s.str();
}

/// Every body inside the bin (top view, within a margin for the walls' compliance) and above the
/// belt; @throws core::InputError naming the first that is not.
void CheckInBin(const PileWorld& world, const std::vector<geometry::PreparedModel>& models,
                const PileParams& p) {
  const double tol = 0.002, hx = p.bin.width / 2 + tol, hy = p.bin.depth / 2 + tol;
  const auto& bodies = world.bodies();
  for (size_t k = 0; k < bodies.size(); ++k) {
    const Eigen::Vector3d c = Ei(bodies[k]->body->getCenterOfMassPosition());
    const int n = static_cast<int>(bodies.size());
    if (std::abs(c.x()) > hx || std::abs(c.y()) > hy || c.z() < -tol)
      throw core::InputError(Named(models, static_cast<int>(k), n, bodies[k]->model) +
                             " left the bin: use a larger --bin or fewer --pile products");
  }
}

}  // namespace

std::vector<datasets::SceneObject> DropPile(const std::vector<geometry::PreparedModel>& models,
                                            const PileParams& p, core::Rng& rng) {
  ValidatePileParams(models, p);
  PileWorld world(p);
  for (int k = 0; k < p.objects; ++k) {
    const int model = rng.Index(static_cast<int>(models.size()));
    std::unique_ptr<Body> b = MakeBody(models[static_cast<size_t>(model)], model, p);
    const double r = b->radius;
    if (r > std::min(p.bin.width, p.bin.depth))
      throw core::InputError(Named(models, k, p.objects, model) + " is larger than the bin");
    const Eigen::Matrix3d R_CB = RandomRotation(rng);
    const double sx = p.drop_spread * std::max(0.0, p.bin.width / 2 - r);
    const double sy = p.drop_spread * std::max(0.0, p.bin.depth / 2 - r);
    const double x = rng.Uniform(-sx, sx);
    const Eigen::Vector3d p_C(x, rng.Uniform(-sy, sy), world.Top() + r + 0.005);
    world.Drop(std::move(b), p_C, R_CB);
    if (!world.Settle()) {
      const auto [v, w] = world.Fastest();
      std::ostringstream msg;
      msg << Named(models, k, p.objects, model) << ": the pile did not settle in "
          << p.max_settle_s << " s (still " << 1e3 * v << " mm/s, " << w
          << " rad/s); use fewer products or a larger bin";
      throw core::InputError(msg.str());
    }
  }
  CheckInBin(world, models, p);
  std::vector<datasets::SceneObject> objects;
  for (const auto& b : world.bodies())
    objects.push_back({b->model, -1, world.X_CO(*b)});
  return objects;
}

}  // namespace stablegrasp::simulation
