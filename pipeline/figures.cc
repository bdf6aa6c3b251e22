#include "pipeline/figures.h"

#include <algorithm>
#include <cstdio>
#include <numeric>
#include <numbers>
#include <filesystem>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <vector>

#include "core/error.h"
#include "grasp/friction_cone.h"
#include "grasp/support_polygon.h"

namespace stablegrasp::pipeline {
namespace {

const cv::Scalar kRed(40, 40, 220), kBlue(200, 90, 20), kGreen(60, 160, 60), kGrey(170, 170, 170),
    kBlack(0, 0, 0);

/// Maps plane coordinates into a square panel, y up.
struct Viewport {
  Eigen::Vector2d lo, hi;
  cv::Rect panel;
  cv::Point operator()(const Eigen::Vector2d& p) const {
    const double s =
        std::min((panel.width - 60) / (hi.x() - lo.x()), (panel.height - 90) / (hi.y() - lo.y()));
    const Eigen::Vector2d c = 0.5 * (lo + hi);
    return {static_cast<int>(panel.x + panel.width / 2 + s * (p.x() - c.x())),
            static_cast<int>(panel.y + 20 + (panel.height - 20) / 2 - s * (p.y() - c.y()))};
  }
  double Scale() const {
    return std::min((panel.width - 60) / (hi.x() - lo.x()),
                    (panel.height - 90) / (hi.y() - lo.y()));
  }
};

Viewport Fit(const std::vector<Eigen::Vector2d>& pts, cv::Rect panel) {
  Viewport v{pts.front(), pts.front(), panel};
  for (const auto& p : pts) v.lo = v.lo.cwiseMin(p), v.hi = v.hi.cwiseMax(p);
  const double pad = 0.08 * std::max((v.hi - v.lo).maxCoeff(), 1e-9);
  v.lo.array() -= pad, v.hi.array() += pad;
  return v;
}

void DrawPolygon(cv::Mat& img, const Viewport& view, const std::vector<Eigen::Vector2d>& pts,
                 const cv::Scalar& color) {
  const std::vector<int> hull = grasp::ConvexHull2D(pts);
  std::vector<cv::Point> poly;
  for (int i : hull) poly.push_back(view(pts[static_cast<size_t>(i)]));
  if (poly.size() >= 2) cv::polylines(img, poly, true, color, 2, cv::LINE_AA);
  for (const auto& p : pts) cv::circle(img, view(p), 5, color, cv::FILLED, cv::LINE_AA);
}

/// Written beside (keeping the extension OpenCV picks the format by) and renamed: a killed run
/// leaves no half figure under the real name.
void Write(const std::string& path, const cv::Mat& img) {
  const std::filesystem::path p(path);
  const std::string partial = (p.parent_path() / (p.stem().string() + ".partial" +
                                                  p.extension().string()))
                                  .string();
  bool ok = false;
  try {
    ok = cv::imwrite(partial, img) && std::rename(partial.c_str(), path.c_str()) == 0;
  } catch (const cv::Exception&) {
    ok = false;
  }
  if (!ok) {
    std::remove(partial.c_str());
    throw core::InputError("cannot write figure '" + path + "'");
  }
}

std::string Mm(double metres) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%.2f mm", 1e3 * metres);
  return buf;
}

}  // namespace

void DrawTopView(const grasp::GraspProblem& p, const grasp::PlanResult& plan,
                 const std::string& path) {
  const auto plane = grasp::PlaneProjection::OrthogonalTo(p.gravity);
  std::vector<Eigen::Vector2d> nodes;
  for (int i = 0; i < p.nodes.size(); ++i) nodes.push_back(plane.Project(p.nodes.positions.col(i)));
  cv::Mat img(900, 900, CV_8UC3, cv::Scalar(255, 255, 255));
  const Viewport view = Fit(nodes, cv::Rect(0, 0, img.cols, img.rows));
  for (const auto& q : nodes) cv::circle(img, view(q), 1, kGrey, cv::FILLED);
  auto contacts = [&](const grasp::Configuration& c) {
    std::vector<Eigen::Vector2d> out;
    for (int node : c.nodes) out.push_back(plane.Project(p.nodes.positions.col(node)));
    return out;
  };
  DrawPolygon(img, view, contacts(plan.initial), kRed);
  const auto final_pts = contacts(plan.best);
  DrawPolygon(img, view, final_pts, kBlue);
  // Friction cones of the final contacts, projected, drawn at a fixed length.
  const double length = 0.12 * (view.hi - view.lo).maxCoeff();
  for (size_t i = 0; i < plan.best.nodes.size(); ++i) {
    const Eigen::Matrix3Xd cone =
        grasp::FrictionConeEdges(p.nodes.normals.col(plan.best.nodes[i]), p.mu, p.cone_edges);
    for (int j = 0; j < cone.cols(); ++j) {
      const Eigen::Vector2d d = plane.Project(cone.col(j));
      cv::line(img, view(final_pts[i]), view(final_pts[i] + length * d), kGreen, 1, cv::LINE_AA);
    }
  }
  const cv::Point com = view(plane.Project(p.center_of_mass));
  if (plan.best.ssm > 0)
    cv::circle(img, com, static_cast<int>(plan.best.ssm * view.Scale()), kBlue, 1, cv::LINE_AA);
  cv::drawMarker(img, com, kBlack, cv::MARKER_CROSS, 18, 2);
  const std::string title = std::to_string(p.fingers) + " fingers, SSM initial " +
                            Mm(plan.initial.ssm) + " -> final " + Mm(plan.best.ssm) +
                            (plan.force_closure ? ", force closure" : ", NOT force closure");
  cv::putText(img, title, {15, 28}, cv::FONT_HERSHEY_SIMPLEX, 0.62, kBlack, 1, cv::LINE_AA);
  cv::putText(img, "red: initial random   blue: final   green: friction cones   +: centre of mass",
              {15, img.rows - 15}, cv::FONT_HERSHEY_SIMPLEX, 0.5, kBlack, 1, cv::LINE_AA);
  Write(path, img);
}

