// The rigid-body pass of contactlog/robot/terms.py as one compiled loop over the steps.
//
// pinocchio's Python bindings cost about 1 us per call, and a step needs several calls;
// here the same pinocchio algorithms (crba, rnea, computeGeneralizedGravity,
// computeJointJacobiansTimeVariation, computeCoriolisMatrix) run on a copy of the model,
// rebuilt from the flat description that contactlog/robot/compiled.py packs. The foot
// formulas are those of terms.py::_feet_from_world_jacobians, and the tests check both
// paths against each other to 1e-9.
#include "../_buffer.hpp"

#include <cstdint>
#include <cstring>
#include <string>
#include <vector>

#if __has_include(<pinocchio/multibody.hpp>)  // pinocchio >= 4
#include <pinocchio/multibody.hpp>
#else
#include <pinocchio/multibody/data.hpp>
#include <pinocchio/multibody/joint/joints.hpp>
#include <pinocchio/multibody/model.hpp>
#endif
#include <pinocchio/algorithm/crba.hpp>
#include <pinocchio/algorithm/jacobian.hpp>
#include <pinocchio/algorithm/rnea.hpp>

namespace {

namespace pin = pinocchio;
using Vec = Eigen::VectorXd;
using Vec3 = Eigen::Vector3d;
using RowMat = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
using Mat3N = Eigen::Matrix<double, 3, Eigen::Dynamic, Eigen::RowMajor>;

// Joint codes, the same table as compiled.py::JOINT_CODES.
enum JointCode : std::int64_t {
  FREE_FLYER = 0,
  RX = 1, RY = 2, RZ = 3, REVOLUTE_UNALIGNED = 4,
  RUBX = 5, RUBY = 6, RUBZ = 7, REVOLUTE_UNBOUNDED_UNALIGNED = 8,
  PX = 9, PY = 10, PZ = 11, PRISMATIC_UNALIGNED = 12,
  SPHERICAL = 13, TRANSLATION = 14, PLANAR = 15,
};

pin::SE3 se3_from(const double* p) {
  // 12 numbers: the rotation row-major, then the translation.
  Eigen::Matrix3d R;
  R << p[0], p[1], p[2], p[3], p[4], p[5], p[6], p[7], p[8];
  return pin::SE3(R, Vec3(p[9], p[10], p[11]));
}

bool add_joint(pin::Model& model, std::int64_t code, pin::JointIndex parent,
               const pin::SE3& placement, const Vec3& axis, const std::string& name) {
  switch (code) {
    case FREE_FLYER: model.addJoint(parent, pin::JointModelFreeFlyer(), placement, name); break;
    case RX: model.addJoint(parent, pin::JointModelRX(), placement, name); break;
    case RY: model.addJoint(parent, pin::JointModelRY(), placement, name); break;
    case RZ: model.addJoint(parent, pin::JointModelRZ(), placement, name); break;
    case REVOLUTE_UNALIGNED:
      model.addJoint(parent, pin::JointModelRevoluteUnaligned(axis), placement, name); break;
    case RUBX: model.addJoint(parent, pin::JointModelRUBX(), placement, name); break;
    case RUBY: model.addJoint(parent, pin::JointModelRUBY(), placement, name); break;
    case RUBZ: model.addJoint(parent, pin::JointModelRUBZ(), placement, name); break;
    case REVOLUTE_UNBOUNDED_UNALIGNED:
      model.addJoint(parent, pin::JointModelRevoluteUnboundedUnaligned(axis), placement, name);
      break;
    case PX: model.addJoint(parent, pin::JointModelPX(), placement, name); break;
    case PY: model.addJoint(parent, pin::JointModelPY(), placement, name); break;
    case PZ: model.addJoint(parent, pin::JointModelPZ(), placement, name); break;
    case PRISMATIC_UNALIGNED:
      model.addJoint(parent, pin::JointModelPrismaticUnaligned(axis), placement, name); break;
    case SPHERICAL: model.addJoint(parent, pin::JointModelSpherical(), placement, name); break;
    case TRANSLATION:
      model.addJoint(parent, pin::JointModelTranslation(), placement, name); break;
    case PLANAR: model.addJoint(parent, pin::JointModelPlanar(), placement, name); break;
    default: return false;
  }
  return true;
}

using contactlog::Buffer;

// The model rebuilt and the loop over the steps, once every buffer is checked (C++
// exceptions are turned into Python ones by the caller, or inside for the loop).
PyObject* run_checked(const Buffer& codes, const Buffer& parents, const Buffer& place,
                      const Buffer& axes, const Buffer& inertia, const Buffer& arm,
                      const Buffer& grav, const Buffer& fjoint, const Buffer& fplace,
                      const Buffer& bq, const Buffer& bv, const Buffer& ba, const Buffer& bt,
                      const Buffer& bM, const Buffer& bh, const Buffer& bg, const Buffer& bCTv,
                      const Buffer& bp, const Buffer& bJ, const Buffer& bdJv, const Buffer& bvf,
                      const Buffer& baf, const Buffer& bMa, Py_ssize_t T, Py_ssize_t nq,
                      Py_ssize_t nv, Py_ssize_t nj, Py_ssize_t F, bool exact) {
  pin::Model model;
  for (Py_ssize_t j = 0; j < nj; ++j) {
    const std::int64_t parent = parents.i()[j];
    if (parent < 0 || parent > j) {
      PyErr_Format(PyExc_ValueError, "joint %zd has parent %lld", j + 1,
                   static_cast<long long>(parent));
      return nullptr;
    }
    const double* ax = axes.d() + 3 * j;
    if (!add_joint(model, codes.i()[j], static_cast<pin::JointIndex>(parent),
                   se3_from(place.d() + 12 * j), Vec3(ax[0], ax[1], ax[2]),
                   "joint" + std::to_string(j + 1))) {
      PyErr_Format(PyExc_ValueError, "joint %zd has unknown code %lld", j + 1,
                   static_cast<long long>(codes.i()[j]));
      return nullptr;
    }
    const double* in = inertia.d() + 10 * j;  // mass, lever (3), I at com (xx yx yy zx zy zz)
    model.appendBodyToJoint(
        static_cast<pin::JointIndex>(j + 1),
        pin::Inertia(in[0], Vec3(in[1], in[2], in[3]),
                     pin::Symmetric3(in[4], in[5], in[6], in[7], in[8], in[9])),
        pin::SE3::Identity());
  }
  if (model.nq != nq || model.nv != nv) {
    PyErr_Format(PyExc_ValueError, "rebuilt model has nq %d nv %d, expected %zd %zd", model.nq,
                 model.nv, nq, nv);
    return nullptr;
  }
  model.armature = Eigen::Map<const Vec>(arm.d(), nv);
  model.gravity.linear(Vec3(grav.d()[0], grav.d()[1], grav.d()[2]));
  std::vector<pin::JointIndex> foot_joint(F);
  std::vector<pin::SE3> foot_place(F);
  for (Py_ssize_t k = 0; k < F; ++k) {
    const std::int64_t jid = fjoint.i()[k];
    if (jid < 0 || jid > nj) {
      PyErr_Format(PyExc_ValueError, "foot %zd is on joint %lld", k, static_cast<long long>(jid));
      return nullptr;
    }
    foot_joint[k] = static_cast<pin::JointIndex>(jid);
    foot_place[k] = se3_from(fplace.d() + 12 * k);
  }

  const double *q = bq.d(), *v = bv.d(), *a = ba.d(), *t = bt.d();
  double *M = bM.d(), *h = bh.d(), *g = bg.d(), *CTv = bCTv.d(), *p_f = bp.d(), *J_f = bJ.d();
  double *dJv_f = bdJv.d(), *v_f = bvf.d(), *a_f = baf.d(), *Ma = bMa.d();

  std::string failure;
  bool failed = false;
  Py_BEGIN_ALLOW_THREADS;
  try {
  pin::Data data(model);
  const Vec zero = Vec::Zero(nv);
  pin::Data::Matrix6x J6(6, nv), dJ6(6, nv);
  Mat3N J_p(3, nv);
  RowMat M_prev(nv, nv);
  Vec Mdot_v(nv);
  for (Py_ssize_t s = 0; s < T; ++s) {
    Eigen::Map<const Vec> q_s(q + s * nq, nq), v_s(v + s * nv, nv);
    Eigen::Map<RowMat> M_s(M + s * nv * nv, nv, nv);
    Eigen::Map<Vec> h_s(h + s * nv, nv), g_s(g + s * nv, nv), CTv_s(CTv + s * nv, nv);
    pin::crba(model, data, q_s);
    data.M.triangularView<Eigen::StrictlyLower>() =
        data.M.transpose().triangularView<Eigen::StrictlyLower>();
    M_s = data.M;
    if (Ma != nullptr && a != nullptr)
      Eigen::Map<Vec>(Ma + s * nv, nv).noalias() = data.M * Eigen::Map<const Vec>(a + s * nv, nv);
    h_s = pin::rnea(model, data, q_s, v_s, zero);
    g_s = pin::computeGeneralizedGravity(model, data, q_s);
    pin::computeJointJacobiansTimeVariation(model, data, q_s, v_s);
    for (Py_ssize_t k = 0; k < F; ++k) {
      const Py_ssize_t sk = s * F + k;
      J6.setZero();
      dJ6.setZero();
      pin::getJointJacobian(model, data, foot_joint[k], pin::WORLD, J6);
      pin::getJointJacobianTimeVariation(model, data, foot_joint[k], pin::WORLD, dJ6);
      const Vec3 p = data.oMi[foot_joint[k]].act(foot_place[k].translation());
      // J_p = J_lin - [p]x J_ang; dJ_p v = dJ_lin v - p x (dJ_ang v) - v_p x w.
      for (Py_ssize_t c = 0; c < nv; ++c)
        J_p.col(c) = J6.col(c).head<3>() - p.cross(J6.col(c).tail<3>());
      const Vec3 v_p = J_p * v_s;
      const Vec3 w = J6.bottomRows<3>() * v_s;
      const Eigen::Matrix<double, 6, 1> dJv6 = dJ6 * v_s;
      const Vec3 dJv_p = dJv6.head<3>() - p.cross(dJv6.tail<3>()) - v_p.cross(w);
      Eigen::Map<Vec3>(p_f + 3 * sk) = p;
      Eigen::Map<Mat3N>(J_f + 3 * nv * sk, 3, nv) = J_p;
      Eigen::Map<Vec3>(dJv_f + 3 * sk) = dJv_p;
      Eigen::Map<Vec3>(v_f + 3 * sk) = v_p;
      if (a_f != nullptr) {
        Eigen::Map<const Vec> a_s(a + s * nv, nv);
        Eigen::Map<Vec3>(a_f + 3 * sk) = J_p * a_s + dJv_p;
      }
    }
    if (exact) {
      pin::computeCoriolisMatrix(model, data, q_s, v_s);
      CTv_s.noalias() = data.C.transpose() * v_s;
    } else if (T > 1) {
      // C^T v = Mdot v - (h - g), Mdot the causal backward difference of M.
      if (s > 0) {
        Mdot_v.noalias() = (M_s - M_prev) * v_s / (t[s] - t[s - 1]);
        CTv_s = Mdot_v - (h_s - g_s);
        if (s == 1) {
          Eigen::Map<Vec>(CTv, nv) =
              Mdot_v - (Eigen::Map<Vec>(h, nv) - Eigen::Map<Vec>(g, nv));
        }
      }
      M_prev = M_s;
    } else {
      CTv_s = -(h_s - g_s);
    }
  }
  } catch (const std::exception& err) {
    failed = true;
    failure = err.what();
  } catch (...) {
    failed = true;
    failure = "unknown error in the loop";
  }
  Py_END_ALLOW_THREADS;
  if (failed) {
    PyErr_Format(PyExc_RuntimeError, "pinocchio: %s", failure.c_str());
    return nullptr;
  }
  Py_RETURN_NONE;
}

PyObject* run(PyObject*, PyObject* args) {
  PyObject *o_codes, *o_parents, *o_place, *o_axes, *o_inertia, *o_arm, *o_grav;
  PyObject *o_fjoint, *o_fplace, *o_q, *o_v, *o_a, *o_t;
  PyObject *o_M, *o_h, *o_g, *o_CTv, *o_p, *o_J, *o_dJv, *o_vf, *o_af, *o_Ma;
  Py_ssize_t T, nq, nv;
  int exact;
  if (!PyArg_ParseTuple(args, "OOOOOOOOOnnnOOOOpOOOOOOOOOO", &o_codes, &o_parents, &o_place,
                        &o_axes, &o_inertia, &o_arm, &o_grav, &o_fjoint, &o_fplace, &T, &nq,
                        &nv, &o_q, &o_v, &o_a, &o_t, &exact, &o_M, &o_h, &o_g, &o_CTv, &o_p,
                        &o_J, &o_dJv, &o_vf, &o_af, &o_Ma))
    return nullptr;
  Py_ssize_t nj = PyObject_Length(o_codes);
  Py_ssize_t F = PyObject_Length(o_fjoint);
  if (nj < 0 || F < 0) return nullptr;
  Buffer codes, parents, place, axes, inertia, arm, grav, fjoint, fplace, bq, bv, ba, bt;
  Buffer bM, bh, bg, bCTv, bp, bJ, bdJv, bvf, baf, bMa;
  if (!codes.get(o_codes, nj, false, "codes", false, contactlog::Kind::Int64) ||
      !parents.get(o_parents, nj, false, "parents", false, contactlog::Kind::Int64) ||
      !place.get(o_place, nj * 12, false, "placements") ||
      !axes.get(o_axes, nj * 3, false, "axes") ||
      !inertia.get(o_inertia, nj * 10, false, "inertias") ||
      !arm.get(o_arm, nv, false, "armature") || !grav.get(o_grav, 3, false, "gravity") ||
      !fjoint.get(o_fjoint, F, false, "foot_joints", false, contactlog::Kind::Int64) ||
      !fplace.get(o_fplace, F * 12, false, "foot_placements") ||
      !bq.get(o_q, T * nq, false, "q") || !bv.get(o_v, T * nv, false, "v") ||
      !ba.get(o_a, T * nv, false, "a", true) || !bt.get(o_t, T, false, "t", true) ||
      !bM.get(o_M, T * nv * nv, true, "M") || !bh.get(o_h, T * nv, true, "h") ||
      !bg.get(o_g, T * nv, true, "g") || !bCTv.get(o_CTv, T * nv, true, "CTv") ||
      !bp.get(o_p, T * F * 3, true, "p_f") || !bJ.get(o_J, T * F * 3 * nv, true, "J_f") ||
      !bdJv.get(o_dJv, T * F * 3, true, "dJv_f") || !bvf.get(o_vf, T * F * 3, true, "v_f") ||
      !baf.get(o_af, T * F * 3, true, "a_f", true) || !bMa.get(o_Ma, T * nv, true, "Ma", true))
    return nullptr;
  if (!exact && T > 1 && !bt.held) {
    PyErr_SetString(PyExc_ValueError, "t is required unless exact");
    return nullptr;
  }
  if ((baf.held || bMa.held) && !ba.held) {
    PyErr_SetString(PyExc_ValueError, "a_f and Ma need a");
    return nullptr;
  }
  try {
    return run_checked(codes, parents, place, axes, inertia, arm, grav, fjoint, fplace, bq, bv,
                       ba, bt, bM, bh, bg, bCTv, bp, bJ, bdJv, bvf, baf, bMa, T, nq, nv, nj, F,
                       exact != 0);
  } catch (const std::exception& err) {
    PyErr_Format(PyExc_RuntimeError, "pinocchio: %s", err.what());
  } catch (...) {
    PyErr_SetString(PyExc_RuntimeError, "pinocchio: unknown error while building the model");
  }
  return nullptr;
}

PyMethodDef methods[] = {
    {"run", run, METH_VARARGS, "Run the rigid-body pass over all steps into the given outputs."},
    {nullptr, nullptr, 0, nullptr},
};

PyModuleDef module = {
    PyModuleDef_HEAD_INIT, "_rigid_body",
    "The compiled rigid-body pass (pinocchio C++), used by contactlog.robot.terms.", -1,
    methods,
};

}  // namespace

PyMODINIT_FUNC PyInit__rigid_body() {
  PyObject* m = PyModule_Create(&module);
  if (m != nullptr && PyModule_AddStringConstant(m, "pinocchio_version", PINOCCHIO_VERSION) != 0) {
    Py_DECREF(m);
    return nullptr;
  }
  return m;
}
