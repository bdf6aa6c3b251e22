#include "perception/cell_calibration.h"

#include <cmath>
#include <limits>
#include <map>
#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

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

/// The detected board tags' corners: in the cell (object) and in the image, undistorted, four per
/// used tag in the order of tags_used.
struct Correspondences {
  std::vector<cv::Point3d> object;
  std::vector<cv::Point2d> image;
  std::vector<int> tags_used;
  std::vector<int> tags_ignored;  ///< Detected but not on the board (or seen twice).
};

Correspondences MatchBoardTags(const TagDetections& detections, const datasets::TagBoard& board,
                               const core::CameraIntrinsics& camera, const cv::Mat& K) {
  std::map<int, const datasets::BoardTag*> on_board;
  for (const auto& t : board.tags) on_board[t.id] = &t;
  std::map<int, int> seen;
  for (const auto& d : detections.tags) ++seen[d.id];

  Correspondences out;
  const auto corners_T = datasets::TagCorners_T(board.tag_size);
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
      out.object.emplace_back(p.x(), p.y(), p.z());
      out.image.push_back(px[static_cast<size_t>(c)]);
    }
    out.tags_used.push_back(d.id);
  }
  return out;
}

std::string NoBoardTagReason(size_t detected, const std::vector<int>& ignored) {
  std::ostringstream msg;
  msg << "none of the " << detected << " detected tags is on the board (ids";
  for (int id : ignored) msg << " " << id;
  msg << ")";
  return msg.str();
}

/// A pose of the board in the camera (X_KC) as OpenCV holds it.
struct RvecTvec {
  cv::Mat rvec;
  cv::Mat tvec;
};

/// IPPE gives both solutions of the planar problem; their error ratio measures the ambiguity.
int SolvePlanar(const Correspondences& c, const cv::Mat& K, std::vector<cv::Mat>& rvecs,
                std::vector<cv::Mat>& tvecs) {
  cv::Mat errors;
  return cv::solvePnPGeneric(c.object, c.image, K, cv::noArray(), rvecs, tvecs, false,
                             cv::SOLVEPNP_IPPE, cv::noArray(), cv::noArray(), errors);
}

/// A copy of (rvec, tvec) refined by Levenberg-Marquardt.
RvecTvec Refined(const Correspondences& c, const cv::Mat& K, const cv::Mat& rvec,
                 const cv::Mat& tvec) {
  RvecTvec out{rvec.clone(), tvec.clone()};
  cv::solvePnPRefineLM(c.object, c.image, K, cv::noArray(), out.rvec, out.tvec);
  return out;
}

/// px, the RMS reprojection error of the corners for a pose.
double ReprojectionRms(const Correspondences& c, const cv::Mat& K, const RvecTvec& pose) {
  std::vector<cv::Point2d> proj;
  cv::projectPoints(c.object, pose.rvec, pose.tvec, K, cv::noArray(), proj);
  double e = 0;
  for (size_t i = 0; i < proj.size(); ++i) e += (proj[i] - c.image[i]).dot(proj[i] - c.image[i]);
  return std::sqrt(e / static_cast<double>(proj.size()));
}

/// The second planar solution is a real alternative only if, refined in its turn, it stays a
/// different pose (IPPE's first-order pair often converges to one pose on a wide board). Sets
/// out.ambiguity and, when ambiguous, out.alternative_X_CK; when the alternative fits better it
/// becomes `best` and out.X_CK.
void ResolveAmbiguity(const Correspondences& c, const cv::Mat& K, const cv::Mat& rvec1,
                      const cv::Mat& tvec1, const CellCalibrationParams& params, RvecTvec& best,
                      CellCalibration& out) {
  RvecTvec alt = Refined(c, K, rvec1, tvec1);
  const core::Pose other = FromRvecTvec(alt.rvec, alt.tvec).inverse();
  const double angle = Eigen::AngleAxisd(other.linear() * out.X_CK.linear().transpose()).angle();
  const double shift = (other.translation() - out.X_CK.translation()).norm();
  if (angle > params.distinct_angle || shift > params.distinct_shift) {
    out.ambiguity = ReprojectionRms(c, K, alt) / std::max(ReprojectionRms(c, K, best), 1e-12);
    if (out.ambiguity < 1) {  // the refined alternative is the better pose
      std::swap(alt.rvec, best.rvec), std::swap(alt.tvec, best.tvec);
      out.X_CK = FromRvecTvec(best.rvec, best.tvec).inverse();
      out.ambiguity = 1 / out.ambiguity;
    }
    if (out.ambiguity < params.ambiguity_ratio)
      out.alternative_X_CK = FromRvecTvec(alt.rvec, alt.tvec).inverse();
  }
}

