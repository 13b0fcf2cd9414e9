// The framework's rigid body transform as QuatLab's sample has it (written for QuatLab):
// RigTForm(t, r) is the matrix T(t) R(r).
#ifndef RIGTFORM_H
#define RIGTFORM_H

#include "matrix4.h"
#include "quat.h"

class RigTForm {
  Cvec3 t_;
  Quat r_;

 public:
  RigTForm() {}
  RigTForm(const Cvec3& t, const Quat& r) : t_(t), r_(r) {}
  explicit RigTForm(const Cvec3& t) : t_(t) {}
  explicit RigTForm(const Quat& r) : r_(r) {}

  Cvec3 getTranslation() const { return t_; }
  Quat getRotation() const { return r_; }

  // [r c + w t, w]
  Cvec4 operator*(const Cvec4& a) const {
    const Cvec4 rc = r_ * a;
    return Cvec4(rc[0] + a[3] * t_[0], rc[1] + a[3] * t_[1], rc[2] + a[3] * t_[2], a[3]);
  }

  // (t1, r1)(t2, r2) = (t1 + r1 t2, r1 r2)
  RigTForm operator*(const RigTForm& b) const {
    return RigTForm(t_ + Cvec3(r_ * Cvec4(b.t_, 0.0)), r_ * b.r_);
  }
};

inline RigTForm inv(const RigTForm& a) {
  const Quat ri = inv(a.getRotation());
  return RigTForm(-Cvec3(ri * Cvec4(a.getTranslation(), 0.0)), ri);
}

inline RigTForm transFact(const RigTForm& a) { return RigTForm(a.getTranslation()); }
inline RigTForm linFact(const RigTForm& a) { return RigTForm(a.getRotation()); }

inline Matrix4 rigTFormToMatrix(const RigTForm& a) {
  return Matrix4::makeTranslation(a.getTranslation()) * quatToMatrix(a.getRotation());
}

#endif
