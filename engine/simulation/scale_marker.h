// The scale marker stuck on the skin: a black square of known side with four smaller
// squares on its diagonals (they make the marker's orientation and identity unique
// and give eight more corners). Defined in skin coordinates (u, v), mm.
#pragma once

#include <array>
#include <vector>

#include <Eigen/Core>
#include <nlohmann/json.hpp>

namespace skinmap::sim {

class Surface;

struct ScaleMarker {
  Eigen::Vector2d center_uv = Eigen::Vector2d::Zero();
  double rotation_deg = 0.0;       // of the marker's sides against the u axis
  double size_mm = 3.0;            // side of the main square
  double satellite_mm = 1.0;       // side of each satellite square
  double satellite_offset_mm = 3.0;  // satellite centres at (+-offset, +-offset) in the marker frame

  // Corners of the main square in skin coordinates, in the marker frame's order
  // (-,-), (+,-), (+,+), (-,+).
  std::array<Eigen::Vector2d, 4> corners_uv() const;
  // The main square first, then the four satellites; each with corners as above.
  std::vector<std::array<Eigen::Vector2d, 4>> squares_uv() const;
  // True when skin point (u, v) is ink.
  bool inside(double u, double v) const;

  nlohmann::json to_json(const Surface& surface) const;
};

}  // namespace skinmap::sim
