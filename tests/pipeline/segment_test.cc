// The segmentation scorer against hand-made label images, and `stablegrasp segment` on the real
// Kinect scans of ../shared/real/osd-learn (the issue's target: >= 90 % of the labelled segments
// matched at IoU >= 0.5).

#include "datasets/label_png.h"
#include "evaluation/segmentation.h"
#include "pipeline/segment.h"

#include <gtest/gtest.h>

#include <filesystem>

#include "core/error.h"
#include "datasets/json_io.h"
#include "tests/test_util.h"

namespace stablegrasp::pipeline {
namespace {

namespace fs = std::filesystem;
using datasets::ReadLabelPng;
using datasets::WriteLabelPng;
using evaluation::EvaluateSegmentation;
using evaluation::SceneKinds;
using evaluation::ScoreSegmentation;
using evaluation::SegmentationEvaluation;
using evaluation::SegmentationScore;

/// A 20 x 10 image: truth segment 1 is x < 10, segment 2 is x >= 10 (rows 0..9).
core::Image<int32_t> Halves() {
  core::Image<int32_t> t(20, 10, 0);
  for (int y = 0; y < 10; ++y)
    for (int x = 0; x < 20; ++x) t.at(x, y) = x < 10 ? 1 : 2;
  return t;
}

TEST(ScoreSegmentation, PerfectMergedSplitShiftedAndEmpty) {
  const core::Image<int32_t> truth = Halves();
  // The same segments under other ids: everything matched, IoU 1.
  core::Image<int32_t> same = truth;
  for (auto& l : same.data) l = l == 1 ? 7 : 3;
  SegmentationScore s = ScoreSegmentation(truth, same);
  EXPECT_EQ(s.segments, 2);
  EXPECT_EQ(s.matched, 2);
  EXPECT_DOUBLE_EQ(s.mean_iou(), 1.0);
  EXPECT_EQ(s.over_segmented + s.under_segmented, 0);
  // One label over both: each truth segment has IoU 0.5 exactly (matched), and it is under-
  // segmentation.
  core::Image<int32_t> merged(20, 10, 1);
  s = ScoreSegmentation(truth, merged);
  EXPECT_EQ(s.matched, 2);
  EXPECT_DOUBLE_EQ(s.mean_iou(), 0.5);
  EXPECT_EQ(s.under_segmented, 1);
  // Segment 1 split into two halves of 5 columns: IoU 0.5 each, over-segmented.
  core::Image<int32_t> split = truth;
  for (int y = 0; y < 10; ++y)
    for (int x = 5; x < 10; ++x) split.at(x, y) = 9;
  s = ScoreSegmentation(truth, split);
  EXPECT_EQ(s.over_segmented, 1);
  EXPECT_EQ(s.matched, 2);  // 50 of 100 pixels, no extra: IoU 0.5
  // Shifted by 6 columns: segment 1 meets the first label on 4 columns (IoU 40/160), segment 2
  // the first on 6 (60/140) and the second on 4 (40/100): nothing reaches 0.5.
  core::Image<int32_t> shifted(20, 10, 0);
  for (int y = 0; y < 10; ++y)
    for (int x = 6; x < 20; ++x) shifted.at(x, y) = x < 16 ? 1 : 2;
  s = ScoreSegmentation(truth, shifted);
  EXPECT_EQ(s.matched, 0);
  EXPECT_NEAR(s.mean_iou(), 0.5 * (40.0 / 160.0 + 60.0 / 140.0), 1e-12);
  // Nothing predicted: nothing matched (the metric can fail).
  s = ScoreSegmentation(truth, core::Image<int32_t>(20, 10, 0));
  EXPECT_EQ(s.matched, 0);
  EXPECT_EQ(s.recall(), 0.0);
  EXPECT_THROW(ScoreSegmentation(truth, core::Image<int32_t>(10, 10, 0)), core::InputError);
}

/// The score's weighted overlap and over- and under-segmentation rates, each as worked by hand.
void ExpectRates(const SegmentationScore& s, double weighted_overlap, double over, double under) {
  EXPECT_DOUBLE_EQ(s.weighted_overlap(), weighted_overlap);
  EXPECT_DOUBLE_EQ(s.over_segmentation_rate(), over);
  EXPECT_DOUBLE_EQ(s.under_segmentation_rate(), under);
}

// The pixel rates against the same cases worked by hand: a perfect labelling, one label over both
// halves (each truth segment's best IoU 0.5; every pixel of the other half extra), and the left
// half split in two (a quarter of the truth pixels outside their best segment).
TEST(ScoreSegmentation, WeightedOverlapAndTheOverAndUnderSegmentationRates) {
  const core::Image<int32_t> truth = Halves();
  SegmentationScore s = ScoreSegmentation(truth, truth);
  EXPECT_DOUBLE_EQ(s.truth_pixels, 200);
  ExpectRates(s, 1.0, 0.0, 0.0);
  ExpectRates(ScoreSegmentation(truth, core::Image<int32_t>(20, 10, 1)), 0.5, 0.0, 1.0);
  core::Image<int32_t> split = truth;
  for (int y = 0; y < 10; ++y)
    for (int x = 5; x < 10; ++x) split.at(x, y) = 9;
  ExpectRates(ScoreSegmentation(truth, split), 0.75, 0.25, 0.0);
  // Nothing predicted: every truth pixel missed.
  s = ScoreSegmentation(truth, core::Image<int32_t>(20, 10, 0));
  EXPECT_DOUBLE_EQ(s.over_segmentation_rate(), 1.0);
  EXPECT_DOUBLE_EQ(s.weighted_overlap(), 0.0);
  // Pooling adds pixels, not rates.
  SegmentationScore pooled = ScoreSegmentation(truth, truth);
  pooled += ScoreSegmentation(truth, split);
  EXPECT_DOUBLE_EQ(pooled.over_segmentation_rate(), 50.0 / 400);
}

TEST(SceneKinds, FromAFileOfRangesOrTheGeneratorsClutter) {
  testing::TempDir dir;
  fs::create_directories(dir.File("ds"));
  datasets::WriteJsonFile(dir.File("kinds.json"), {{"boxes", {"0-2", 7}}, {"piles", {"3-4"}}});
  const SceneKinds k(dir.File("ds"), dir.File("kinds.json"));
  EXPECT_EQ(k.Of(0), "boxes");
  EXPECT_EQ(k.Of(2), "boxes");
  EXPECT_EQ(k.Of(7), "boxes");
  EXPECT_EQ(k.Of(4), "piles");
  EXPECT_EQ(k.Of(5), "other");
  datasets::WriteJsonFile(dir.File("twice.json"), {{"a", {"0-3"}}, {"b", {3}}});
  EXPECT_THROW(SceneKinds(dir.File("ds"), dir.File("twice.json")), core::InputError);
  datasets::WriteJsonFile(dir.File("bad.json"), {{"a", {"3-1"}}});
  EXPECT_THROW(SceneKinds(dir.File("ds"), dir.File("bad.json")), core::InputError);
  datasets::WriteJsonFile(dir.File("bad2.json"), {{"a", "0-3"}});
  EXPECT_THROW(SceneKinds(dir.File("ds"), dir.File("bad2.json")), core::InputError);
  EXPECT_EQ(SceneKinds(dir.File("ds")).Of(3), "all");  // no dataset_info.json
  datasets::WriteJsonFile(dir.File("ds/dataset_info.json"), {{"clutter", 0.5}});
  EXPECT_EQ(SceneKinds(dir.File("ds")).Of(3), "touching");
  datasets::WriteJsonFile(dir.File("ds/dataset_info.json"), {{"clutter", 0.0}});
  EXPECT_EQ(SceneKinds(dir.File("ds")).Of(3), "separated");
}

TEST(ScoreSegmentation, LabelPngsRoundTripSixteenBits) {
  testing::TempDir dir;
  core::Image<int32_t> l(7, 5, 0);
  l.at(3, 2) = 40000;
  l.at(6, 4) = 1;
  WriteLabelPng(dir.File("l.png"), l);
  EXPECT_EQ(ReadLabelPng(dir.File("l.png")).data, l.data);
  l.at(0, 0) = 70000;
  EXPECT_THROW(WriteLabelPng(dir.File("big.png"), l), core::InputError);
  EXPECT_FALSE(fs::exists(dir.File("big.png")));
  EXPECT_THROW(ReadLabelPng(dir.File("none.png")), core::InputError);
}

/// The real scans beside the project (CI copies shared/ beside the clone).
std::string OsdLearn() {
  const fs::path p = fs::path(STABLEGRASP_SOURCE_DIR) / ".." / "shared" / "real" / "osd-learn";
  return fs::exists(p / "test") ? p.string() : std::string();
}

TEST(SegmentOsd, RealKinectScansReachTheIssuesRecall) {
  const std::string osd = OsdLearn();
  if (osd.empty()) GTEST_SKIP() << "../shared/real/osd-learn is not beside the project";
  testing::TempDir dir;
  SegmentParams p;
  p.dataset_dir = osd;
  p.out_dir = dir.File("out");
  const BatchSummary b = SegmentDataset(p);
  EXPECT_EQ(b.images, 45);
  EXPECT_EQ(b.failed, 0) << b.failures.dump();
  const SegmentationEvaluation e = EvaluateSegmentation(osd, p.out_dir);
  EXPECT_EQ(e.images, 45);
  EXPECT_GE(e.pooled.recall(), 0.9) << e.table;
  EXPECT_GE(e.pooled.mean_iou(), 0.85) << e.table;
  // Touching surfaces kept together (no crease cut) lose stacked and touching boxes: lower.
  SegmentParams connected = p;
  connected.mode = "connected";
  connected.out_dir = dir.File("connected");
  SegmentDataset(connected);
  const SegmentationEvaluation c = EvaluateSegmentation(osd, connected.out_dir);
  EXPECT_LT(c.pooled.recall(), e.pooled.recall() - 0.05) << c.table;
  // Each image's JSON lists one cluster per label, in label order, with the frame's source.
  const auto j = testing::ReadJson(dir.File("out/scenes/000017_000000.json"));
  ASSERT_TRUE(j["ok"].get<bool>()) << j.dump();
  EXPECT_EQ(j["cell_frame"]["source"], "plane");
  const core::Image<int32_t> labels = ReadLabelPng(dir.File("out/labels/000017_000000.png"));
  int most = 0;
  for (int l : labels.data) most = std::max(most, l);
  ASSERT_EQ(static_cast<int>(j["clusters"].size()), most);
  for (size_t k = 0; k < j["clusters"].size(); ++k) {
    int pixels = 0;
    for (int l : labels.data) pixels += l == static_cast<int>(k + 1) ? 1 : 0;
    EXPECT_EQ(j["clusters"][k]["pixels"].get<int>(), pixels);
    EXPECT_GT(j["clusters"][k]["height"].get<double>(), 0.0);
  }
}

TEST(SegmentCli, BadImagesAreReportedAndTheRestGoesOn) {
  const std::string osd = OsdLearn();
  if (osd.empty()) GTEST_SKIP() << "../shared/real/osd-learn is not beside the project";
  testing::TempDir dir;
  // Three real scenes: one as it is, one without its depth file, one whose depth is its label
  // image (no plane in view).
  fs::create_directories(dir.File("ds/test"));
  for (const char* s : {"000000", "000001", "000002"})
    fs::copy(fs::path(osd) / "test" / s, dir.File(std::string("ds/test/") + s),
             fs::copy_options::recursive);
  fs::remove(dir.File("ds/test/000001/depth/000000.png"));
  fs::copy_file(dir.File("ds/test/000000/labels/000000.png"),
                dir.File("ds/test/000002/depth/000000.png"),
                fs::copy_options::overwrite_existing);  // labels as depth: no plane
  const auto r = testing::RunCli("segment --dataset " + dir.File("ds") + " --out " + dir.File("o"));
  EXPECT_EQ(r.code, 1) << r.out;
  const auto ok = testing::ReadJson(dir.File("o/scenes/000000_000000.json"));
  EXPECT_TRUE(ok["ok"].get<bool>()) << ok.dump();
  EXPECT_TRUE(fs::exists(dir.File("o/labels/000000_000000.png")));
  const auto missing = testing::ReadJson(dir.File("o/scenes/000001_000000.json"));
  EXPECT_FALSE(missing["ok"].get<bool>());
  EXPECT_NE(missing["error"].get<std::string>().find("depth"), std::string::npos) << missing.dump();
  const auto summary = testing::ReadJson(dir.File("o/summary.json"));
  EXPECT_EQ(summary["images"].get<int>(), 3);
  EXPECT_GE(summary["failed"].get<int>(), 1);
  const auto bad = testing::RunCli("segment --dataset " + dir.File("ds") + " --out " +
                                   dir.File("o2") + " --cell-frame nowhere");
  EXPECT_EQ(bad.code, 1) << bad.out;  // every image refused, each with the reason
  EXPECT_NE(
      testing::ReadJson(dir.File("o2/scenes/000000_000000.json"))["error"].get<std::string>().find(
          "unknown --cell-frame"),
      std::string::npos);
}

}  // namespace
}  // namespace stablegrasp::pipeline
