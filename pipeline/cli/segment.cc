// `stablegrasp segment`: the support plane and the segments of every image of a dataset.

#include "pipeline/segment.h"

#include <algorithm>
#include <cstdio>

#include "perception/sensor_profile.h"
#include "pipeline/calibration_io.h"
#include "pipeline/cli/dataset_options.h"

namespace stablegrasp::cli {
namespace {

struct SegmentOptions {
  pipeline::SegmentParams params;
  std::string calibration, sensor = "kinect-v1";
  BatchOptions batch;
};

int RunSegment(SegmentOptions& o, const Invocation& invocation) {
  pipeline::SegmentParams& seg = o.params;
  PrepareBatch(o.batch, invocation, seg.dataset_dir, seg.split, false);
  if (!o.calibration.empty()) {
    seg.frame.calibration = pipeline::ReadCalibration(o.calibration);
    seg.frame.calibration_path = o.calibration;
  }
  seg.segmentation.sensor = perception::SensorProfile::Named(o.sensor);
  ProgressBar bar("segment");
  o.batch.batch.progress = std::ref(bar);
  const auto r = pipeline::SegmentDataset(seg, o.batch.batch);
  std::printf("%d images (%d failed), %.1f s (%.1f ms per image); wrote %s/labels/\n", r.images,
              r.failed, r.seconds, 1e3 * r.seconds / std::max(1, r.images), seg.out_dir.c_str());
  PrintFailures(r.failures);
  return BatchExit(r.internal_errors, r.failed == 0);
}

}  // namespace

Command AddSegment(CLI::App& app, const Invocation& invocation) {
  auto o = std::make_shared<SegmentOptions>();
  pipeline::SegmentParams& seg = o->params;
  auto* segment = app.add_subcommand(
      "segment", "The support plane and the segments of every image of a dataset (label PNGs)");
  segment->footer(kExitCodes);
  segment->add_option("--dataset", seg.dataset_dir, "BOP-layout dataset")->required();
  segment->add_option("--out", seg.out_dir, "Output folder")->required();
  segment->add_option("--calibration", o->calibration,
                      "calibration.json: a fixed camera's pose in the cell");
  AddImageOptions(segment, seg.split, seg.targets, seg.frame);
  AddSegmenterOptions(segment, seg.segmentation);
  segment
      ->add_option("--mode", seg.mode,
                   "convex: one label per segment (an object: cut at depth edges and concave "
                   "boundaries, a stacked box apart); connected: touching segments together")
      ->check(CLI::IsMember({"convex", "connected"}))
      ->capture_default_str();
  segment->add_option("--sensor", o->sensor, "Depth sensor profile for the thresholds")
      ->capture_default_str();
  AddBatchOptions(segment, o->batch);
  return {segment, [o, invocation] { return RunSegment(*o, invocation); }};
}

}  // namespace stablegrasp::cli
