#include "geometry/mass_properties.h"

namespace stablegrasp::geometry {

MassProperties ComputeMassProperties(const core::TriangleMesh& mesh) {
  MassProperties mp;
  if (mesh.faces.cols() == 0) return mp;
  // Work relative to the vertex centroid for accuracy far from the origin.
  const Eigen::Vector3d origin = mesh.vertices.rowwise().mean();
  double volume = 0, area = 0;
  Eigen::Vector3d first = Eigen::Vector3d::Zero(), area_moment = Eigen::Vector3d::Zero();
  Eigen::Matrix3d second = Eigen::Matrix3d::Zero();  // integral of x x^T dV
  for (Eigen::Index f = 0; f < mesh.faces.cols(); ++f) {
    const Eigen::Vector3d a = mesh.vertices.col(mesh.faces(0, f)) - origin;
    const Eigen::Vector3d b = mesh.vertices.col(mesh.faces(1, f)) - origin;
    const Eigen::Vector3d c = mesh.vertices.col(mesh.faces(2, f)) - origin;
    const double v = a.dot(b.cross(c)) / 6.0;  // signed tetrahedron (0, a, b, c)
    const Eigen::Vector3d s = a + b + c;
    volume += v;
    first += v * s / 4.0;
    second +=
        v / 20.0 * (a * a.transpose() + b * b.transpose() + c * c.transpose() + s * s.transpose());
    const double tri_area = 0.5 * (b - a).cross(c - a).norm();
    area += tri_area;
    area_moment += tri_area * s / 3.0;
  }
  mp.volume = volume;
  mp.surface_area = area;
  mp.surface_centroid =
      origin + (area > 0 ? Eigen::Vector3d(area_moment / area) : Eigen::Vector3d::Zero());
  if (volume != 0) {
    const Eigen::Vector3d com = first / volume;
    mp.center_of_mass = origin + com;
    const Eigen::Matrix3d c_com = second - volume * com * com.transpose();
    mp.unit_inertia = c_com.trace() * Eigen::Matrix3d::Identity() - c_com;
  } else {
    mp.center_of_mass = mp.surface_centroid;
  }
  return mp;
}

core::TriangleMesh OrientOutward(core::TriangleMesh mesh) {
  if (ComputeMassProperties(mesh).volume < 0) mesh.faces.row(1).swap(mesh.faces.row(2));
  return mesh;
}

}  // namespace stablegrasp::geometry