void Draw3DView(const grasp::GraspProblem& p, const grasp::PlanResult& plan,
                const std::string& path) {
  // An oblique orthographic view: from 35 degrees about the up axis (against gravity) and 30
  // degrees above the horizontal; nearer nodes darker.
  const Eigen::Vector3d up = -p.gravity.normalized();
  const auto plane = grasp::PlaneProjection::OrthogonalTo(p.gravity);
  const Eigen::Vector3d e1 = plane.u, e2 = plane.v;
  const double az = 35 * std::numbers::pi / 180, el = 30 * std::numbers::pi / 180;
  const Eigen::Vector3d horizontal = std::cos(az) * e1 + std::sin(az) * e2;
  const Eigen::Vector3d toward = std::cos(el) * horizontal + std::sin(el) * up;  // to the eye
  const Eigen::Vector3d right = up.cross(toward).normalized();
  const Eigen::Vector3d screen_up = toward.cross(right).normalized();
  auto project = [&](const Eigen::Vector3d& q) { return Eigen::Vector2d(right.dot(q), screen_up.dot(q)); };
  std::vector<Eigen::Vector2d> nodes;
  std::vector<double> depth;
  for (int i = 0; i < p.nodes.size(); ++i) {
    nodes.push_back(project(p.nodes.positions.col(i)));
    depth.push_back(toward.dot(p.nodes.positions.col(i)));
  }
  cv::Mat img(900, 900, CV_8UC3, cv::Scalar(255, 255, 255));
  const Viewport view = Fit(nodes, cv::Rect(0, 0, img.cols, img.rows));
  const auto [lo, hi] = std::minmax_element(depth.begin(), depth.end());
  std::vector<size_t> order(nodes.size());
  std::iota(order.begin(), order.end(), 0);
  std::sort(order.begin(), order.end(), [&](size_t a, size_t b) { return depth[a] < depth[b]; });
  for (const size_t i : order) {  // far first, near drawn over it
    const double t = *hi > *lo ? (depth[i] - *lo) / (*hi - *lo) : 0.5;
    const int g = static_cast<int>(210 - 130 * t);
    cv::circle(img, view(nodes[i]), 2, cv::Scalar(g, g, g), cv::FILLED);
  }
  auto polygon = [&](const grasp::Configuration& c, const cv::Scalar& color) {
    for (size_t k = 0; k < c.nodes.size(); ++k) {
      const Eigen::Vector3d a = p.nodes.positions.col(c.nodes[k]);
      const Eigen::Vector3d b = p.nodes.positions.col(c.nodes[(k + 1) % c.nodes.size()]);
      cv::line(img, view(project(a)), view(project(b)), color, 2, cv::LINE_AA);
    }
    for (const int n : c.nodes) cv::circle(img, view(project(p.nodes.positions.col(n))), 6, color, cv::FILLED);
  };
  polygon(plan.initial, kRed);
  polygon(plan.best, kBlue);
  const double length = 0.1 * (view.hi - view.lo).maxCoeff();
  for (const int n : plan.best.nodes) {  // each fingertip's approach: against the outward normal
    const Eigen::Vector3d q = p.nodes.positions.col(n);
    cv::arrowedLine(img, view(project(q + length * p.nodes.normals.col(n))), view(project(q)),
                    kGreen, 2, cv::LINE_AA, 0, 0.2);
  }
  cv::drawMarker(img, view(project(p.center_of_mass)), kBlack, cv::MARKER_CROSS, 18, 2);
  const std::string title = std::to_string(p.fingers) + " fingers in 3D, SSM initial " +
                            Mm(plan.initial.ssm) + " -> final " + Mm(plan.best.ssm);
  cv::putText(img, title, {15, 28}, cv::FONT_HERSHEY_SIMPLEX, 0.62, kBlack, 1, cv::LINE_AA);
  cv::putText(img, "red: initial random   blue: final   green: fingertips in   +: centre of mass",
              {15, img.rows - 15}, cv::FONT_HERSHEY_SIMPLEX, 0.5, kBlack, 1, cv::LINE_AA);
  Write(path, img);
}

