// A student's quat.h for assignment 5, QuatLab's sample (written for QuatLab): the framework's
// Quat [w, x, y, z] and the student's pow, cn and slerp (slide 34).
#ifndef QUAT_H
#define QUAT_H

#include <cmath>

#include "cvec.h"
#include "matrix4.h"

class Quat {
  Cvec4 q_;  // q_[0] = w, then x, y, z

 public:
  Quat() : q_(1, 0, 0, 0) {}
  Quat(double w, double x, double y, double z) : q_(w, x, y, z) {}
  Quat(double w, const Cvec3& v) : q_(w, v[0], v[1], v[2]) {}

  double operator[](int i) const { return q_[i]; }
  double& operator[](int i) { return q_[i]; }

  Quat operator+(const Quat& p) const { return Quat(q_[0] + p[0], q_[1] + p[1], q_[2] + p[2], q_[3] + p[3]); }
  Quat operator-(const Quat& p) const { return Quat(q_[0] - p[0], q_[1] - p[1], q_[2] - p[2], q_[3] - p[3]); }
  Quat operator*(double s) const { return Quat(q_[0] * s, q_[1] * s, q_[2] * s, q_[3] * s); }

  // [w1, v1][w2, v2] = [w1 w2 - v1.v2, w1 v2 + w2 v1 + v1 x v2]
  Quat operator*(const Quat& p) const {
    const Cvec3 u(q_[1], q_[2], q_[3]), v(p[1], p[2], p[3]);
    return Quat(q_[0] * p[0] - dot(u, v), v * q_[0] + u * p[0] + cross(u, v));
  }

  // Rotate a coordinate vector: the vector part of q [0, c] q^-1, w copied through.
  Cvec4 operator*(const Cvec4& c) const;

  static Quat makeXRotation(double deg) { return axisTurn(0, deg); }
  static Quat makeYRotation(double deg) { return axisTurn(1, deg); }
  static Quat makeZRotation(double deg) { return axisTurn(2, deg); }

 private:
  static Quat axisTurn(int axis, double deg) {
    const double half = deg * M_PI / 360.0;
    Quat r(std::cos(half), 0, 0, 0);
    r[1 + axis] = std::sin(half);
    return r;
  }
};

inline double dot(const Quat& q, const Quat& p) { return q[0] * p[0] + q[1] * p[1] + q[2] * p[2] + q[3] * p[3]; }
inline double norm2(const Quat& q) { return dot(q, q); }
inline Quat inv(const Quat& q) { return Quat(q[0], -q[1], -q[2], -q[3]) * (1.0 / norm2(q)); }
inline Quat normalize(const Quat& q) { return q * (1.0 / std::sqrt(norm2(q))); }

inline Cvec4 Quat::operator*(const Cvec4& c) const {
  const Quat r = *this * Quat(0, c[0], c[1], c[2]) * inv(*this);
  return Cvec4(r[1], r[2], r[3], c[3]);
}

inline Matrix4 quatToMatrix(const Quat& q) {
  const double s = 2.0 / norm2(q), w = q[0], x = q[1], y = q[2], z = q[3];
  Matrix4 m;
  m(0, 0) = 1 - s * (y * y + z * z); m(0, 1) = s * (x * y - w * z);     m(0, 2) = s * (x * z + w * y);
  m(1, 0) = s * (x * y + w * z);     m(1, 1) = 1 - s * (x * x + z * z); m(1, 2) = s * (y * z - w * x);
  m(2, 0) = s * (x * z - w * y);     m(2, 1) = s * (y * z + w * x);     m(2, 2) = 1 - s * (x * x + y * y);
  return m;
}

// Conditional negation: of q and -q (one rotation), the one with w >= 0 (the short way).
inline Quat cn(const Quat& q) { return q[0] < 0 ? q * -1.0 : q; }

// q^alpha: alpha times the angle about the same axis (atan2, not acos: exact near the identity).
inline Quat pow(const Quat& q, double alpha) {
  const Cvec3 v(q[1], q[2], q[3]);
  const double s = std::sqrt(dot(v, v));
  if (s == 0) return Quat(q[0] < 0 ? std::cos(alpha * M_PI) : 1.0, 0, 0, 0);
  const double phi = std::atan2(s, q[0]);
  return Quat(std::cos(alpha * phi), v * (std::sin(alpha * phi) / s));
}

inline Quat slerp(const Quat& q0, const Quat& q1, double alpha) {
  return pow(cn(q1 * inv(q0)), alpha) * q0;
}

#endif
