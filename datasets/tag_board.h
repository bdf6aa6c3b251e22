#pragma once
/// @file AprilTag boards lying in the cell: layout, tag bitmaps (AprilTag library) and corners.
///
/// Tag frame T follows the AprilTag library: origin at the tag centre, x right and y down in the
/// printed image, z into the tag. `tag_size` is the side of the black-border square (m).

#include <array>
#include <string>
#include <vector>

#include "core/image.h"
#include "core/types.h"

namespace stablegrasp::datasets {

struct BoardTag {
  int id{0};
  core::Pose X_CT{core::Pose::Identity()};  ///< Pose of the tag in the cell.
};

struct TagBoard {
  std::string family{"tag36h11"};
  double tag_size{0.05};  ///< m, black-border square.
  std::vector<BoardTag> tags;
};

/// A tag's bitmap including its white border: one pixel per cell, 0 black and 255 white.
/// `border_cells` receives the width of the black square in cells (8 for tag36h11 of 10).
/// @throws core::InputError for an unknown family or an id outside it.
core::GrayImage TagBitmap(const std::string& family, int id, int* border_cells = nullptr);

/// The four black-square corners in the tag frame, in the order of AprilTag's detections
/// (p[0] = (-s/2, +s/2), then counter-clockwise in the image: (+,+), (+,-), (-,-)).
std::array<Eigen::Vector3d, 4> TagCorners_T(double tag_size);

/// A rows x cols grid of tags printed face up on the plane z = 0 of the cell, centred on the
/// origin, with centre-to-centre pitches along x and y; ids row-major from `first_id`, the first
/// row at +y. The board defines the cell frame: x along the belt, y across, z up.
TagBoard MakeTagGrid(int rows, int cols, double tag_size, double pitch_x, double pitch_y,
                     const std::string& family = "tag36h11", int first_id = 0);

/// @throws core::InputError for an unknown family, ids outside it or repeated, a non-positive or
///         non-finite tag size, or no tags.
void ValidateBoard(const TagBoard& board);

/// Grey value of the board (0..1) at a point of the belt plane (cell frame), or -1 outside every
/// tag (including its white border).
class BoardTexture {
 public:
  explicit BoardTexture(const TagBoard& board);
  float Sample(const Eigen::Vector3d& p_C) const;

 private:
  struct Tag {
    core::Pose X_TC;
    core::GrayImage bitmap;
    double cell{0};  ///< m per bitmap cell.
  };
  std::vector<Tag> tags_;
};

}  // namespace stablegrasp::datasets
