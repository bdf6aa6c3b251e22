#include "perception/tag_detection.h"

#include <apriltag/apriltag.h>
#include <apriltag/tag16h5.h>
#include <apriltag/tag25h9.h>
#include <apriltag/tag36h11.h>
#include <apriltag/tagStandard41h12.h>

#include <algorithm>

#include "core/error.h"

namespace stablegrasp::perception {

struct TagDetector::Impl {
  TagDetectorParams params;
  apriltag_family_t* family{nullptr};
  void (*destroy_family)(apriltag_family_t*){nullptr};
  apriltag_detector_t* detector{nullptr};
  ~Impl() {
    if (detector != nullptr) apriltag_detector_destroy(detector);
    if (family != nullptr) destroy_family(family);
  }
};

TagDetector::TagDetector(const TagDetectorParams& p) : impl_(std::make_unique<Impl>()) {
  core::ThrowInputErrorUnless(p.decimate == 0 || p.decimate >= 1.0,
                              "tag decimation must be 0 (automatic) or >= 1");
  core::ThrowInputErrorUnless(p.threads >= 1, "tag detector threads must be >= 1");
  core::ThrowInputErrorUnless(p.max_hamming >= 0 && p.max_hamming <= 3,
                              "max hamming must be in 0..3");
  impl_->params = p;
  if (p.family == "tag36h11")
    impl_->family = tag36h11_create(), impl_->destroy_family = tag36h11_destroy;
  else if (p.family == "tag25h9")
    impl_->family = tag25h9_create(), impl_->destroy_family = tag25h9_destroy;
  else if (p.family == "tag16h5")
    impl_->family = tag16h5_create(), impl_->destroy_family = tag16h5_destroy;
  else if (p.family == "tagStandard41h12")
    impl_->family = tagStandard41h12_create(), impl_->destroy_family = tagStandard41h12_destroy;
  else
    throw core::InputError("unknown tag family '" + p.family + "'");
  impl_->detector = apriltag_detector_create();
  apriltag_detector_add_family_bits(impl_->detector, impl_->family, std::max(p.max_hamming, 1));
  impl_->detector->nthreads = p.threads;
  impl_->detector->refine_edges = p.refine_edges;
}

TagDetector::~TagDetector() = default;

TagDetections TagDetector::Detect(const core::GrayImage& image) const {
  core::ThrowInputErrorUnless(!image.empty() && image.width > 0 && image.height > 0,
                              "the grey image is empty");
  const TagDetectorParams& p = impl_->params;
  const double decimate = p.decimate > 0 ? p.decimate : (image.width >= 1000 ? 2.0 : 1.0);
  impl_->detector->quad_decimate = static_cast<float>(decimate);
  impl_->detector->quad_sigma =
      static_cast<float>(p.blur >= 0 ? p.blur : (decimate > 1 ? 0.8 : 0.0));
  image_u8_t im{image.width, image.height, image.width, const_cast<uint8_t*>(image.data.data())};
  zarray_t* found = apriltag_detector_detect(impl_->detector, &im);
  TagDetections out;
  for (int i = 0; i < zarray_size(found); ++i) {
    apriltag_detection_t* det;
    zarray_get(found, i, &det);
    if (det->hamming > impl_->params.max_hamming ||
        det->decision_margin < impl_->params.min_decision_margin) {
      ++out.rejected;
      continue;
    }
    TagDetection t;
    t.id = det->id;
    t.hamming = det->hamming;
    t.decision_margin = det->decision_margin;
    // The library puts pixel centres at +0.5 (ARCHITECTURE.md); OpenCV at integers.
    for (int c = 0; c < 4; ++c)
      t.corners[static_cast<size_t>(c)] = Eigen::Vector2d(det->p[c][0] - 0.5, det->p[c][1] - 0.5);
    out.tags.push_back(t);
  }
  apriltag_detections_destroy(found);
  std::sort(out.tags.begin(), out.tags.end(),
            [](const auto& a, const auto& b) { return a.id < b.id; });
  return out;
}

}  // namespace stablegrasp::perception
