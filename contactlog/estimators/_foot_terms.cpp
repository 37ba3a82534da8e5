// The per-foot measurement terms of the probabilistic estimator, one step at a time.
//
// A second implementation of the numpy functions of probabilistic/dynamics.py and
// probabilistic/kinematics.py, which stay the definitions (and the fallback without a
// compiler): dynamics_term with
// free_acceleration, contact_force and contact_acceleration (method.md 2.1, paper eq. 4-7),
// pushing_probability (the unilateral contact factor, docs/estimators.md),
// differential_log_ratio (method.md 2.2, eq. 8-9), and the spreads e^T J S J^T e that
// gap_function (method.md 2.3, eq. 10) and the transitions use. For legs of three joints
// only (every preset but the rail leg); tests/estimators/test_probabilistic.py checks it
// against the numpy functions to 1e-8 with every option. It reads the rigid-body terms in
// place, where numpy first copies each leg's blocks out of them, and runs the 3 x 3
// algebra in registers: 0.28 us per foot-step against 0.55 us.
#include "../_buffer.hpp"

#include <cmath>
#include <cstdint>
#include <vector>

namespace {

constexpr double kLog2Pi = 1.8378770664093453;
constexpr double kLog2 = 0.6931471805599453;
constexpr Py_ssize_t kAhead = 4;  // steps to prefetch ahead

struct Vec3 {
  double x[3];
  double operator[](int i) const { return x[i]; }
  double& operator[](int i) { return x[i]; }
};

// A symmetric or general 3 x 3 matrix, row-major.
struct Mat3 {
  double m[3][3];
};

Mat3 mul(const Mat3& A, const Mat3& B) {
  Mat3 C{};
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) C.m[i][j] = A.m[i][0] * B.m[0][j] + A.m[i][1] * B.m[1][j] + A.m[i][2] * B.m[2][j];
  return C;
}

Mat3 mul_nt(const Mat3& A, const Mat3& B) {  // A B^T
  Mat3 C{};
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) C.m[i][j] = A.m[i][0] * B.m[j][0] + A.m[i][1] * B.m[j][1] + A.m[i][2] * B.m[j][2];
  return C;
}

Vec3 mul(const Mat3& A, const Vec3& v) {
  Vec3 r{};
  for (int i = 0; i < 3; ++i) r[i] = A.m[i][0] * v[0] + A.m[i][1] * v[1] + A.m[i][2] * v[2];
  return r;
}

// Inverse of a symmetric 3 x 3 matrix by its adjugate (_common.py::_spd_inverse3).
Mat3 inverse_sym(const Mat3& A) {
  const double a = A.m[0][0], b = A.m[0][1], c = A.m[0][2], d = A.m[1][1], e = A.m[1][2],
               f = A.m[2][2];
  const double c00 = d * f - e * e, c01 = c * e - b * f, c02 = b * e - c * d;
  const double r = 1.0 / (a * c00 + b * c01 + c * c02);
  Mat3 o{};
  o.m[0][0] = c00 * r;
  o.m[0][1] = o.m[1][0] = c01 * r;
  o.m[0][2] = o.m[2][0] = c02 * r;
  o.m[1][1] = (a * f - c * c) * r;
  o.m[1][2] = o.m[2][1] = (b * c - a * e) * r;
  o.m[2][2] = (a * d - b * b) * r;
  return o;
}

// log N(r; 0, S) by S = L D L^T (_common.py::_gaussian_logpdf3).
double gaussian_logpdf(const Vec3& r, const Mat3& S) {
  const double d0 = S.m[0][0], l10 = S.m[1][0] / d0, l20 = S.m[2][0] / d0;
  const double d1 = S.m[1][1] - l10 * S.m[1][0];
  const double l21 = (S.m[2][1] - l20 * S.m[1][0]) / d1;
  const double d2 = S.m[2][2] - l20 * S.m[2][0] - l21 * l21 * d1;
  const double y1 = r[1] - l10 * r[0], y2 = r[2] - l20 * r[0] - l21 * y1;
  const double quad = r[0] * r[0] / d0 + y1 * y1 / d1 + y2 * y2 / d2;
  return -0.5 * (quad + std::log(d0 * d1 * d2) + 3.0 * kLog2Pi);
}

// log Phi(x), the standard normal's log CDF (scipy.special.log_ndtr): erfc where it does
// not underflow, the asymptotic series of Mills' ratio below x = -30 (error < 1e-11).
double log_ndtr(double x) {
  constexpr double kSqrtHalf = 0.7071067811865476;
  if (x > 0.0) return std::log1p(-0.5 * std::erfc(x * kSqrtHalf));
  if (x > -30.0) return std::log(0.5 * std::erfc(-x * kSqrtHalf));
  const double r = 1.0 / (x * x);
  const double series = 1.0 - r * (1.0 - r * (3.0 - r * (15.0 - r * 105.0)));
  return -0.5 * x * x - std::log(-x) - 0.5 * kLog2Pi + std::log(series);
}

struct Params {
  double sigma_d, sigma_qdd, k_force, force_floor, sigma_base_acc, sigma_J, vmax;
  bool rows_z, unilateral;
};

using contactlog::Buffer;

