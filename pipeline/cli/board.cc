// `stablegrasp board`: a printable AprilTag board (PNG, optional PDF) and its JSON.

#include <cstdio>

#include "datasets/tag_board.h"
#include "pipeline/calibration_io.h"
#include "pipeline/cli/command.h"

namespace stablegrasp::cli {
namespace {

struct BoardOptions {
  std::string png, json, pdf, family = "tag36h11";
  int rows = 2, cols = 4, first = 0;
  double size = 0.05, pitch_x = 0.14, pitch_y = 0.25, dpi = 300;
};

int RunBoard(const BoardOptions& o) {
  const auto board =
      datasets::MakeTagGrid(o.rows, o.cols, o.size, o.pitch_x, o.pitch_y, o.family, o.first);
  const auto image = pipeline::RenderBoardImage(board, o.dpi);
  pipeline::WritePng(o.png, image);
  pipeline::WriteBoard(o.json, board);
  if (!o.pdf.empty()) pipeline::WritePdf(o.pdf, image, o.dpi);
  std::printf("wrote %s (%dx%d px at %.0f dpi = %.1f x %.1f mm) and %s\n", o.png.c_str(),
              image.width, image.height, o.dpi, image.width * 25.4 / o.dpi,
              image.height * 25.4 / o.dpi, o.json.c_str());
  return kExitOk;
}

}  // namespace

Command AddBoard(CLI::App& app) {
  auto o = std::make_shared<BoardOptions>();
  auto* board = app.add_subcommand(
      "board", "Write a printable AprilTag board (PNG, optional PDF) and its JSON");
  board->footer(kExitCodes);
  board->add_option("--out", o->png, "Board image (PNG)")->required();
  board->add_option("--json", o->json, "Board description to write")->required();
  board->add_option("--pdf", o->pdf, "Also write a PDF at the physical size");
  board->add_option("--family", o->family, "Tag family")->capture_default_str();
  board->add_option("--rows", o->rows, "Rows of tags")->capture_default_str();
  board->add_option("--cols", o->cols, "Columns of tags")->capture_default_str();
  board->add_option("--tag-size", o->size, "Black-border square side, m")->capture_default_str();
  board->add_option("--pitch-x", o->pitch_x, "Tag centre spacing along x (the belt), m")
      ->capture_default_str();
  board->add_option("--pitch-y", o->pitch_y, "Tag centre spacing along y, m")
      ->capture_default_str();
  board->add_option("--first-id", o->first, "Id of the first tag")->capture_default_str();
  board->add_option("--dpi", o->dpi, "Print resolution")->capture_default_str();
  return {board, [o] { return RunBoard(*o); }};
}

}  // namespace stablegrasp::cli
