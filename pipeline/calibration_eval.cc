#include "pipeline/calibration_eval.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>

#include "core/stats.h"
#include "simulation/scene.h"
#include "perception/cell_calibration.h"

namespace stablegrasp::pipeline {
namespace {

using core::Median;

/// The first `count` tags of a 2 x 4 board, spread: corners first.
datasets::TagBoard Subset(const datasets::TagBoard& board, int count) {
  static const int order[] = {0, 7, 3, 4, 1, 6, 2, 5};
  datasets::TagBoard out = board;
  out.tags.clear();
  for (int i = 0; i < std::min<int>(count, static_cast<int>(board.tags.size())); ++i)
    out.tags.push_back(
        board.tags[static_cast<size_t>(order[i % 8] % static_cast<int>(board.tags.size()))]);
  return out;
}

}  // namespace

std::vector<CalibrationEvalRow> EvaluateCalibration(int scenes, uint64_t seed,
                                                    const std::vector<std::string>& cameras,
                                                    const std::vector<int>& tag_counts,
                                                    const std::vector<double>& noise_levels) {
  const std::vector<geometry::PreparedModel> models = simulation::PrepareCatalogue("closures");
  const perception::TagDetector detector;
  std::vector<CalibrationEvalRow> rows;
  for (const auto& camera : cameras)
    for (const double noise : noise_levels) {
      std::vector<CalibrationEvalRow> by_tags(tag_counts.size());
      std::vector<std::vector<double>> te(tag_counts.size()), re(tag_counts.size()),
          sig(tag_counts.size()), ms(tag_counts.size());
      for (int s = 0; s < scenes; ++s) {
        simulation::SceneParams p;
        p.camera = camera;
        core::Rng rng(seed * 7919 + static_cast<uint64_t>(s));
        const datasets::Scene scene = simulation::ComposeScene(models, p, rng);
        simulation::DepthNoiseParams none;
        none.enabled = false;
        const datasets::SceneFrame frame =
            simulation::RenderScene(scene, models, none, rng, p.gray_blur_px, noise);
        for (size_t t = 0; t < tag_counts.size(); ++t) {
          const auto start = std::chrono::steady_clock::now();
          const perception::TagDetections d = detector.Detect(frame.gray);
          const perception::CellCalibration c =
              perception::CalibrateCell(d, Subset(scene.board, tag_counts[t]), scene.camera);
          ms[t].push_back(
              std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start)
                  .count());
          by_tags[t].scenes++;
          if (!c.solved) continue;
          by_tags[t].solved++;
          by_tags[t].reliable += c.reliable ? 1 : 0;
          te[t].push_back(1e3 * (c.X_CK.translation() - scene.X_CK.translation()).norm());
          re[t].push_back(
              Eigen::AngleAxisd(c.X_CK.linear() * scene.X_CK.linear().transpose()).angle() * 180 /
              M_PI);
          sig[t].push_back(1e3 * c.position_sigma.norm());
        }
      }
      for (size_t t = 0; t < tag_counts.size(); ++t) {
        CalibrationEvalRow r = by_tags[t];
        r.camera = camera;
        r.tags = tag_counts[t];
        r.gray_noise = noise;
        r.median_translation_mm = Median(te[t]);
        r.median_rotation_deg = Median(re[t]);
        r.median_sigma_mm = Median(sig[t]);
        r.median_time_ms = Median(ms[t]);
        rows.push_back(r);
      }
    }
  return rows;
}

std::string FormatCalibrationEval(const std::vector<CalibrationEvalRow>& rows) {
  std::string out =
      "camera     tags  noise  scenes  solved  reliable  trans err [mm]  rot err [deg]  sigma [mm] "
      " time [ms]\n";
  char line[200];
  for (const auto& r : rows) {
    std::snprintf(
        line, sizeof(line), "%-9s  %4d  %5.1f  %6d  %6d  %8d  %14.3f  %13.4f  %10.3f  %9.1f\n",
        r.camera.c_str(), r.tags, r.gray_noise, r.scenes, r.solved, r.reliable,
        r.median_translation_mm, r.median_rotation_deg, r.median_sigma_mm, r.median_time_ms);
    out += line;
  }
  return out +
         "(medians over scenes; errors of the camera position and orientation against the truth)\n";
}

}  // namespace stablegrasp::pipeline
