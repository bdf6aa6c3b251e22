#include "perception/intrinsics_calibration.h"

#include <map>
#include <opencv2/calib3d.hpp>

namespace stablegrasp::perception {

IntrinsicsCalibration CalibrateIntrinsics(const std::vector<TagDetections>& views,
                                          const datasets::TagBoard& board, int width, int height,
                                          bool distortion) {
  datasets::ValidateBoard(board);
  IntrinsicsCalibration out;
  std::map<int, const datasets::BoardTag*> on_board;
  for (const auto& t : board.tags) on_board[t.id] = &t;
  const auto corners_T = datasets::TagCorners_T(board.tag_size);
  std::vector<std::vector<cv::Point3f>> object;
  std::vector<std::vector<cv::Point2f>> image;
  for (const auto& v : views) {
    std::vector<cv::Point3f> o;
    std::vector<cv::Point2f> p;
    for (const auto& d : v.tags) {
      const auto it = on_board.find(d.id);
      if (it == on_board.end()) continue;
      for (int c = 0; c < 4; ++c) {
        const Eigen::Vector3d q = it->second->X_CT * corners_T[static_cast<size_t>(c)];
        o.emplace_back(static_cast<float>(q.x()), static_cast<float>(q.y()),
                       static_cast<float>(q.z()));
        p.emplace_back(static_cast<float>(d.corners[static_cast<size_t>(c)].x()),
                       static_cast<float>(d.corners[static_cast<size_t>(c)].y()));
      }
    }
    if (o.size() < 8) continue;
    object.push_back(o);
    image.push_back(p);
  }
  out.views_used = static_cast<int>(object.size());
  if (out.views_used < 3) {
    out.reason = "intrinsics need at least 3 views with 2 or more board tags, got " +
                 std::to_string(out.views_used);
    return out;
  }
  cv::Mat K = cv::Mat::eye(3, 3, CV_64F), dist = cv::Mat::zeros(1, 5, CV_64F);
  std::vector<cv::Mat> rvecs, tvecs;
  int flags = 0;
  if (!distortion)
    flags |= cv::CALIB_FIX_K1 | cv::CALIB_FIX_K2 | cv::CALIB_FIX_K3 | cv::CALIB_ZERO_TANGENT_DIST;
  out.rms_px =
      cv::calibrateCamera(object, image, cv::Size(width, height), K, dist, rvecs, tvecs, flags);
  out.camera.width = width, out.camera.height = height;
  out.camera.fx = K.at<double>(0, 0), out.camera.fy = K.at<double>(1, 1);
  out.camera.cx = K.at<double>(0, 2), out.camera.cy = K.at<double>(1, 2);
  for (int i = 0; i < 5; ++i) out.camera.distortion[static_cast<size_t>(i)] = dist.at<double>(i);
  out.solved = true;
  return out;
}

}  // namespace stablegrasp::perception
