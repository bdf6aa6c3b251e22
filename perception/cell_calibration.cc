#include "perception/cell_calibration.h"

#include <cmath>
#include <map>
#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>
#include <sstream>

#include "core/error.h"

namespace stablegrasp::perception {
namespace {

cv::Mat CameraMatrix(const core::CameraIntrinsics& k) {
  return (cv::Mat_<double>(3, 3) << k.fx, 0, k.cx, 0, k.fy, k.cy, 0, 0, 1);
}

core::Pose FromRvecTvec(const cv::Mat& rvec, const cv::Mat& tvec) {
  cv::Mat R;
  cv::Rodrigues(rvec, R);
  core::Pose X = core::Pose::Identity();
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) X.linear()(r, c) = R.at<double>(r, c);
    X.translation()[r] = tvec.at<double>(r);
  }
  return X;
}

}  // namespace

CellCalibration CalibrateCell(const TagDetections& detections, const datasets::TagBoard& board,
                              const core::CameraIntrinsics& camera,
                              const CellCalibrationParams& params) {
  datasets::ValidateBoard(board);
  camera.Validate();
  CellCalibration out;
  out.camera = camera;
  if (detections.tags.empty()) {
    out.reason = "no tag in view";
    return out;
  }
  std::map<int, const datasets::BoardTag*> on_board;
  for (const auto& t : board.tags) on_board[t.id] = &t;
  std::map<int, int> seen;
  for (const auto& d : detections.tags) ++seen[d.id];

  std::vector<cv::Point3d> object;
  std::vector<cv::Point2d> image;
  const auto corners_T = datasets::TagCorners_T(board.tag_size);
  const cv::Mat K = CameraMatrix(camera);
  cv::Mat dist(1, 5, CV_64F);
  for (int i = 0; i < 5; ++i) dist.at<double>(i) = camera.distortion[static_cast<size_t>(i)];
  for (const auto& d : detections.tags) {
    const auto it = on_board.find(d.id);
    if (it == on_board.end() || seen[d.id] > 1) {
      out.tags_ignored.push_back(d.id);
      continue;
    }
    std::vector<cv::Point2d> px;
    for (const auto& c : d.corners) px.emplace_back(c.x(), c.y());
    if (camera.distorted())
      cv::undistortPoints(std::vector<cv::Point2d>(px), px, K, dist, cv::noArray(), K);
    for (int c = 0; c < 4; ++c) {
      const Eigen::Vector3d p = it->second->X_CT * corners_T[static_cast<size_t>(c)];
      object.emplace_back(p.x(), p.y(), p.z());
      image.push_back(px[static_cast<size_t>(c)]);
    }
    out.tags_used.push_back(d.id);
  }
  if (out.tags_used.empty()) {
    std::ostringstream msg;
    msg << "none of the " << detections.tags.size() << " detected tags is on the board (ids";
    for (int id : out.tags_ignored) msg << " " << id;
    msg << ")";
    out.reason = msg.str();
    return out;
  }

  // IPPE gives both solutions of the planar problem; their error ratio measures the ambiguity.
  std::vector<cv::Mat> rvecs, tvecs;
  cv::Mat errors;
  const int solutions =
      cv::solvePnPGeneric(object, image, K, cv::noArray(), rvecs, tvecs, false, cv::SOLVEPNP_IPPE,
                          cv::noArray(), cv::noArray(), errors);
  if (solutions < 1) {
    out.reason = "PnP found no pose";
    return out;
  }
  cv::Mat rvec = rvecs[0].clone(), tvec = tvecs[0].clone();
  cv::solvePnPRefineLM(object, image, K, cv::noArray(), rvec, tvec);
  out.solved = true;
  out.X_CK = FromRvecTvec(rvec, tvec).inverse();
  // The second planar solution is a real alternative only if, refined in its turn, it stays a
  // different pose (IPPE's first-order pair often converges to one pose on a wide board).
  auto rms_of = [&](const cv::Mat& rv, const cv::Mat& tv) {
    std::vector<cv::Point2d> proj;
    cv::projectPoints(object, rv, tv, K, cv::noArray(), proj);
    double e = 0;
    for (size_t i = 0; i < proj.size(); ++i) e += (proj[i] - image[i]).dot(proj[i] - image[i]);
    return std::sqrt(e / static_cast<double>(proj.size()));
  };
  out.ambiguity = std::numeric_limits<double>::infinity();
  if (solutions > 1) {
    cv::Mat rv = rvecs[1].clone(), tv = tvecs[1].clone();
    cv::solvePnPRefineLM(object, image, K, cv::noArray(), rv, tv);
    const core::Pose other = FromRvecTvec(rv, tv).inverse();
    const double angle = Eigen::AngleAxisd(other.linear() * out.X_CK.linear().transpose()).angle();
    const double shift = (other.translation() - out.X_CK.translation()).norm();
    if (angle > params.distinct_angle || shift > params.distinct_shift) {
      out.ambiguity = rms_of(rv, tv) / std::max(rms_of(rvec, tvec), 1e-12);
      if (out.ambiguity < 1) {  // the refined alternative is the better pose
        std::swap(rv, rvec), std::swap(tv, tvec);
        out.X_CK = FromRvecTvec(rvec, tvec).inverse();
        out.ambiguity = 1 / out.ambiguity;
      }
      if (out.ambiguity < params.ambiguity_ratio)
        out.alternative_X_CK = FromRvecTvec(rv, tv).inverse();
    }
  }

  // Residuals, per tag and overall, and the Jacobian of the projection for the covariance.
  std::vector<cv::Point2d> projected;
  cv::Mat jacobian;
  cv::projectPoints(object, rvec, tvec, K, cv::noArray(), projected, jacobian);
  double sse = 0;
  for (size_t t = 0; t < out.tags_used.size(); ++t) {
    double tag_sse = 0;
    for (size_t c = 0; c < 4; ++c) {
      const cv::Point2d r = projected[4 * t + c] - image[4 * t + c];
      tag_sse += r.dot(r);
    }
    out.per_tag.push_back({out.tags_used[t], std::sqrt(tag_sse / 4)});
    sse += tag_sse;
  }
  const int n = static_cast<int>(image.size());
  out.rms_px = std::sqrt(sse / n);
  Eigen::MatrixXd J(2 * n, 6);
  for (int r = 0; r < 2 * n; ++r)
    for (int c = 0; c < 6; ++c) J(r, c) = jacobian.at<double>(r, c);
  const double dof = std::max(2 * n - 6, 1);
  const Eigen::Matrix<double, 6, 6> JtJ = J.transpose() * J;
  out.covariance = (sse / dof) * JtJ.inverse();
  // Propagate to the camera position c = -R^T t and orientation in the cell by finite differences.
  Eigen::Matrix<double, 6, 1> x0;
  for (int i = 0; i < 3; ++i) x0[i] = rvec.at<double>(i), x0[3 + i] = tvec.at<double>(i);
  auto camera_state = [](const Eigen::Matrix<double, 6, 1>& x) {
    cv::Mat rv = (cv::Mat_<double>(3, 1) << x[0], x[1], x[2]),
            tv = (cv::Mat_<double>(3, 1) << x[3], x[4], x[5]);
    return FromRvecTvec(rv, tv).inverse();
  };
  const core::Pose X0 = camera_state(x0);
  Eigen::Matrix<double, 6, 6> D;
  for (int j = 0; j < 6; ++j) {
    Eigen::Matrix<double, 6, 1> x = x0;
    x[j] += 1e-7;
    const core::Pose X = camera_state(x);
    const Eigen::AngleAxisd dR(X.linear() * X0.linear().transpose());
    D.block<3, 1>(0, j) = (X.translation() - X0.translation()) / 1e-7;
    D.block<3, 1>(3, j) = dR.angle() * dR.axis() / 1e-7;
  }
  const Eigen::Matrix<double, 6, 6> cov_C = D * out.covariance * D.transpose();
  for (int i = 0; i < 3; ++i) {
    out.position_sigma[i] = std::sqrt(std::max(cov_C(i, i), 0.0));
    out.rotation_sigma[i] = std::sqrt(std::max(cov_C(3 + i, 3 + i), 0.0));
  }

  std::ostringstream why;
  if (out.alternative_X_CK) {
    why << "ambiguous pose: the two planar solutions fit almost equally well (error ratio "
        << out.ambiguity << " < " << params.ambiguity_ratio
        << "); add tags or view the board more obliquely";
  } else if (out.rms_px > params.max_rms_px) {
    why << "reprojection RMS " << out.rms_px << " px exceeds " << params.max_rms_px << " px";
  } else if (out.position_sigma.norm() > params.max_position_sigma) {
    why << "camera position uncertain by " << 1e3 * out.position_sigma.norm()
        << " mm (1 sigma) with " << out.tags_used.size()
        << " tag(s): add tags or bring them closer";
  }
  out.reason = why.str();
  out.reliable = out.reason.empty();
  return out;
}

}  // namespace stablegrasp::perception
