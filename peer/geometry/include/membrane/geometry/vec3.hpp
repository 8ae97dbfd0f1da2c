#pragma once
// Vec3 (a position, normal or any 3 components) and its small arithmetic: one definition for
// every part that computes on positions (geometry, remesh, physics, render). Depends on nothing.

#include <array>
#include <cmath>

namespace membrane::geometry {

using Vec3 = std::array<double, 3>;

inline Vec3 operator+(const Vec3& a, const Vec3& b) { return {a[0] + b[0], a[1] + b[1], a[2] + b[2]}; }
inline Vec3 operator-(const Vec3& a, const Vec3& b) { return {a[0] - b[0], a[1] - b[1], a[2] - b[2]}; }
inline Vec3 operator*(double s, const Vec3& a) { return {s * a[0], s * a[1], s * a[2]}; }
inline double dot(const Vec3& a, const Vec3& b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }
inline Vec3 cross(const Vec3& a, const Vec3& b) {
  return {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]};
}
inline double norm(const Vec3& a) { return std::sqrt(dot(a, a)); }
inline Vec3 unit(const Vec3& a) { return (1.0 / norm(a)) * a; }
/// det(a, b, c) = a . (b x c): six times the signed volume of the tetrahedron (0, a, b, c).
inline double det(const Vec3& a, const Vec3& b, const Vec3& c) { return dot(a, cross(b, c)); }
/// Area of the spherical triangle of unit vectors a, b, c (signed by orientation), from
/// tan(E/2) = det(a,b,c) / (1 + a.b + b.c + c.a).
inline double sphericalArea(const Vec3& a, const Vec3& b, const Vec3& c) {
  return 2.0 * std::atan2(det(a, b, c), 1.0 + dot(a, b) + dot(b, c) + dot(c, a));
}

}  // namespace membrane::geometry
