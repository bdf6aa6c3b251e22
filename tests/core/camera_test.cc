#include "core/camera.h"

#include <gtest/gtest.h>

namespace stablegrasp::core {
namespace {

TEST(CameraIntrinsics, MismatchNamesWhatDiffers) {
  const CameraIntrinsics a = CameraIntrinsics::Preset("640x480");
  EXPECT_EQ(a.Mismatch(a), "");
  CameraIntrinsics b = a;
  b.fx *= 1.001;  // within 0.5 %: the same camera
  EXPECT_EQ(a.Mismatch(b), "");
  b.fx = a.fx * 1.02;
  EXPECT_NE(a.Mismatch(b).find("fx"), std::string::npos);
  EXPECT_NE(a.Mismatch(CameraIntrinsics::Preset("1280x720")).find("image size 1280x720 vs 640x480"),
            std::string::npos);
}

}  // namespace
}  // namespace stablegrasp::core