PyObject* run(PyObject*, PyObject* args) {
  Py_ssize_t T, F, nv, NB, NS;
  PyObject *o_M, *o_h, *o_J, *o_v, *o_af, *o_Ma, *o_a, *o_tau, *o_leg, *o_base, *o_sup;
  PyObject *o_sq, *o_sv, *o_e, *o_dyn, *o_force, *o_diff, *o_var;
  int use_dyn, use_diff, rows_z, unilateral;
  Params p{};
  if (!PyArg_ParseTuple(args, "nnnnnOOOOOOOOOOOOOOppdddddpddpOOOO", &T, &F, &nv, &NB, &NS,
                        &o_M, &o_h, &o_J, &o_v, &o_af, &o_Ma, &o_a, &o_tau, &o_leg, &o_base,
                        &o_sup, &o_sq, &o_sv,
                        &o_e, &use_dyn, &use_diff, &p.sigma_d, &p.sigma_qdd, &p.k_force,
                        &p.force_floor, &p.sigma_base_acc, &rows_z, &p.sigma_J, &p.vmax,
                        &unilateral, &o_dyn, &o_force, &o_diff, &o_var))
    return nullptr;
  p.rows_z = rows_z != 0;
  p.unilateral = unilateral != 0;
  if (T < 0 || F < 0 || nv < 3 || NB < 0 || NS < 0) {
    PyErr_SetString(PyExc_ValueError, "bad sizes");
    return nullptr;
  }
  Buffer M, h, J, v, af, Ma, a, tau, leg, base, sup, sq, sv, e, dyn, force, diff, var;
  const bool opt = !use_dyn;
  if (!M.get(o_M, T * nv * nv, false, "M") || !h.get(o_h, T * nv, false, "h") ||
      !J.get(o_J, T * F * 3 * nv, false, "J_f") || !v.get(o_v, T * F * 3, false, "v_f") ||
      !af.get(o_af, T * F * 3, false, "a_f", opt) || !Ma.get(o_Ma, T * nv, false, "Ma", opt) ||
      !a.get(o_a, T * nv, false, "a", opt) || !tau.get(o_tau, T * nv, false, "tau", opt) ||
      !leg.get(o_leg, F * 3, false, "legs", false, contactlog::Kind::Int64) ||
      !base.get(o_base, F * NB, false, "base", false, contactlog::Kind::Int64) ||
      !sup.get(o_sup, F * NS, false, "supports", false, contactlog::Kind::Int64) ||
      !sq.get(o_sq, nv, false, "sigma_q2") || !sv.get(o_sv, nv, false, "sigma_v2") ||
      !e.get(o_e, 3, false, "e") || !dyn.get(o_dyn, T * F, true, "llr_dyn") ||
      !force.get(o_force, T * F * 3, true, "force") ||
      !diff.get(o_diff, T * F, true, "llr_diff") || !var.get(o_var, T * F * 2, true, "var"))
    return nullptr;
  for (Py_ssize_t i = 0; i < F * 3; ++i)
    if (leg.i()[i] < 0 || leg.i()[i] >= nv)
      return PyErr_Format(PyExc_ValueError, "leg index %lld is outside [0, %zd)",
                          static_cast<long long>(leg.i()[i]), nv);
  for (Py_ssize_t i = 0; i < F * NB; ++i)
    if (base.i()[i] < -1 || base.i()[i] >= nv)  // -1 pads a foot with fewer base columns
      return PyErr_Format(PyExc_ValueError, "base index %lld is outside [-1, %zd)",
                          static_cast<long long>(base.i()[i]), nv);
  for (Py_ssize_t i = 0; i < F * NS; ++i)
    if (sup.i()[i] < -1 || sup.i()[i] >= nv)  // -1 pads
      return PyErr_Format(PyExc_ValueError, "support index %lld is outside [-1, %zd)",
                          static_cast<long long>(sup.i()[i]), nv);

  const double *pM = M.d(), *ph = h.d(), *pJ = J.d(), *pv = v.d(), *paf = af.d();
  const double *pMa = Ma.d(), *pa = a.d(), *ptau = tau.d(), *sig_q2 = sq.d(), *sig_v2 = sv.d();
  const std::int64_t *legs = leg.i(), *bases = base.i(), *supports = sup.i();
  const double ex = e.d()[0], ey = e.d()[1], ez = e.d()[2];
  double *out_dyn = dyn.d(), *out_force = force.d(), *out_diff = diff.d(), *out_var = var.d();

  Py_BEGIN_ALLOW_THREADS;
  for (Py_ssize_t s = 0; s < T; ++s) {
    const double* M_s = pM + s * nv * nv;
    if (s + kAhead < T) {  // the steps are far apart in memory: fetch ahead of use
      for (Py_ssize_t b = 0; b < nv * nv; b += 8) __builtin_prefetch(M_s + kAhead * nv * nv + b);
      const double* J_next = pJ + 3 * nv * F * (s + kAhead);
      for (Py_ssize_t b = 0; b < 3 * nv * F; b += 8) __builtin_prefetch(J_next + b);
    }
    for (Py_ssize_t k = 0; k < F; ++k) {
      const Py_ssize_t sk = s * F + k;
      const double* J_f = pJ + 3 * nv * sk;  // (3, nv) row-major
      const std::int64_t* l = legs + 3 * k;
      // Spreads along e, and J S_v J^T of differential_log_ratio, in one pass over the
      // columns that can be non-zero (the foot's support).
      double var_q = 0.0, var_v = 0.0;
      double s00 = 0, s01 = 0, s02 = 0, s11 = 0, s12 = 0, s22 = 0;
      for (Py_ssize_t b = 0; b < NS; ++b) {
        const std::int64_t c = supports[k * NS + b];
        if (c < 0) break;
        const double jx = J_f[c], jy = J_f[nv + c], jz = J_f[2 * nv + c];
        const double je = ex * jx + ey * jy + ez * jz;
        var_q += je * je * sig_q2[c];
        var_v += je * je * sig_v2[c];
        const double w = sig_v2[c];
        s00 += w * jx * jx; s01 += w * jx * jy; s02 += w * jx * jz;
        s11 += w * jy * jy; s12 += w * jy * jz; s22 += w * jz * jz;
      }
      out_var[2 * sk] = var_q;
      out_var[2 * sk + 1] = var_v;
      Mat3 J_fl{};  // (3 rows, 3 leg columns)
      for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j) J_fl.m[i][j] = J_f[i * nv + l[j]];
      if (use_diff) {
        // differential_log_ratio: S_vN = J S_v J^T + s_J^2 I, S_F = S_vN + vmax^2 J_l J_l^T.
        const double sJ2 = p.sigma_J * p.sigma_J;
        const Mat3 S_vN{{{s00 + sJ2, s01, s02}, {s01, s11 + sJ2, s12}, {s02, s12, s22 + sJ2}}};
        const Mat3 JJ = mul_nt(J_fl, J_fl);
        Mat3 S_F = S_vN;
        for (int i = 0; i < 3; ++i)
          for (int j = 0; j < 3; ++j) S_F.m[i][j] += p.vmax * p.vmax * JJ.m[i][j];
        const Vec3 v_f{{pv[3 * sk], pv[3 * sk + 1], pv[3 * sk + 2]}};
        out_diff[sk] = gaussian_logpdf(v_f, S_vN) - gaussian_logpdf(v_f, S_F);
      }
      if (!use_dyn) continue;
      // dynamics_term, with free_acceleration, contact_force and contact_acceleration.
      Mat3 M_l{};
      Vec3 a_l{}, h_l{}, tau_l{}, Ma_l{};
      for (int i = 0; i < 3; ++i) {
        for (int j = 0; j < 3; ++j) M_l.m[i][j] = M_s[l[i] * nv + l[j]];
        a_l[i] = pa[s * nv + l[i]];
        h_l[i] = ph[s * nv + l[i]];
        tau_l[i] = ptau[s * nv + l[i]];
        Ma_l[i] = pMa[s * nv + l[i]];
      }
      const Vec3 Ml_al = mul(M_l, a_l), Jl_al = mul(J_fl, a_l);
      Vec3 drift{}, rhs{};
      for (int i = 0; i < 3; ++i) {
        drift[i] = paf[3 * sk + i] - Jl_al[i];   // J_fb a_b + Jdot_f v
        rhs[i] = tau_l[i] - (Ma_l[i] - Ml_al[i]) - h_l[i];  // tau_l - M_lb a_b - h_l
      }
      Mat3 J_d = J_fl;
      if (p.rows_z) {
        for (int j = 0; j < 3; ++j) J_d.m[0][j] = J_d.m[1][j] = 0.0;
        drift[0] = drift[1] = 0.0;
      }
      const Mat3 M_inv = inverse_sym(M_l);
      const Vec3 a_free = mul(M_inv, rhs);
      const Mat3 B = mul_nt(M_inv, J_d);  // M^-1 J^T (M^-1 symmetric)
      Mat3 A = mul(J_d, B);
      const double mu = 1e-9 * (A.m[0][0] + A.m[1][1] + A.m[2][2]) / 3.0 + 1e-12;
      for (int i = 0; i < 3; ++i) A.m[i][i] += mu;
      const Vec3 Ja = mul(J_d, a_free);
      Vec3 q{};
      for (int i = 0; i < 3; ++i) q[i] = drift[i] + Ja[i];
      const Mat3 Lam = inverse_sym(A);
      const Vec3 Lq = mul(Lam, q);
      Vec3 lam{}, S_lam{};
      for (int i = 0; i < 3; ++i) {
        lam[i] = -Lq[i];
        S_lam[i] = (p.k_force * lam[i]) * (p.k_force * lam[i]) + p.force_floor * p.force_floor;
      }
      const Vec3 Bl = mul(B, lam);
      Mat3 cov_F = mul(M_inv, M_inv);
      for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j) cov_F.m[i][j] *= p.sigma_d * p.sigma_d;
      Mat3 extra{};  // sum over the base columns of M_lb M_lb^T (torque space)
      if (p.sigma_base_acc > 0.0) {
        for (Py_ssize_t b = 0; b < NB; ++b) {
          const std::int64_t col = bases[k * NB + b];
          if (col < 0) continue;
          const double m0 = M_s[l[0] * nv + col], m1 = M_s[l[1] * nv + col],
                       m2 = M_s[l[2] * nv + col];
          const double mb[3] = {m0, m1, m2};
          for (int i = 0; i < 3; ++i)
            for (int j = 0; j < 3; ++j) extra.m[i][j] += mb[i] * mb[j];
        }
        const Mat3 add = mul(mul(M_inv, extra), M_inv);
        const double s2 = p.sigma_base_acc * p.sigma_base_acc;
        for (int i = 0; i < 3; ++i)
          for (int j = 0; j < 3; ++j) cov_F.m[i][j] += s2 * add.m[i][j];
      }
      Mat3 cov_N = cov_F;
      for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j)
          cov_N.m[i][j] += B.m[i][0] * S_lam[0] * B.m[j][0] + B.m[i][1] * S_lam[1] * B.m[j][1] +
                           B.m[i][2] * S_lam[2] * B.m[j][2];
      Vec3 r_N{}, r_F{};
      for (int i = 0; i < 3; ++i) {
        cov_F.m[i][i] += p.sigma_qdd * p.sigma_qdd;
        cov_N.m[i][i] += p.sigma_qdd * p.sigma_qdd;
        r_N[i] = a_l[i] - (a_free[i] + Bl[i]);  // a_l - a_contact
        r_F[i] = a_l[i] - a_free[i];
        out_force[3 * sk + i] = lam[i];
      }
      out_dyn[sk] = gaussian_logpdf(r_N, cov_N) - gaussian_logpdf(r_F, cov_F);
      if (p.unilateral) {
        // pushing_probability: lambda_hat = Lambda B^T (torque terms), so e . lambda_hat
        // has the variance w^T (sigma_d^2 I + s_b^2 extra) w with w = B Lambda e.
        const Mat3 LB = mul_nt(Lam, B);  // Lambda B^T: (3 axes, 3 joints)
        Vec3 w{};
        for (int j = 0; j < 3; ++j) w[j] = ex * LB.m[0][j] + ey * LB.m[1][j] + ez * LB.m[2][j];
        const Vec3 Ew = mul(extra, w);
        const double var_e = p.sigma_d * p.sigma_d * (w[0] * w[0] + w[1] * w[1] + w[2] * w[2]) +
                             p.sigma_base_acc * p.sigma_base_acc *
                                 (w[0] * Ew[0] + w[1] * Ew[1] + w[2] * Ew[2]);
        const double lam_e = ex * lam[0] + ey * lam[1] + ez * lam[2];
        const double z = lam_e / std::sqrt(var_e > 1e-300 ? var_e : 1e-300);
        out_dyn[sk] += z < 0.0 ? kLog2 + log_ndtr(z) : 0.0;
      }
    }
  }
  Py_END_ALLOW_THREADS;
  Py_RETURN_NONE;
}