/// Residuals, per tag and overall, and the Jacobian of the projection for the covariance: sets
/// out.per_tag, out.rms_px and out.covariance.
void Residuals(const Correspondences& c, const cv::Mat& K, const RvecTvec& pose,
               CellCalibration& out) {
  std::vector<cv::Point2d> projected;
  cv::Mat jacobian;
  cv::projectPoints(c.object, pose.rvec, pose.tvec, K, cv::noArray(), projected, jacobian);
  double sse = 0;
  for (size_t t = 0; t < out.tags_used.size(); ++t) {
    double tag_sse = 0;
    for (size_t k = 0; k < 4; ++k) {
      const cv::Point2d r = projected[4 * t + k] - c.image[4 * t + k];
      tag_sse += r.dot(r);
    }
    out.per_tag.push_back({out.tags_used[t], std::sqrt(tag_sse / 4)});
    sse += tag_sse;
  }
  const int n = static_cast<int>(c.image.size());
  out.rms_px = std::sqrt(sse / n);
  Eigen::MatrixXd J(2 * n, 6);
  for (int r = 0; r < 2 * n; ++r)
    for (int k = 0; k < 6; ++k) J(r, k) = jacobian.at<double>(r, k);
  const double dof = std::max(2 * n - 6, 1);
  const Eigen::Matrix<double, 6, 6> JtJ = J.transpose() * J;
  out.covariance = (sse / dof) * JtJ.inverse();
}

/// Propagate to the camera position c = -R^T t and orientation in the cell by finite differences:
/// sets out.position_sigma and out.rotation_sigma from out.covariance.
void PropagateToCamera(const RvecTvec& pose, CellCalibration& out) {
  Eigen::Matrix<double, 6, 1> x0;
  for (int i = 0; i < 3; ++i) x0[i] = pose.rvec.at<double>(i), x0[3 + i] = pose.tvec.at<double>(i);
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
}

/// Why a solved calibration is not reliable; empty when it is.
std::string UnreliableReason(const CellCalibration& out, const CellCalibrationParams& params) {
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
  return why.str();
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
  const cv::Mat K = CameraMatrix(camera);
  const Correspondences c = MatchBoardTags(detections, board, camera, K);
  out.tags_used = c.tags_used;
  out.tags_ignored = c.tags_ignored;
  if (out.tags_used.empty()) {
    out.reason = NoBoardTagReason(detections.tags.size(), out.tags_ignored);
    return out;
  }
  std::vector<cv::Mat> rvecs, tvecs;
  const int solutions = SolvePlanar(c, K, rvecs, tvecs);
  if (solutions < 1) {
    out.reason = "PnP found no pose";
    return out;
  }
  RvecTvec best = Refined(c, K, rvecs[0], tvecs[0]);
  out.solved = true;
  out.X_CK = FromRvecTvec(best.rvec, best.tvec).inverse();
  out.ambiguity = std::numeric_limits<double>::infinity();
  if (solutions > 1) ResolveAmbiguity(c, K, rvecs[1], tvecs[1], params, best, out);
  Residuals(c, K, best, out);
  PropagateToCamera(best, out);
  out.reason = UnreliableReason(out, params);
  out.reliable = out.reason.empty();
  return out;
}

}  // namespace stablegrasp::perception
