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

PyMethodDef methods[] = {
    {"run", run, METH_VARARGS, "The per-foot measurement terms over all steps, into outputs."},
    {nullptr, nullptr, 0, nullptr},
};

PyModuleDef module = {
    PyModuleDef_HEAD_INIT, "_foot_terms",
    "The compiled measurement terms of contactlog.estimators.probabilistic (legs of three).",
    -1, methods, nullptr, nullptr, nullptr, nullptr,
};

}  // namespace

PyMODINIT_FUNC PyInit__foot_terms() { return PyModule_Create(&module); }