// ---- The momentum term's filter (probabilistic/momentum.py, docs/estimators.md 2.1m) ----
// A second implementation of momentum_filter_reference, which stays the definition: the
// forward algorithm of method.md 1 with, per foot, the augmented state (z, f) of each
// hypothesis tracked by a Kalman filter and merged every step (m4-m5). The parity test
// holds the two together.

// log_ndtr: the one above (the dynamics term's unilateral factor uses it too).

struct Belief {
  double z, f, zz, zf, ff;
};

// predict_within: f' = rho f + w (var q), z' = a z + (1 - a) f'.
Belief predict_within(const Belief& b, double a, double rho, double q) {
  const double c = 1.0 - a;
  Belief o{};
  o.f = rho * b.f;
  o.ff = rho * rho * b.ff + q;
  const double zf0 = rho * b.zf;
  o.zf = a * zf0 + c * o.ff;
  o.zz = a * a * b.zz + 2.0 * a * c * zf0 + c * c * o.ff;
  o.z = a * b.z + c * o.f;
  return o;
}

// predict_switch: z carries over, f' ~ N(mean, var).
Belief predict_switch(const Belief& b, double a, double mean, double var) {
  const double c = 1.0 - a;
  return Belief{a * b.z + c * mean, mean, a * a * b.zz + c * c * var, c * var, var};
}

