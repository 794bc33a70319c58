// The engine's pinocchio::Model, rebuilt from its description (coopid.engine.model.describe)
// with Pinocchio's Model::addJoint and Model::addFrame (both in libpinocchio_default), and
// the numbers Python checks it against (coopid_engine_model_check).
#include <pinocchio/algorithm/crba.hpp>
#include <pinocchio/algorithm/frames.hpp>
#include <pinocchio/algorithm/kinematics.hpp>
#include <pinocchio/algorithm/rnea.hpp>
#include <pinocchio/multibody.hpp>

#include <cstring>
#include <exception>
#include <stdexcept>
#include <string>

#include "coopid_engine.h"

namespace {

using CRef = Eigen::Ref<const Eigen::VectorXd>;

void copy_error(char* err, int errlen, const char* what) {
  if (err == nullptr || errlen <= 0) return;
  std::strncpy(err, what, static_cast<size_t>(errlen - 1));
  err[errlen - 1] = 0;
}

pinocchio::SE3 placement(const double* p) {
  Eigen::Matrix3d R;
  R << p[0], p[1], p[2], p[3], p[4], p[5], p[6], p[7], p[8];
  return pinocchio::SE3(R, Eigen::Vector3d(p[9], p[10], p[11]));
}

pinocchio::Inertia inertia(const double* p) {
  return pinocchio::Inertia::FromDynamicParameters(Eigen::Map<const Eigen::Matrix<double, 10, 1>>(p));
}

// The joint of type code `type` (coopid.engine.model.JOINT_TYPES)
pinocchio::JointModel joint(int type, const double* axis) {
  const Eigen::Vector3d a(axis[0], axis[1], axis[2]);
  switch (type) {
    case 1: return pinocchio::JointModelRX();
    case 2: return pinocchio::JointModelRY();
    case 3: return pinocchio::JointModelRZ();
    case 4: return pinocchio::JointModelRevoluteUnaligned(a);
    case 5: return pinocchio::JointModelRUBX();
    case 6: return pinocchio::JointModelRUBY();
    case 7: return pinocchio::JointModelRUBZ();
    case 8: return pinocchio::JointModelRevoluteUnboundedUnaligned(a);
    case 9: return pinocchio::JointModelPX();
    case 10: return pinocchio::JointModelPY();
    case 11: return pinocchio::JointModelPZ();
    case 12: return pinocchio::JointModelPrismaticUnaligned(a);
    case 13: return pinocchio::JointModelPlanar();
    case 14: return pinocchio::JointModelFreeFlyer();
    case 15: return pinocchio::JointModelSpherical();
    case 16: return pinocchio::JointModelSphericalZYX();
    case 17: return pinocchio::JointModelTranslation();
    default: throw std::invalid_argument("unknown joint type code " + std::to_string(type));
  }
}

}  // namespace

extern "C" {

void* coopid_engine_model_load(const CoopidModelDesc* desc, char* err, int errlen) {
  try {
    auto* model = new pinocchio::Model();
    try {
      const char* name = desc->joint_names;
      for (int j = 0; j < desc->njoints; ++j) {
        const std::string jname(name);
        name += jname.size() + 1;
        const auto id = model->addJoint(static_cast<pinocchio::JointIndex>(desc->parent[j]),
                                        joint(desc->joint_type[j], desc->axis + 3 * j),
                                        placement(desc->placement + 12 * j), jname);
        model->inertias[id] = inertia(desc->inertia + 10 * j);
      }
      name = desc->frame_names;
      for (int f = 0; f < desc->nframes; ++f) {
        const std::string fname(name);
        name += fname.size() + 1;
        model->addFrame(pinocchio::Frame(fname, static_cast<pinocchio::JointIndex>(desc->frame_joint[f]),
                                         static_cast<pinocchio::FrameIndex>(desc->frame_parent[f]),
                                         placement(desc->frame_placement + 12 * f),
                                         static_cast<pinocchio::FrameType>(desc->frame_type[f]),
                                         inertia(desc->frame_inertia + 10 * f)),
                        false);
      }
      if (model->nv != desc->nv) throw std::invalid_argument("the joints do not add up to nv");
      model->armature = Eigen::Map<const Eigen::VectorXd>(desc->armature, desc->nv);
      model->gravity = pinocchio::Motion(Eigen::Map<const Eigen::Matrix<double, 6, 1>>(desc->gravity));
    } catch (...) {
      delete model;
      throw;
    }
    return model;
  } catch (const std::exception& e) {
    copy_error(err, errlen, e.what());
    return nullptr;
  }
}

void coopid_engine_model_free(void* model) { delete static_cast<pinocchio::Model*>(model); }

void coopid_engine_model_dims(const void* model, int* out) {
  const auto* m = static_cast<const pinocchio::Model*>(model);
  out[0] = m->nq;
  out[1] = m->nv;
  out[2] = m->njoints;
  out[3] = static_cast<int>(m->frames.size());
}

int coopid_engine_model_check(const void* model, const double* q, const double* v, double* M, double* h,
                              double* frames, char* err, int errlen) {
  try {
    const auto& m = *static_cast<const pinocchio::Model*>(model);
    pinocchio::Data data(m);
    const Eigen::Map<const Eigen::VectorXd> qm(q, m.nq), vm(v, m.nv);
    const Eigen::VectorXd qv = qm, vv = vm;
    pinocchio::crba(m, data, CRef(qv), pinocchio::Convention::WORLD);
    pinocchio::nonLinearEffects(m, data, CRef(qv), CRef(vv));
    data.M.triangularView<Eigen::StrictlyLower>() = data.M.transpose();
    Eigen::Map<Eigen::MatrixXd>(M, m.nv, m.nv) = data.M;
    Eigen::Map<Eigen::VectorXd>(h, m.nv) = data.nle;
    pinocchio::updateFramePlacements(m, data);  // oMi: crba's
    for (size_t f = 0; f < m.frames.size(); ++f) {
      const auto& oMf = data.oMf[f];
      double* out = frames + 12 * f;
      for (int r = 0; r < 3; ++r)
        for (int c = 0; c < 3; ++c) out[3 * r + c] = oMf.rotation()(r, c);
      for (int r = 0; r < 3; ++r) out[9 + r] = oMf.translation()[r];
    }
    return 0;
  } catch (const std::exception& e) {
    copy_error(err, errlen, e.what());
    return 1;
  }
}

}  // extern "C"
