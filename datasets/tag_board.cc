#include "datasets/tag_board.h"

#include <apriltag/apriltag.h>
#include <apriltag/tag16h5.h>
#include <apriltag/tag25h9.h>
#include <apriltag/tag36h11.h>
#include <apriltag/tagStandard41h12.h>

#include <algorithm>
#include <cmath>
#include <functional>
#include <memory>

#include "core/error.h"

namespace stablegrasp::datasets {
namespace {

using FamilyPtr = std::unique_ptr<apriltag_family_t, std::function<void(apriltag_family_t*)>>;

FamilyPtr CreateFamily(const std::string& name) {
  if (name == "tag36h11") return FamilyPtr(tag36h11_create(), tag36h11_destroy);
  if (name == "tag25h9") return FamilyPtr(tag25h9_create(), tag25h9_destroy);
  if (name == "tag16h5") return FamilyPtr(tag16h5_create(), tag16h5_destroy);
  if (name == "tagStandard41h12")
    return FamilyPtr(tagStandard41h12_create(), tagStandard41h12_destroy);
  throw core::InputError("unknown tag family '" + name +
                         "': use tag36h11, tag25h9, tag16h5 or tagStandard41h12");
}

}  // namespace

core::GrayImage TagBitmap(const std::string& family, int id, int* border_cells) {
  FamilyPtr fam = CreateFamily(family);
  core::ThrowInputErrorUnless(id >= 0 && static_cast<uint32_t>(id) < fam->ncodes,
                              "tag id " + std::to_string(id) + " is not in " + family + " (0.." +
                                  std::to_string(fam->ncodes - 1) + ")");
  image_u8_t* im = apriltag_to_image(fam.get(), id);
  core::GrayImage out(im->width, im->height);
  for (int y = 0; y < im->height; ++y)
    for (int x = 0; x < im->width; ++x) out.at(x, y) = im->buf[y * im->stride + x];
  image_u8_destroy(im);
  if (border_cells != nullptr) *border_cells = fam->width_at_border;
  return out;
}

std::array<Eigen::Vector3d, 4> TagCorners_T(double s) {
  return {Eigen::Vector3d(-s / 2, s / 2, 0), Eigen::Vector3d(s / 2, s / 2, 0),
          Eigen::Vector3d(s / 2, -s / 2, 0), Eigen::Vector3d(-s / 2, -s / 2, 0)};
}

TagBoard MakeTagGrid(int rows, int cols, double tag_size, double pitch_x, double pitch_y,
                     const std::string& family, int first_id) {
  core::ThrowInputErrorUnless(rows >= 1 && cols >= 1,
                              "a tag grid needs at least one row and one column");
  TagBoard board;
  board.family = family;
  board.tag_size = tag_size;
  // Face up: x_T = x_C, y_T = -y_C, z_T = -z_C (z into the tag, i.e. into the belt).
  const Eigen::Matrix3d R = Eigen::Vector3d(1, -1, -1).asDiagonal();
  int id = first_id;
  for (int r = 0; r < rows; ++r)
    for (int c = 0; c < cols; ++c) {
      BoardTag tag;
      tag.id = id++;
      tag.X_CT.linear() = R;
      tag.X_CT.translation() =
          Eigen::Vector3d((c - 0.5 * (cols - 1)) * pitch_x, (0.5 * (rows - 1) - r) * pitch_y, 0);
      board.tags.push_back(tag);
    }
  ValidateBoard(board);
  return board;
}

void ValidateBoard(const TagBoard& board) {
  core::ThrowInputErrorUnless(std::isfinite(board.tag_size) && board.tag_size > 0,
                              "tag size must be positive, got " + std::to_string(board.tag_size));
  core::ThrowInputErrorUnless(!board.tags.empty(), "the board has no tags");
  FamilyPtr fam = CreateFamily(board.family);
  std::vector<int> ids;
  for (const auto& t : board.tags) {
    core::ThrowInputErrorUnless(t.id >= 0 && static_cast<uint32_t>(t.id) < fam->ncodes,
                                "tag id " + std::to_string(t.id) + " is not in " + board.family);
    core::ThrowInputErrorUnless(std::find(ids.begin(), ids.end(), t.id) == ids.end(),
                                "tag id " + std::to_string(t.id) + " appears twice on the board");
    core::ThrowInputErrorUnless(t.X_CT.matrix().allFinite(),
                                "tag " + std::to_string(t.id) + " has a non-finite pose");
    ids.push_back(t.id);
  }
}

BoardTexture::BoardTexture(const TagBoard& board) {
  for (const auto& t : board.tags) {
    Tag tag;
    int border = 0;
    tag.bitmap = TagBitmap(board.family, t.id, &border);
    tag.cell = board.tag_size / border;
    tag.X_TC = t.X_CT.inverse();
    tags_.push_back(std::move(tag));
  }
}

float BoardTexture::Sample(const Eigen::Vector3d& p_C) const {
  for (const auto& t : tags_) {
    const Eigen::Vector3d p = t.X_TC * p_C;
    const double half = 0.5 * t.bitmap.width * t.cell;
    if (std::abs(p.x()) >= half || std::abs(p.y()) >= half) continue;
    const int col = static_cast<int>(std::floor((p.x() + half) / t.cell));
    const int row = static_cast<int>(std::floor((p.y() + half) / t.cell));
    return t.bitmap.at(std::min(col, t.bitmap.width - 1), std::min(row, t.bitmap.height - 1)) /
           255.0f;
  }
  return -1.0f;
}

}  // namespace stablegrasp::datasets