Belief collapse(double w1, const Belief& b1, double w2, const Belief& b2) {
  Belief o{};
  o.z = w1 * b1.z + w2 * b2.z;
  o.f = w1 * b1.f + w2 * b2.f;
  const double dz1 = b1.z - o.z, df1 = b1.f - o.f, dz2 = b2.z - o.z, df2 = b2.f - o.f;
  o.zz = w1 * (b1.zz + dz1 * dz1) + w2 * (b2.zz + dz2 * dz2);
  o.zf = w1 * (b1.zf + dz1 * df1) + w2 * (b2.zf + dz2 * df2);
  o.ff = w1 * (b1.ff + df1 * df1) + w2 * (b2.ff + df2 * df2);
  return o;
}

// update with y = z + n, n ~ N(0, R): the posterior; `inn2` and `S` of the predictive
// density N(y; z, S), and for `positive` (f > 0) log of the truncation factor
// Phi(f+ / sd+) / Phi(f- / sd-) (0 where both are 1 to double precision).
void update(Belief& b, double y, double R, bool positive, double& inn2, double& S,
            double& trunc) {
  S = b.zz + R;
  const double inn = y - b.z, kz = b.zz / S, kf = b.zf / S;
  Belief o{b.z + kz * inn, b.f + kf * inn, b.zz - kz * b.zz, b.zf - kz * b.zf, b.ff - kf * b.zf};
  inn2 = inn * inn;
  trunc = 0.0;
  if (positive) {
    const double x1 = o.f / std::sqrt(o.ff), x0 = b.f / std::sqrt(b.ff);
    if (x1 < 8.5 || x0 < 8.5) trunc = log_ndtr(x1) - log_ndtr(x0);
  }
  b = o;
}

