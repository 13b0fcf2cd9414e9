// A student's quaternion functions in C++ (Gortler ch. 7), graded by ../run_autograder.
//
// The autograder compiles this file into a shared library and calls these
// extern "C" functions with plain arrays: a quaternion is double[4] {w, x, y, z},
// a Cvec4 double[4] {x, y, z, w}, an RBT a pair t[3], r[4], a 4x4 matrix
// double[16] row-major. Results are written to the out-parameters.
#include <cmath>

namespace {

void mul(const double* a, const double* b, double* out) {
  const double w = a[0] * b[0] - a[1] * b[1] - a[2] * b[2] - a[3] * b[3];
  const double x = a[0] * b[1] + a[1] * b[0] + a[2] * b[3] - a[3] * b[2];
  const double y = a[0] * b[2] + a[2] * b[0] + a[3] * b[1] - a[1] * b[3];
  const double z = a[0] * b[3] + a[3] * b[0] + a[1] * b[2] - a[2] * b[1];
  out[0] = w; out[1] = x; out[2] = y; out[3] = z;
}

void inv(const double* q, double* out) {
  const double n2 = q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3];
  out[0] = q[0] / n2; out[1] = -q[1] / n2; out[2] = -q[2] / n2; out[3] = -q[3] / n2;
}

void rotate(const double* q, const double* v, double* out) {  // vector part of q [0,v] q^-1
  double p[4] = {0, v[0], v[1], v[2]}, qi[4], t[4];
  inv(q, qi);
  mul(q, p, t);
  mul(t, qi, t);
  out[0] = t[1]; out[1] = t[2]; out[2] = t[3];
}

void cn_(const double* q, double* out) {
  const double s = q[0] < 0 ? -1.0 : 1.0;
  for (int i = 0; i < 4; ++i) out[i] = s * q[i];
}

void pow_(const double* q, double alpha, double* out) {
  const double s = std::sqrt(q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
  if (s == 0) {
    out[0] = q[0] < 0 ? std::cos(alpha * M_PI) : 1.0; out[1] = out[2] = out[3] = 0;
    return;
  }
  const double phi = std::atan2(s, q[0]);  // the half-angle; atan2, not acos
  const double k = std::sin(alpha * phi) / s;
  out[0] = std::cos(alpha * phi); out[1] = q[1] * k; out[2] = q[2] * k; out[3] = q[3] * k;
}

void rbt_mul(const double* at, const double* ar, const double* bt, const double* br, double* ot, double* orr) {
  double rt[3], r[4];
  rotate(ar, bt, rt);
  mul(ar, br, r);
  for (int i = 0; i < 3; ++i) ot[i] = at[i] + rt[i];
  for (int i = 0; i < 4; ++i) orr[i] = r[i];
}

void rbt_inv(const double* t, const double* r, double* ot, double* orr) {
  double ri[4], rt[3];
  inv(r, ri);
  rotate(ri, t, rt);
  for (int i = 0; i < 3; ++i) ot[i] = -rt[i];
  for (int i = 0; i < 4; ++i) orr[i] = ri[i];
}

}  // namespace

extern "C" {

void ql_multiply(const double* a, const double* b, double* out) { mul(a, b, out); }
void ql_inverse(const double* q, double* out) { inv(q, out); }

void ql_apply(const double* q, const double* v, double* out) {
  rotate(q, v, out);
  out[3] = v[3];
}

void ql_make_rotation(char axis, double angle_deg, double* out) {
  const double h = angle_deg * M_PI / 360.0;
  out[0] = std::cos(h); out[1] = out[2] = out[3] = 0;
  out[1 + (axis - 'x')] = std::sin(h);
}

void ql_to_matrix(const double* q, double* m) {
  const double n2 = q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3], s = 2.0 / n2;
  const double w = q[0], x = q[1], y = q[2], z = q[3];
  const double r[16] = {1 - s * (y * y + z * z), s * (x * y - w * z), s * (x * z + w * y), 0,
                        s * (x * y + w * z), 1 - s * (x * x + z * z), s * (y * z - w * x), 0,
                        s * (x * z - w * y), s * (y * z + w * x), 1 - s * (x * x + y * y), 0,
                        0, 0, 0, 1};
  for (int i = 0; i < 16; ++i) m[i] = r[i];
}

void ql_cn(const double* q, double* out) { cn_(q, out); }
void ql_pow(const double* q, double alpha, double* out) { pow_(q, alpha, out); }

void ql_slerp(const double* q0, const double* q1, double alpha, double* out) {
  double q0i[4], t[4];
  inv(q0, q0i);
  mul(q1, q0i, t);
  cn_(t, t);
  pow_(t, alpha, t);
  mul(t, q0, out);
}

void ql_lerp(const double* q0, const double* q1, double alpha, double* out) {
  const double d = q0[0] * q1[0] + q0[1] * q1[1] + q0[2] * q1[2] + q0[3] * q1[3];
  const double s = d < 0 ? -1.0 : 1.0;
  double n2 = 0;
  for (int i = 0; i < 4; ++i) {
    out[i] = (1 - alpha) * q0[i] + alpha * s * q1[i];
    n2 += out[i] * out[i];
  }
  for (int i = 0; i < 4; ++i) out[i] /= std::sqrt(n2);
}

void ql_rbt_multiply(const double* at, const double* ar, const double* bt, const double* br,
                     double* ot, double* orr) { rbt_mul(at, ar, bt, br, ot, orr); }
void ql_rbt_inverse(const double* t, const double* r, double* ot, double* orr) { rbt_inv(t, r, ot, orr); }

void ql_rbt_apply(const double* t, const double* r, const double* v, double* out) {
  rotate(r, v, out);
  for (int i = 0; i < 3; ++i) out[i] += v[3] * t[i];
  out[3] = v[3];
}

void ql_mixed_frame(const double* ot_, const double* or_, const double* et, const double* er,
                    double* ot, double* orr) {
  (void)or_; (void)et;
  for (int i = 0; i < 3; ++i) ot[i] = ot_[i];
  for (int i = 0; i < 4; ++i) orr[i] = er[i];
}

void ql_do_m_to_o_wrt_a(const double* mt, const double* mr, const double* oot, const double* oor,
                        const double* at, const double* ar, double* ot, double* orr) {
  double amt[3], amr[4], ait[3], air[4], aot[3], aor[4];
  rbt_mul(at, ar, mt, mr, amt, amr);   // A M
  rbt_inv(at, ar, ait, air);            // A^-1
  rbt_mul(ait, air, oot, oor, aot, aor);  // A^-1 O
  rbt_mul(amt, amr, aot, aor, ot, orr);   // A M A^-1 O
}

}  // extern "C"