void DrawWrenchSpace(const grasp::GraspProblem& p, const grasp::PlanResult& plan,
                     const std::string& path) {
  core::Points3 pos(3, static_cast<Eigen::Index>(plan.best.nodes.size())), nrm = pos;
  for (size_t i = 0; i < plan.best.nodes.size(); ++i) {
    pos.col(static_cast<Eigen::Index>(i)) = p.nodes.positions.col(plan.best.nodes[i]);
    nrm.col(static_cast<Eigen::Index>(i)) = p.nodes.normals.col(plan.best.nodes[i]);
  }
  const grasp::Wrenches w =
      grasp::PrimitiveWrenches(pos, nrm, p.center_of_mass, p.mu, p.cone_edges, plan.torque_scale);
  cv::Mat img(520, 1000, CV_8UC3, cv::Scalar(255, 255, 255));
  const char* names[2] = {"forces fx-fy", "scaled torques tx-ty"};
  for (int panel = 0; panel < 2; ++panel) {
    std::vector<Eigen::Vector2d> pts{Eigen::Vector2d::Zero()};
    for (Eigen::Index j = 0; j < w.cols(); ++j)
      pts.emplace_back(w(3 * panel, j), w(3 * panel + 1, j));
    const Viewport view = Fit(pts, cv::Rect(500 * panel, 0, 500, 520));
    pts.erase(pts.begin());
    const std::vector<int> hull = grasp::ConvexHull2D(pts);
    std::vector<cv::Point> poly;
    for (int i : hull) poly.push_back(view(pts[static_cast<size_t>(i)]));
    if (poly.size() >= 3) cv::fillConvexPoly(img, poly, cv::Scalar(250, 225, 200), cv::LINE_AA);
    for (size_t j = 0; j < pts.size(); ++j) {
      const int contact = static_cast<int>(j) / p.cone_edges;
      const cv::Scalar color(60 + 60 * contact, 120, 220 - 40 * contact);
      cv::circle(img, view(pts[j]), 4, color, cv::FILLED, cv::LINE_AA);
    }
    cv::drawMarker(img, view(Eigen::Vector2d::Zero()), kBlack, cv::MARKER_CROSS, 16, 2);
    cv::putText(img, names[panel], {500 * panel + 15, 28}, cv::FONT_HERSHEY_SIMPLEX, 0.6, kBlack, 1,
                cv::LINE_AA);
  }
  char caption[160];
  std::snprintf(caption, sizeof(caption),
                "epsilon %.4f (6-D hull, %d facets), torque scale %.1f 1/m", plan.hull.epsilon,
                plan.hull.facets, plan.torque_scale);
  cv::putText(img, caption, {15, img.rows - 15}, cv::FONT_HERSHEY_SIMPLEX, 0.55, kBlack, 1,
              cv::LINE_AA);
  Write(path, img);
}

}  // namespace stablegrasp::pipeline

namespace stablegrasp::pipeline {

void DrawSceneOverlay(const core::GrayImage& gray, const core::CameraIntrinsics& camera,
                      const core::Pose& X_CK, const std::vector<OverlayObject>& objects,
                      const std::string& png_path) {
  core::ThrowInputErrorUnless(gray.width > 0 && gray.height > 0, "no image for the overlay");
  cv::Mat g(gray.height, gray.width, CV_8UC1, const_cast<uint8_t*>(gray.data.data()));
  // Small scans are drawn at twice their size, so that labels stay legible.
  const int scale = gray.width < 1000 ? 2 : 1;
  cv::Mat img;
  cv::cvtColor(g, img, cv::COLOR_GRAY2BGR);
  if (scale > 1) cv::resize(img, img, cv::Size(), scale, scale, cv::INTER_LINEAR);
  const core::Pose X_KC = X_CK.inverse();
  auto pixel = [&](const Eigen::Vector3d& p_C) {
    const Eigen::Vector2d uv = scale * camera.Project(X_KC * p_C) +
                               Eigen::Vector2d::Constant(0.5 * (scale - 1));  // centres align
    return cv::Point(static_cast<int>(std::lround(uv.x())), static_cast<int>(std::lround(uv.y())));
  };
  for (const OverlayObject& o : objects) {
    const cv::Scalar colour = o.grasped ? kBlue : kRed;
    std::vector<cv::Point> polygon;
    for (Eigen::Index i = 0; i < o.contacts_C.cols(); ++i)
      polygon.push_back(pixel(o.contacts_C.col(i)));
    if (polygon.size() >= 2) cv::polylines(img, polygon, true, colour, 1, cv::LINE_AA);
    for (const cv::Point& q : polygon) cv::circle(img, q, 3, colour, -1, cv::LINE_AA);
    const cv::Point c = pixel(o.center_C);
    cv::drawMarker(img, c, kGreen, cv::MARKER_CROSS, 8, 1);
    cv::putText(img, o.label, c + cv::Point(8, -8), cv::FONT_HERSHEY_SIMPLEX, 0.45, colour, 1,
                cv::LINE_AA);
  }
  Write(png_path, img);
}

}  // namespace stablegrasp::pipeline