PyObject* momentum_filter(PyObject*, PyObject* args) {
  Py_ssize_t T, F;
  PyObject *o_y, *o_R, *o_V, *o_a, *o_q, *o_rho, *o_llr, *o_leave, *o_land, *o_start;
  PyObject *o_p, *o_out, *o_states;
  double scale, limit;
  if (!PyArg_ParseTuple(args, "nnOOOOOOdOOOdOOOO", &T, &F, &o_y, &o_R, &o_V, &o_a, &o_q,
                        &o_rho, &scale, &o_llr, &o_leave, &o_land, &limit, &o_start, &o_p,
                        &o_out, &o_states))
    return nullptr;
  if (T < 0 || F < 0) {
    PyErr_SetString(PyExc_ValueError, "bad sizes");
    return nullptr;
  }
  Buffer y, R, V, a, q, rho, llr, leave, land, start, p, out, states;
  if (!y.get(o_y, T * F, false, "y") || !R.get(o_R, T * F, false, "white") ||
      !V.get(o_V, T * F, false, "model") || !a.get(o_a, T, false, "a") ||
      !q.get(o_q, T, false, "force_var") || !rho.get(o_rho, T, false, "error_decay") ||
      !llr.get(o_llr, T * F, false, "log_ratio") || !leave.get(o_leave, T * F, false, "t_leave") ||
      !land.get(o_land, T * F, false, "t_land") || !start.get(o_start, 11 * F, false, "start") ||
      !p.get(o_p, T * F, true, "p") || !out.get(o_out, T * F, true, "llr") ||
      !states.get(o_states, T * 11 * F, true, "states", true))
    return nullptr;
  const double *py = y.d(), *pR = R.d(), *pV = V.d(), *pa = a.d(), *pq = q.d(), *prho = rho.d();
  const double *pllr = llr.d(), *pleave = leave.d(), *pland = land.d(), *pst = start.d();
  double *pp = p.d(), *pout = out.d(), *pstates = states.d();
  const double s2 = scale * scale;
  Py_BEGIN_ALLOW_THREADS;
  for (Py_ssize_t k = 0; k < F; ++k) {
    double logit = pst[k];
    Belief con{pst[F + k], pst[2 * F + k], pst[3 * F + k], pst[4 * F + k], pst[5 * F + k]};
    Belief air{pst[6 * F + k], pst[7 * F + k], pst[8 * F + k], pst[9 * F + k], pst[10 * F + k]};
    bool was_finite = true;
    for (Py_ssize_t t = 0; t < T; ++t) {
      const Py_ssize_t i = t * F + k;
      const double at = pa[t], r = prho[t], tl = pleave[i], tf = pland[i];
      const double e = std::exp(-std::fabs(logit)), inv = 1.0 / (1.0 + e);
      const double pn = logit >= 0.0 ? inv : e * inv, pf = logit >= 0.0 ? e * inv : inv;
      const double w_stay_n = pn * (1.0 - tl), w_land = pf * tf;
      const double w_stay_f = pf * (1.0 - tf), w_leave = pn * tl;
      const double prior_n = w_stay_n + w_land, prior_f = w_stay_f + w_leave;
      Belief c2 = collapse(w_stay_n / prior_n, predict_within(con, at, 1.0, pq[t]),
                           w_land / prior_n, predict_switch(air, at, 0.0, s2));
      Belief a2 = collapse(w_stay_f / prior_f, predict_within(air, at, r, (1.0 - r * r) * pV[i]),
                           w_leave / prior_f, predict_switch(con, at, 0.0, pV[i]));
      const bool finite = std::isfinite(py[i]);
      if (t > 0 && finite && !was_finite) {  // the observer restarted: z is exactly 0
        c2.z = c2.zz = c2.zf = 0.0;
        a2.z = a2.zz = a2.zf = 0.0;
      }
      was_finite = finite;
      double term = 0.0;
      if (finite) {
        double inn_n, S_n, tr_n, inn_f, S_f, tr_f;
        update(c2, py[i], pR[i], true, inn_n, S_n, tr_n);
        update(a2, py[i], pR[i], false, inn_f, S_f, tr_f);
        term = -0.5 * (std::log(S_n / S_f) + inn_n / S_n - inn_f / S_f) + tr_n;
        term = term > limit ? limit : (term < -limit ? -limit : term);
      }
      logit = std::log(prior_n / prior_f) + pllr[i] + term;
      logit = logit > 700.0 ? 700.0 : (logit < -700.0 ? -700.0 : logit);
      con = c2;
      air = a2;
      pp[i] = 1.0 / (1.0 + std::exp(-logit));
      pout[i] = term;
      if (pstates != nullptr) {
        double* s = pstates + t * 11 * F + k;
        const double vals[11] = {logit, con.z, con.f, con.zz, con.zf, con.ff,
                                 air.z, air.f, air.zz, air.zf, air.ff};
        for (int j = 0; j < 11; ++j) s[j * F] = vals[j];
      }
    }
  }
  Py_END_ALLOW_THREADS;
  Py_RETURN_NONE;
}


