// A student's copy of the course framework's vector header, as QuatLab's sample (written for
// QuatLab, not the course's file): Cvec<T, n>, with the Cvec2/3/4 names the course uses.
#ifndef CVEC_H
#define CVEC_H

#include <cmath>

template <typename T, int n>
class Cvec {
  T d_[n];

 public:
  Cvec() { for (int i = 0; i < n; ++i) d_[i] = T(0); }
  explicit Cvec(const T& all) { for (int i = 0; i < n; ++i) d_[i] = all; }
  Cvec(const T& a, const T& b) : Cvec() { set(0, a); set(1, b); }
  Cvec(const T& a, const T& b, const T& c) : Cvec() { set(0, a); set(1, b); set(2, c); }
  Cvec(const T& a, const T& b, const T& c, const T& e) : Cvec() { set(0, a); set(1, b); set(2, c); set(3, e); }
  // A Cvec of another size: the common entries, then `fill` (a Cvec3 from a Cvec4 drops w).
  template <int m>
  explicit Cvec(const Cvec<T, m>& v, const T& fill = T(0)) {
    for (int i = 0; i < n; ++i) d_[i] = i < m ? v[i] : fill;
  }

  T& operator[](int i) { return d_[i]; }
  const T& operator[](int i) const { return d_[i]; }

  Cvec operator+(const Cvec& v) const { Cvec r; for (int i = 0; i < n; ++i) r[i] = d_[i] + v[i]; return r; }
  Cvec operator-(const Cvec& v) const { Cvec r; for (int i = 0; i < n; ++i) r[i] = d_[i] - v[i]; return r; }
  Cvec operator-() const { Cvec r; for (int i = 0; i < n; ++i) r[i] = -d_[i]; return r; }
  Cvec operator*(const T& s) const { Cvec r; for (int i = 0; i < n; ++i) r[i] = d_[i] * s; return r; }

 private:
  void set(int i, const T& v) { if (i < n) d_[i] = v; }
};

typedef Cvec<double, 2> Cvec2;
typedef Cvec<double, 3> Cvec3;
typedef Cvec<double, 4> Cvec4;

template <typename T, int n>
inline T dot(const Cvec<T, n>& a, const Cvec<T, n>& b) {
  T s(0);
  for (int i = 0; i < n; ++i) s += a[i] * b[i];
  return s;
}

template <typename T>
inline Cvec<T, 3> cross(const Cvec<T, 3>& a, const Cvec<T, 3>& b) {
  return Cvec<T, 3>(a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]);
}

#endif
