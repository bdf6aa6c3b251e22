#include "pipeline/report.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <map>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <optional>
#include <set>
#include <sstream>
#include <vector>

#include "core/error.h"
#include "datasets/json_io.h"

namespace stablegrasp::pipeline {

namespace fs = std::filesystem;
using nlohmann::json;

std::string Base64(const std::string& bytes) {
  static const char* kAlphabet = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  out.reserve((bytes.size() + 2) / 3 * 4);
  size_t i = 0;
  for (; i + 2 < bytes.size(); i += 3) {
    const uint32_t v = static_cast<uint32_t>(static_cast<unsigned char>(bytes[i])) << 16 |
                       static_cast<uint32_t>(static_cast<unsigned char>(bytes[i + 1])) << 8 |
                       static_cast<unsigned char>(bytes[i + 2]);
    for (int s = 18; s >= 0; s -= 6) out += kAlphabet[(v >> s) & 63];
  }
  const size_t rest = bytes.size() - i;
  if (rest > 0) {
    uint32_t v = static_cast<uint32_t>(static_cast<unsigned char>(bytes[i])) << 16;
    if (rest == 2) v |= static_cast<uint32_t>(static_cast<unsigned char>(bytes[i + 1])) << 8;
    out += kAlphabet[(v >> 18) & 63];
    out += kAlphabet[(v >> 12) & 63];
    out += rest == 2 ? kAlphabet[(v >> 6) & 63] : '=';
    out += '=';
  }
  return out;
}

namespace {

std::string Escape(const std::string& s) {
  std::string out;
  for (const char c : s) {
    switch (c) {
      case '<':
        out += "&lt;";
        break;
      case '>':
        out += "&gt;";
        break;
      case '&':
        out += "&amp;";
        break;
      case '"':
        out += "&quot;";
        break;
      default:
        out += c;
    }
  }
  return out;
}

std::string Num(double v, const char* fmt = "%.3g") {
  if (!std::isfinite(v)) return "-";
  char b[48];
  std::snprintf(b, sizeof(b), fmt, v);
  return b;
}

double NumberOr(const json& j, const char* key) { return datasets::NumberOr(j, key, std::nan("")); }

/// One object of a results folder, as the report shows it.
struct Row {
  std::string image;
  int index{0};
  std::string model;
  bool planned{false};  ///< A run result (else localize).
  bool found{false};
  bool grasped{false};
  std::optional<bool> held;  ///< At the truth, where evaluated.
  double ssm_mm{std::nan("")}, epsilon{std::nan("")}, ssm_kept{std::nan("")};
  double score{std::nan("")}, time_ms{std::nan("")};
  double rotation_deg{std::nan("")}, translation_mm{std::nan("")};
  int nodes{0}, reachable{0}, pick_pass{0};
  std::string reason, figure, figure_3d, figure_wrench;
  int severity() const {  // 0 worst
    if (planned) {
      if (grasped && held && !*held) return 0;
      if (!grasped) return 1;
      if (std::isfinite(ssm_kept) && ssm_kept < 0.8) return 2;
      return 3;
    }
    return found ? 3 : 1;
  }
};

struct Results {
  json summary;
  std::vector<json> scenes;
  json evaluation;  ///< null when `evaluate` has not run on it.
  std::vector<Row> rows;
  std::string command;
};

Results Load(const std::string& dir) {
  Results r;
  const fs::path root(dir);
  core::ThrowInputErrorUnless(fs::is_regular_file(root / "summary.json"),
                              "'" + dir + "' has no summary.json: not a localize or run output");
  r.summary = datasets::ReadJsonFile((root / "summary.json").string());
  r.command = r.summary.value("command", r.summary.contains("grasped") ? "run" : "localize");
  core::ThrowInputErrorUnless(
      r.command == "run" || r.command == "localize",
      "report shows localize and run outputs; '" + dir + "' is " + r.command + "'s");
  std::vector<fs::path> files;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(root / "scenes", ec))
    if (e.path().extension() == ".json" &&
        e.path().filename().string().find(".partial") == std::string::npos)
      files.push_back(e.path());
  std::sort(files.begin(), files.end());
  for (const fs::path& f : files) r.scenes.push_back(datasets::ReadJsonFile(f.string()));
  if (fs::is_regular_file(root / "evaluation.json"))
    r.evaluation = datasets::ReadJsonFile((root / "evaluation.json").string());
  for (const json& s : r.scenes) {
    if (!s.value("ok", false) || !s.contains("objects")) continue;
    const std::string image = s.value("image", std::string());
    for (size_t o = 0; o < s.at("objects").size(); ++o) {
      const json& j = s.at("objects")[o];
      Row row;
      row.image = image;
      row.index = static_cast<int>(o);
      row.planned = r.command == "run";
      row.found = j.value("found", false);
      row.model = row.found                      ? j.value("best_model", std::string("?"))
                  : j.value("model_free", false) ? "model-free"
                                                 : "unknown";
      row.grasped = j.value("grasped", false);
      row.ssm_mm = 1e3 * NumberOr(j, "ssm");
      row.epsilon = NumberOr(j, "epsilon");
      row.score = NumberOr(j, "score");
      row.pick_pass = datasets::IntOr(j, "pick_pass", 0);
      if (j.contains("timings_ms"))
        row.time_ms = NumberOr(j.at("timings_ms"), "total");
      else
        row.time_ms = NumberOr(j, "time_ms");
      if (j.contains("accessibility")) {
        row.nodes = j.at("accessibility").value("nodes", 0);
        row.reachable = j.at("accessibility").value("reachable", 0);
      }
      if (j.contains("at_truth")) {
        row.held = j.at("at_truth").value("holds_at_truth", false);
        row.ssm_kept = NumberOr(j.at("at_truth"), "ssm_kept");
        if (row.grasped && !*row.held)
          row.reason =
              "at the truth: " + j.at("at_truth").value("reason", std::string("not holding"));
      }
      if (j.contains("pose_error")) {
        row.rotation_deg = NumberOr(j.at("pose_error"), "rotation_deg");
        row.translation_mm = NumberOr(j.at("pose_error"), "translation_mm");
      }
      if (row.reason.empty())
        row.reason =
            j.value("grasp_reason", row.found ? std::string() : j.value("reason", std::string()));
      row.figure = j.value("figure", std::string());
      row.figure_wrench = j.value("figure_wrench", std::string());
      row.figure_3d = j.value("figure_3d", std::string());
      r.rows.push_back(row);
    }
  }
  return r;
}

// ---- SVG charts ------------------------------------------------------------------------------

// Every chart: 340 x 150 px, the x axis along the bottom labelled from `lo` to `hi`, the
// largest y value at the top left.
constexpr int kW = 340, kH = 150, kLeft = 36, kBottom = 24;

/// The chart's figure and caption, and the SVG's opening tag; "" when `n` is 0 (then the caller
/// returns `*empty` at once).
std::string ChartStart(const std::string& title, size_t n, std::string* empty) {
  const std::string head = "<figure class=\"chart\"><figcaption>" + Escape(title) + " (" +
                           std::to_string(n) + ")</figcaption><svg width=\"" + std::to_string(kW) +
                           "\" height=\"" + std::to_string(kH) + "\" role=\"img\">";
  if (n == 0) *empty = head + "<text x=\"10\" y=\"70\">no data</text></svg></figure>";
  return head;
}

std::string ChartEnd(double lo, double hi, const std::string& unit, const std::string& top) {
  std::ostringstream s;
  s << "<line x1=\"" << kLeft << "\" y1=\"" << kH - kBottom << "\" x2=\"" << kW - 4 << "\" y2=\""
    << kH - kBottom << "\" stroke=\"#333\"/>"
    << "<text x=\"" << kLeft << "\" y=\"" << kH - 6 << "\" font-size=\"11\">" << Num(lo)
    << "</text>"
    << "<text x=\"" << kW - 4 << "\" y=\"" << kH - 6 << "\" font-size=\"11\" text-anchor=\"end\">"
    << Num(hi) << " " << Escape(unit) << "</text>"
    << "<text x=\"2\" y=\"14\" font-size=\"11\">" << Escape(top) << "</text></svg></figure>";
  return s.str();
}

std::string Histogram(const std::vector<double>& v, const std::string& title,
                      const std::string& unit, int bins = 20) {
  std::string empty;
  std::ostringstream s;
  s << ChartStart(title, v.size(), &empty);
  if (v.empty()) return empty;
  const double lo = *std::min_element(v.begin(), v.end());
  double hi = *std::max_element(v.begin(), v.end());
  if (hi <= lo) hi = lo + 1e-9 + std::abs(lo) * 1e-6;
  std::vector<int> count(static_cast<size_t>(bins), 0);
  for (const double x : v)
    ++count[static_cast<size_t>(
        std::min<int>(bins - 1, static_cast<int>((x - lo) / (hi - lo) * bins)))];
  const int most = *std::max_element(count.begin(), count.end());
  const double bw = static_cast<double>(kW - kLeft - 6) / bins;
  for (int b = 0; b < bins; ++b) {
    const double bh =
        (kH - kBottom - 8) * count[static_cast<size_t>(b)] / static_cast<double>(most);
    s << "<rect x=\"" << Num(kLeft + b * bw, "%.1f") << "\" y=\"" << Num(kH - kBottom - bh, "%.1f")
      << "\" width=\"" << Num(bw - 1, "%.1f") << "\" height=\"" << Num(bh, "%.1f")
      << "\" fill=\"#4a7ab5\"><title>" << count[static_cast<size_t>(b)] << "</title></rect>";
  }
  s << ChartEnd(lo, hi, unit, std::to_string(most));
  return s.str();
}

std::string Cdf(std::vector<double> v, const std::string& title, const std::string& unit) {
  std::string empty;
  std::ostringstream s;
  s << ChartStart(title, v.size(), &empty);
  if (v.empty()) return empty;
  std::sort(v.begin(), v.end());
  const double hi = std::max(v.back(), 1e-9);
  s << "<polyline fill=\"none\" stroke=\"#b5524a\" stroke-width=\"2\" points=\"";
  for (size_t i = 0; i < v.size(); ++i) {
    const double x = kLeft + (kW - kLeft - 6) * v[i] / hi;
    const double y = (kH - kBottom) - (kH - kBottom - 8) * static_cast<double>(i + 1) / v.size();
    s << Num(x, "%.1f") << "," << Num(y, "%.1f") << " ";
  }
  s << "\"/>" << ChartEnd(0, hi, unit, "1.0");
  return s.str();
}

/// A figure as an <img> with a data URI: scaled to at most 560 px wide and JPEG-encoded (a top
/// view is 1.5 MB as PNG, about 60 kB so); "" when it cannot be read.
std::string Image(const fs::path& png, const std::string& alt) {
  if (!fs::is_regular_file(png)) return "";
  cv::Mat img = cv::imread(png.string(), cv::IMREAD_COLOR);
  if (img.empty()) return "";
  if (img.cols > 560)
    cv::resize(img, img, cv::Size(560, img.rows * 560 / img.cols), 0, 0, cv::INTER_AREA);
  std::vector<uchar> jpeg;
  if (!cv::imencode(".jpg", img, jpeg, {cv::IMWRITE_JPEG_QUALITY, 85})) return "";
  return "<img alt=\"" + Escape(alt) + "\" src=\"data:image/jpeg;base64," +
         Base64(std::string(jpeg.begin(), jpeg.end())) + "\">";
}

/// The headline numbers: evaluate's metrics where it ran, else the summary's.
std::map<std::string, double> Headline(const Results& r) {
  std::map<std::string, double> m;
  if (r.evaluation.is_object() && r.evaluation.contains("metrics"))
    for (const auto& [k, v] : r.evaluation.at("metrics").items())
      if (v.is_number() && k.rfind("latency.", 0) != 0) m[k] = v.get<double>();
  const json& s = r.summary;
  for (const char* k :
       {"scenes", "scenes_failed", "objects", "grasped", "holds_at_truth", "accessible_at_truth",
        "robust", "ground_truth_objects", "clusters", "found"})
    if (s.contains(k) && s[k].is_number()) m[std::string("summary.") + k] = s[k].get<double>();
  return m;
}

/// The page's head, its style and the line that says what it reports.
void WriteHead(const ReportParams& p, const Results& r, bool base,
               const ReportSummary& out, std::ostringstream& h) {
  h << "<!DOCTYPE html><html lang=\"en\"><head><meta charset=\"utf-8\"><title>stablegrasp report: "
    << Escape(p.results_dir) << "</title><style>"
    << "body{font-family:sans-serif;margin:24px;color:#222;background:#fff}"
    << "table{border-collapse:collapse;margin:8px 0 20px}td,th{border:1px solid #bbb;padding:3px "
       "7px;"
       "font-size:13px;text-align:right}th{background:#eef}td.l,th.l{text-align:left}"
    << ".bad{background:#fbe3e0}.good{background:#e3f6e0}.chart{display:inline-block;margin:6px}"
    << "figcaption{font-size:13px;font-weight:bold}.case{border:1px solid #ccc;margin:8px "
       "0;padding:8px}"
    << ".case img{max-width:420px;margin:4px;border:1px solid #ddd}</style></head><body>";
  h << "<h1>stablegrasp " << Escape(r.command) << " report</h1><p>Results <code>"
    << Escape(p.results_dir) << "</code>"
    << (base ? " against the baseline <code>" + Escape(p.baseline_dir) + "</code>" : "") << "; "
    << out.images << " images, " << out.objects << " objects. <small>"
    << Escape(r.summary.value("fingerprint", std::string())) << "</small></p>";

}

/// The headline metrics, beside the baseline's.
void WriteSummary(const Results& r, const std::optional<Results>& base, std::ostringstream& h) {
  const auto now = Headline(r);
  h << "<h2>Summary</h2><table id=\"summary\"><tr><th class=\"l\">metric</th><th>value</th>"
    << (base ? "<th>baseline</th><th>change</th>" : "") << "</tr>";
  const auto then = base ? Headline(*base) : std::map<std::string, double>{};
  for (const auto& [k, v] : now) {
    h << "<tr><td class=\"l\">" << Escape(k) << "</td><td>" << Num(v, "%.4g") << "</td>";
    if (base) {
      const auto it = then.find(k);
      if (it == then.end()) {
        h << "<td>-</td><td>-</td>";
      } else {
        const double d = v - it->second;
        h << "<td>" << Num(it->second, "%.4g") << "</td><td>" << (d > 0 ? "+" : "")
          << Num(d, "%.3g") << "</td>";
      }
    }
    h << "</tr>";
  }
  h << "</table>";
}

void WriteFailedImages(const Results& r, std::ostringstream& h) {
  if (r.summary.contains("scene_errors") || r.summary.contains("failures")) {
    const json& f =
        r.summary.contains("failures") ? r.summary.at("failures") : r.summary.at("scene_errors");
    if (!f.empty()) {
      h << "<h3>Failed images</h3><ul>";
      for (const json& e : f)
        h << "<li>"
          << Escape(e.is_string()
                        ? e.get<std::string>()
                        : e.value("image", std::string()) + ": " + e.value("error", std::string()))
          << "</li>";
      h << "</ul>";
    }
  }

}

/// Per model as identified (and, with an evaluation, per true model).
void WritePerModel(const Results& r, bool run, std::ostringstream& h) {
  struct ModelStats {
    int objects{0}, found{0}, grasped{0}, held{0}, evaluated{0};
    std::vector<double> ssm;
  };
  std::map<std::string, ModelStats> per_model;
  for (const Row& row : r.rows) {
    ModelStats& m = per_model[row.model];
    ++m.objects;
    m.found += row.found ? 1 : 0;
    m.grasped += row.grasped ? 1 : 0;
    if (row.held) ++m.evaluated, m.held += *row.held && row.grasped ? 1 : 0;
    if (row.grasped && std::isfinite(row.ssm_mm)) m.ssm.push_back(row.ssm_mm);
  }
  h << "<h2>Per model (as identified)</h2><table id=\"per-model\"><tr><th class=\"l\">model</th>"
       "<th>objects</th><th>posed</th>"
    << (run ? "<th>grasped</th><th>held at the truth</th><th>median SSM [mm]</th>" : "") << "</tr>";
  for (auto& [name, m] : per_model) {
    std::sort(m.ssm.begin(), m.ssm.end());
    h << "<tr><td class=\"l\">" << Escape(name) << "</td><td>" << m.objects << "</td><td>"
      << m.found << "</td>";
    if (run)
      h << "<td>" << m.grasped << "</td><td>" << (m.evaluated ? std::to_string(m.held) : "-")
        << "</td><td>" << (m.ssm.empty() ? "-" : Num(m.ssm[m.ssm.size() / 2], "%.2f")) << "</td>";
    h << "</tr>";
  }
  h << "</table>";
  if (r.evaluation.is_object() && r.evaluation.contains("per_model")) {
    h << "<table id=\"pose-per-model\"><tr><th class=\"l\">model (truth)</th><th>objects</th>"
         "<th>identified</th><th>recalled</th></tr>";
    for (const auto& [id, m] : r.evaluation.at("per_model").items())
      h << "<tr><td class=\"l\">" << Escape(m.value("name", id)) << "</td><td>"
        << m.value("objects", 0) << "</td><td>" << m.value("identified", 0) << "</td><td>"
        << m.value("recalled", 0) << "</td></tr>";
    h << "</table>";
  }

}

/// Latency per stage, the pose errors' CDFs, and for run the accepted grasps' quality.
void WriteCharts(const Results& r, bool run, std::ostringstream& h) {
  h << "<h2>Latency per stage (ms per image)</h2>";
  std::map<std::string, std::vector<double>> stages;
  for (const json& s : r.scenes)
    if (s.value("ok", false) && s.contains("timings_ms"))
      for (const auto& [k, v] : s.at("timings_ms").items())
        if (v.is_number()) stages[k].push_back(v.get<double>());
  for (const auto& [k, v] : stages) h << Histogram(v, k, "ms");
  h << "<h2>Pose errors</h2>";
  std::vector<double> rot, trans;
  if (r.evaluation.is_object() && r.evaluation.contains("per_object")) {
    for (const json& o : r.evaluation.at("per_object"))
      if (o.value("identified", false)) {
        const double rotation = NumberOr(o, "rotation_deg"), shift = NumberOr(o, "translation_mm");
        if (std::isfinite(rotation)) rot.push_back(rotation);
        if (std::isfinite(shift)) trans.push_back(shift);
      }
  } else {
    for (const Row& row : r.rows) {
      if (std::isfinite(row.rotation_deg)) rot.push_back(row.rotation_deg);
      if (std::isfinite(row.translation_mm)) trans.push_back(row.translation_mm);
    }
  }
  h << Cdf(rot, "rotation error CDF", "deg") << Cdf(trans, "translation error CDF", "mm");
  if (rot.empty())
    h << "<p>No ground truth evaluated (run <code>stablegrasp evaluate</code> first).</p>";
  if (run) {
    std::vector<double> ssm, eps;
    for (const Row& row : r.rows)
      if (row.grasped) {
        if (std::isfinite(row.ssm_mm)) ssm.push_back(row.ssm_mm);
        if (std::isfinite(row.epsilon)) eps.push_back(row.epsilon);
      }
    h << "<h2>Grasp quality (accepted grasps)</h2>" << Histogram(ssm, "SSM", "mm")
      << Histogram(eps, "epsilon", "");
  }

}

/// Worst cases first, with their figures.
void WriteWorstCases(const ReportParams& p, const Results& r, ReportSummary& out,
                     std::ostringstream& h) {
  std::vector<const Row*> order;
  for (const Row& row : r.rows) order.push_back(&row);
  std::stable_sort(order.begin(), order.end(), [](const Row* a, const Row* b) {
    if (a->severity() != b->severity()) return a->severity() < b->severity();
    if (a->planned)
      return (std::isfinite(a->ssm_mm) ? a->ssm_mm : 1e9) <
             (std::isfinite(b->ssm_mm) ? b->ssm_mm : 1e9);
    return (std::isfinite(a->score) ? a->score : -1) < (std::isfinite(b->score) ? b->score : -1);
  });
  const fs::path figures = fs::path(p.results_dir) / "figures";
  std::map<std::string, std::string> overlay_of;
  for (const json& s : r.scenes)
    if (s.contains("overlay")) overlay_of[s.value("image", std::string())] = s.at("overlay");
  std::set<std::string> overlays_shown;
  h << "<h2>Worst cases first</h2><section id=\"worst\">";
  int shown = 0;
  for (const Row* row : order) {
    if (shown >= 12 || (row->severity() == 3 && shown >= 3)) break;
    ++shown;
    h << "<div class=\"case\"><b>" << Escape(row->image) << " #" << row->index << " "
      << Escape(row->model) << "</b>: "
      << (row->planned
              ? (row->grasped
                     ? (row->held ? (*row->held ? "held at the truth" : "NOT holding at the truth")
                                  : "grasped")
                     : "no grasp")
              : (row->found ? "found" : "not found"))
      << (row->reason.empty() ? "" : " - " + Escape(row->reason)) << "<br>";
    // The paper's Fig. 4 (3D), Fig. 5 (top view) and Fig. 6 (wrench space) of this grasp.
    for (const std::string* f : {&row->figure_3d, &row->figure, &row->figure_wrench})
      if (out.figures < p.max_figures && !f->empty()) {
        const std::string img =
            Image(figures / *f, row->image + " object " + std::to_string(row->index));
        if (!img.empty()) h << img, ++out.figures;
      }
    const auto ov = overlay_of.find(row->image);
    if (out.figures < p.max_figures && ov != overlay_of.end() &&
        overlays_shown.insert(row->image).second) {
      const std::string img = Image(figures / ov->second, row->image + " overlay");
      if (!img.empty()) h << img, ++out.figures;
    }
    h << "</div>";
  }
  h << "</section>";

}

/// Table I style: every object.
void WriteObjects(const Results& r, bool run, std::ostringstream& h) {
  h << "<h2>Every object (Table I style)</h2><table id=\"objects\"><tr><th class=\"l\">image</th>"
       "<th>obj</th><th class=\"l\">model</th>"
    << (run ? "<th>nodes</th><th>reachable</th><th>SSM [mm]</th><th>epsilon</th><th>pass</th>"
              "<th>at the truth</th>"
            : "<th>score</th>")
    << "<th>rot [deg]</th><th>t [mm]</th><th>time [ms]</th><th class=\"l\">note</th></tr>";
  for (const Row& row : r.rows) {
    const bool bad = run ? (!row.grasped || (row.held && !*row.held)) : !row.found;
    h << "<tr" << (bad ? " class=\"bad\"" : "") << "><td class=\"l\">" << Escape(row.image)
      << "</td><td>" << row.index << "</td><td class=\"l\">" << Escape(row.model) << "</td>";
    if (run)
      h << "<td>" << row.nodes << "</td><td>" << row.reachable << "</td><td>"
        << Num(row.ssm_mm, "%.2f") << "</td><td>" << Num(row.epsilon, "%.4f") << "</td><td>"
        << row.pick_pass << "</td><td>" << (row.held ? (*row.held ? "held" : "no") : "-")
        << "</td>";
    else
      h << "<td>" << Num(row.score, "%.3f") << "</td>";
    h << "<td>" << Num(row.rotation_deg, "%.2f") << "</td><td>" << Num(row.translation_mm, "%.2f")
      << "</td><td>" << Num(row.time_ms, "%.1f") << "</td><td class=\"l\">" << Escape(row.reason)
      << "</td></tr>";
  }
  h << "</table>";

}

/// Differences to the baseline, object by object.
void WriteChanges(const Results& r, const Results& base, bool run, std::ostringstream& h) {
  std::map<std::pair<std::string, int>, const Row*> before;
  for (const Row& row : base.rows) before[{row.image, row.index}] = &row;
  h << "<h2>Changed against the baseline</h2><table id=\"baseline\"><tr><th "
       "class=\"l\">image</th>"
       "<th>obj</th><th class=\"l\">model</th><th class=\"l\">baseline</th><th "
       "class=\"l\">now</th></tr>";
  auto state = [&](const Row& x) {
    return run ? std::string(x.grasped
                                 ? (x.held ? (*x.held ? "held" : "grasped, not held") : "grasped")
                                 : "no grasp")
               : std::string(x.found ? "found " + x.model : "not found");
  };
  int changed = 0;
  for (const Row& row : r.rows) {
    const auto it = before.find({row.image, row.index});
    const std::string was = it == before.end() ? "-" : state(*it->second), is = state(row);
    if (was == is) continue;
    ++changed;
    h << "<tr><td class=\"l\">" << Escape(row.image) << "</td><td>" << row.index
      << "</td><td class=\"l\">" << Escape(row.model) << "</td><td class=\"l\">" << Escape(was)
      << "</td><td class=\"l\">" << Escape(is) << "</td></tr>";
  }
  h << "</table><p>" << changed << " objects changed.</p>";
}

ReportSummary WriteReportOf(const ReportParams& p) {
  core::ThrowInputErrorUnless(!p.results_dir.empty() && !p.out.empty(),
                              "report needs --results and --out");
  const Results r = Load(p.results_dir);
  std::optional<Results> base;
  if (!p.baseline_dir.empty()) base = Load(p.baseline_dir);
  ReportSummary out;
  out.images = static_cast<int>(r.scenes.size());
  out.objects = static_cast<int>(r.rows.size());
  const bool run = r.command == "run";
  std::ostringstream h;
  WriteHead(p, r, base.has_value(), out, h);
  WriteSummary(r, base, h);
  WriteFailedImages(r, h);
  WritePerModel(r, run, h);
  WriteCharts(r, run, h);
  WriteWorstCases(p, r, out, h);
  WriteObjects(r, run, h);
  if (base) WriteChanges(r, *base, run, h);
  h << "<p><small>Written by stablegrasp report; self-contained (no "
       "network).</small></p></body></html>\n";
  const std::string html = h.str();
  datasets::WriteTextFile(p.out, html);
  out.bytes = html.size();
  return out;
}

}  // namespace

ReportSummary WriteReport(const ReportParams& p) {
  // The report only reads: a JSON exception is a results file of another shape than ours (one
  // edited by hand, or another tool's), an input error, not an internal one.
  try {
    return WriteReportOf(p);
  } catch (const nlohmann::json::exception& e) {
    throw core::InputError("malformed results in '" + p.results_dir +
                           (p.baseline_dir.empty() ? "" : "' or '" + p.baseline_dir) +
                           "': " + e.what());
  }
}

}  // namespace stablegrasp::pipeline