// The momentum term's inputs (probabilistic/momentum.py `momentum_inputs`, 2.1m m1-m3) for
// legs of three joints: per step, the observer on the legs' rows (p = M v over each leg's
// support columns, the exact first-order lag of (2.1m-1), restarted after a gap), then
// lambda = J_fl^-T r_l, h = J_fl^-1 e, y = h.r_l and its variances (2.1m-2, 2.1m-3).
// A second implementation of the numpy path, which stays the definition; near-singular
// J_fl steps are left NaN in y (with r_l written) for the numpy least squares; a gap in the
// residual (NaN r_l) gives NaN y and force, as in numpy.
PyObject* momentum_inputs(PyObject*, PyObject* args) {
  Py_ssize_t T, F, nv, NS;
  PyObject *o_M, *o_v, *o_beta, *o_J, *o_a, *o_dt, *o_ct, *o_cv, *o_leg, *o_sup, *o_sv, *o_bl;
  PyObject *o_e, *o_r, *o_y, *o_w, *o_m, *o_f;
  double sigma_torque, sigma_model, base_sigma;
  if (!PyArg_ParseTuple(args, "nnnnOOOOOOOOOOOOOdddOOOOO", &T, &F, &nv, &NS, &o_M, &o_v,
                        &o_beta, &o_J, &o_a, &o_dt, &o_ct, &o_cv, &o_leg, &o_sup, &o_sv, &o_bl,
                        &o_e, &sigma_torque, &sigma_model, &base_sigma, &o_r, &o_y, &o_w, &o_m,
                        &o_f))
    return nullptr;
  if (T < 0 || F < 0 || nv < 3 || NS < 0) {
    PyErr_SetString(PyExc_ValueError, "bad sizes");
    return nullptr;
  }
  Buffer M, v, beta, J, a, dt, ct, cv, leg, sup, sv, bl, e, r, y, w, m, f;
  if (!M.get(o_M, T * nv * nv, false, "M") || !v.get(o_v, T * nv, false, "v") ||
      !beta.get(o_beta, T * nv, false, "beta") || !J.get(o_J, T * F * 3 * nv, false, "J_f") ||
      !a.get(o_a, T, false, "a") || !dt.get(o_dt, T, false, "dt") ||
      !ct.get(o_ct, T, false, "c_tau2") || !cv.get(o_cv, T, false, "c_v2") ||
      !leg.get(o_leg, F * 3, false, "legs", false, contactlog::Kind::Int64) ||
      !sup.get(o_sup, F * NS, false, "supports", false, contactlog::Kind::Int64) ||
      !sv.get(o_sv, nv, false, "sigma_v2") || !bl.get(o_bl, nv, false, "base_linear") ||
      !e.get(o_e, 3, false, "e") || !r.get(o_r, T * F * 3, true, "r") ||
      !y.get(o_y, T * F, true, "y") || !w.get(o_w, T * F, true, "white") ||
      !m.get(o_m, T * F, true, "model") || !f.get(o_f, T * F * 3, true, "force"))
    return nullptr;
  for (Py_ssize_t i = 0; i < F * 3; ++i)
    if (leg.i()[i] < 0 || leg.i()[i] >= nv)
      return PyErr_Format(PyExc_ValueError, "leg index %lld is outside [0, %zd)",
                          static_cast<long long>(leg.i()[i]), nv);
  for (Py_ssize_t i = 0; i < F * NS; ++i)
    if (sup.i()[i] < -1 || sup.i()[i] >= nv)  // -1 pads
      return PyErr_Format(PyExc_ValueError, "support index %lld is outside [-1, %zd)",
                          static_cast<long long>(sup.i()[i]), nv);
  const double *pM = M.d(), *pv = v.d(), *pb = beta.d(), *pJ = J.d(), *pa = a.d();
  const double *pdt = dt.d(), *pct = ct.d(), *pcv = cv.d(), *psv = sv.d(), *pbl = bl.d();
  const std::int64_t *legs = leg.i(), *sups = sup.i();
  const double ex = e.d()[0], ey = e.d()[1], ez = e.d()[2];
  double *pr = r.d(), *py = y.d(), *pw = w.d(), *pm = m.d(), *pf = f.d();
  const double nan = std::nan("");
  const Py_ssize_t R = 3 * F;
  std::vector<double> p_prev(R), b_prev(R), r_prev(R), p_now(R), b_now(R);
  bool prev_ok = false;
  Py_BEGIN_ALLOW_THREADS;
  for (Py_ssize_t t = 0; t < T; ++t) {
    const double* Mt = pM + t * nv * nv;
    const double* vt = pv + t * nv;
    bool ok = true;
    for (Py_ssize_t k = 0; k < F; ++k) {
      for (int i = 0; i < 3; ++i) {
        const std::int64_t row = legs[3 * k + i];
        double acc = 0.0;
        for (Py_ssize_t c = 0; c < NS; ++c) {
          const std::int64_t col = sups[k * NS + c];
          if (col >= 0) acc += Mt[row * nv + col] * vt[col];
        }
        p_now[3 * k + i] = acc;
        b_now[3 * k + i] = pb[t * nv + row];
        ok = ok && std::isfinite(acc) && std::isfinite(b_now[3 * k + i]);
      }
    }
    for (Py_ssize_t j = 0; j < R; ++j) {
      double rj = nan;
      if (ok) {
        rj = 0.0;  // the first step of a run: the observer starts at 0
        if (prev_ok && t > 0) {
          const double u = (p_now[j] - p_prev[j]) / pdt[t] - 0.5 * (b_now[j] + b_prev[j]);
          rj = pa[t] * r_prev[j] + (1.0 - pa[t]) * u;
        }
      }
      r_prev[j] = rj;
      p_prev[j] = p_now[j];
      b_prev[j] = b_now[j];
      pr[t * R + j] = rj;
    }
    prev_ok = ok;
    for (Py_ssize_t k = 0; k < F; ++k) {
      const Py_ssize_t o = t * F + k;
      const double* rl = pr + t * R + 3 * k;
      double Jm[3][3];
      double scale = 0.0;
      for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j) {
          Jm[i][j] = pJ[((t * F + k) * 3 + i) * nv + legs[3 * k + j]];
          scale += Jm[i][j] * Jm[i][j];
        }
      const double A00 = Jm[1][1] * Jm[2][2] - Jm[1][2] * Jm[2][1];
      const double A01 = Jm[0][2] * Jm[2][1] - Jm[0][1] * Jm[2][2];
      const double A02 = Jm[0][1] * Jm[1][2] - Jm[0][2] * Jm[1][1];
      const double A10 = Jm[1][2] * Jm[2][0] - Jm[1][0] * Jm[2][2];
      const double A11 = Jm[0][0] * Jm[2][2] - Jm[0][2] * Jm[2][0];
      const double A12 = Jm[0][2] * Jm[1][0] - Jm[0][0] * Jm[1][2];
      const double A20 = Jm[1][0] * Jm[2][1] - Jm[1][1] * Jm[2][0];
      const double A21 = Jm[0][1] * Jm[2][0] - Jm[0][0] * Jm[2][1];
      const double A22 = Jm[0][0] * Jm[1][1] - Jm[0][1] * Jm[1][0];
      const double det = Jm[0][0] * A00 + Jm[0][1] * A10 + Jm[0][2] * A20;
      if (!(std::fabs(det) > 1e-9 * scale * std::sqrt(scale))) {
        py[o] = pw[o] = pm[o] = nan;
        pf[3 * o] = pf[3 * o + 1] = pf[3 * o + 2] = nan;
        continue;
      }
      const double id = 1.0 / det;
      const double Ji[3][3] = {{A00 * id, A01 * id, A02 * id},
                               {A10 * id, A11 * id, A12 * id},
                               {A20 * id, A21 * id, A22 * id}};
      double h[3];
      for (int i = 0; i < 3; ++i) h[i] = Ji[i][0] * ex + Ji[i][1] * ey + Ji[i][2] * ez;
      for (int i = 0; i < 3; ++i)  // lambda = J^-T r
        pf[3 * o + i] = Ji[0][i] * rl[0] + Ji[1][i] * rl[1] + Ji[2][i] * rl[2];
      const double hh = h[0] * h[0] + h[1] * h[1] + h[2] * h[2];
      double vel = 0.0, base = 0.0;
      for (Py_ssize_t c = 0; c < NS; ++c) {
        const std::int64_t col = sups[k * NS + c];
        if (col < 0) continue;
        double mh = 0.0;
        for (int i = 0; i < 3; ++i) mh += Mt[legs[3 * k + i] * nv + col] * h[i];
        vel += psv[col] * mh * mh;
        base += pbl[col] * mh * mh;
      }
      py[o] = h[0] * rl[0] + h[1] * rl[1] + h[2] * rl[2];
      pw[o] = pct[t] * sigma_torque * sigma_torque * hh + pcv[t] * vel +
              base_sigma * base_sigma * base;
      pm[o] = sigma_model * sigma_model * hh;
    }
  }
  Py_END_ALLOW_THREADS;
  Py_RETURN_NONE;
}

