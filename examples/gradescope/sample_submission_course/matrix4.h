// The course's 4x4 matrix as QuatLab's sample has it: row-major, read as m(row, col).
#ifndef MATRIX4_H
#define MATRIX4_H

#include "cvec.h"

class Matrix4 {
  double d_[16];  // row-major: d_[4 * row + col]

 public:
  Matrix4() { for (int i = 0; i < 16; ++i) d_[i] = (i % 5 == 0) ? 1.0 : 0.0; }  // the identity

  double& operator()(int row, int col) { return d_[4 * row + col]; }
  double operator()(int row, int col) const { return d_[4 * row + col]; }

  Matrix4 operator*(const Matrix4& b) const {
    Matrix4 r;
    for (int i = 0; i < 4; ++i)
      for (int j = 0; j < 4; ++j) {
        double s = 0;
        for (int k = 0; k < 4; ++k) s += (*this)(i, k) * b(k, j);
        r(i, j) = s;
      }
    return r;
  }

  Cvec4 operator*(const Cvec4& v) const {
    Cvec4 r;
    for (int i = 0; i < 4; ++i)
      for (int k = 0; k < 4; ++k) r[i] += (*this)(i, k) * v[k];
    return r;
  }

  static Matrix4 makeTranslation(const Cvec3& t) {
    Matrix4 m;
    for (int i = 0; i < 3; ++i) m(i, 3) = t[i];
    return m;
  }
};

#endif