// Phi^-1(exp(y)), y <= 0 (scipy.special.ndtri_exp): Wichura's algorithm AS 241 (PPND16,
// relative error about 1e-16), its tail variable sqrt(-log p) taken from y itself so that
// p = exp(y) may underflow; past its range (p < 1e-300) Newton's method on log_ndtr from
// the asymptotic -sqrt(-2 y - log(-4 pi y)).
double ndtri_exp(double y) {
  if (std::isnan(y) || y > 0.0) return std::nan("");
  if (y == 0.0) return HUGE_VAL;
  if (y == -HUGE_VAL) return -HUGE_VAL;
  const double p = std::exp(y), q = p - 0.5;
  if (std::fabs(q) <= 0.425) {
    const double r = 0.180625 - q * q;
    return q *
           (((((((2.5090809287301226727e+3 * r + 3.3430575583588128105e+4) * r +
                 6.7265770927008700853e+4) * r + 4.5921953931549871457e+4) * r +
               1.3731693765509461125e+4) * r + 1.9715909503065514427e+3) * r +
             1.3314166789178437745e+2) * r + 3.3871328727963666080e0) /
           (((((((5.2264952788528545610e+3 * r + 2.8729085735721942674e+4) * r +
                 3.9307895800092710610e+4) * r + 2.1213794301586595867e+4) * r +
               5.3941960214247511077e+3) * r + 6.8718700749205790830e+2) * r +
             4.2313330701600911252e+1) * r + 1.0);
  }
  // log of the smaller tail: of p itself below 1/2, of 1 - p = -expm1(y) above
  const double tail = q < 0.0 ? y : std::log(-std::expm1(y));
  double r = std::sqrt(-tail);
  double x;
  if (r <= 5.0) {
    r -= 1.6;
    x = (((((((7.74545014278341407640e-4 * r + 2.27238449892691845833e-2) * r +
              2.41780725177450611770e-1) * r + 1.27045825245236838258e0) * r +
            3.64784832476320460504e0) * r + 5.76949722146069140550e0) * r +
          4.63033784615654529590e0) * r + 1.42343711074968357734e0) /
        (((((((1.05075007164441684324e-9 * r + 5.47593808499534494600e-4) * r +
              1.51986665636164571966e-2) * r + 1.48103976427480074590e-1) * r +
            6.89767334985100004550e-1) * r + 1.67638483018380384940e0) * r +
          2.05319162663775882187e0) * r + 1.0);
  } else if (r <= 26.0) {
    r -= 5.0;
    x = (((((((2.01033439929228813265e-7 * r + 2.71155556874348757815e-5) * r +
              1.24266094738807843860e-3) * r + 2.65321895265761230930e-2) * r +
            2.96560571828504891230e-1) * r + 1.78482653991729133580e0) * r +
          5.46378491116411436990e0) * r + 6.65790464350110377720e0) /
        (((((((2.04426310338993978564e-15 * r + 1.42151175831644588870e-7) * r +
              1.84631831751005468180e-5) * r + 7.86869131145613259100e-4) * r +
            1.48753612908506148525e-2) * r + 1.36929880922735805310e-1) * r +
          5.99832206555887937690e-1) * r + 1.0);
  } else {
    x = std::sqrt(-2.0 * tail - std::log(-4.0 * 3.141592653589793 * tail));
    for (int i = 0; i < 4; ++i) {  // Newton on log Phi(-x) = tail, x > 0
      const double g = log_ndtr(-x) - tail;
      const double slope = std::exp(-0.5 * x * x - 0.5 * kLog2Pi - log_ndtr(-x));
      x += g / slope;
    }
  }
  return q < 0.0 ? -x : x;
}

// ndtr(x) (mode 0), log_ndtr(x) (1) or ndtri_exp(x) (2) of every item of `x` into `out`
// (n float64 items each): the elementwise forms for contactlog.estimators.special.
PyObject* normal_cdf(PyObject*, PyObject* args) {
  PyObject *o_x, *o_out;
  Py_ssize_t n;
  int mode;
  if (!PyArg_ParseTuple(args, "OOni", &o_x, &o_out, &n, &mode)) return nullptr;
  if (mode < 0 || mode > 2) {
    PyErr_Format(PyExc_ValueError, "mode must be 0, 1 or 2, not %d", mode);
    return nullptr;
  }
  Buffer x, out;
  if (!x.get(o_x, n, false, "x") || !out.get(o_out, n, true, "out")) return nullptr;
  const double* px = x.d();
  double* po = out.d();
  constexpr double kSqrtHalf = 0.7071067811865476;
  Py_BEGIN_ALLOW_THREADS;
  if (mode == 0) {
    for (Py_ssize_t i = 0; i < n; ++i) po[i] = 0.5 * std::erfc(-px[i] * kSqrtHalf);
  } else if (mode == 1) {
    for (Py_ssize_t i = 0; i < n; ++i) po[i] = log_ndtr(px[i]);
  } else {
    for (Py_ssize_t i = 0; i < n; ++i) po[i] = ndtri_exp(px[i]);
  }
  Py_END_ALLOW_THREADS;
  Py_RETURN_NONE;
}

PyMethodDef methods[] = {
    {"run", run, METH_VARARGS, "The per-foot measurement terms over all steps, into outputs."},
    {"momentum_inputs", momentum_inputs, METH_VARARGS,
     "The momentum term's residual, normal force and its variances per foot-step (2.1m)."},
    {"momentum_filter", momentum_filter, METH_VARARGS,
     "The forward filter with the momentum term's augmented state inside (2.1m)."},
    {"normal_cdf", normal_cdf, METH_VARARGS,
     "normal_cdf(x, out, n, mode): ndtr (0), log_ndtr (1) or ndtri_exp (2) of x into out."},
    {nullptr, nullptr, 0, nullptr},
};

PyModuleDef module = {
    PyModuleDef_HEAD_INIT, "_foot_terms",
    "The compiled measurement terms of contactlog.estimators.probabilistic (legs of three).",
    -1, methods, nullptr, nullptr, nullptr, nullptr,
};

}  // namespace

PyMODINIT_FUNC PyInit__foot_terms() { return PyModule_Create(&module); }
