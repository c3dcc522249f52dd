#include "dynid/sim/mujoco_model.h"

#include <fmt/format.h>
#include <mujoco/mujoco.h>

#include <Eigen/Geometry>
#include <cstring>

#include "dynid/core/error.h"

namespace dynid::sim {
namespace {

std::string V3(const Eigen::Vector3d& v) {
  return fmt::format("{:.17g} {:.17g} {:.17g}", v.x(), v.y(), v.z());
}

double At(const std::vector<double>& v, int j) {
  return v.empty() ? 0.0 : v[static_cast<size_t>(j)];
}

}  // namespace

std::string MjcfFromModel(const rbd::Model& model, const MjcfOptions& o) {
  const int n = model.nq();
  for (const std::vector<double>* v :
       {&o.armature, &o.damping, &o.frictionloss, &o.stiffness, &o.springref}) {
    if (!v->empty() && static_cast<int>(v->size()) != n) {
      throw Error(fmt::format("MJCF: a per-joint option has {} entries, the model has {} joints",
                              v->size(), n));
    }
  }
  if (!o.body_geoms.empty() && static_cast<int>(o.body_geoms.size()) != n) {
    throw Error("MJCF: body_geoms needs one entry per body");
  }
  std::string xml = fmt::format(
      "<mujoco model=\"{}\">\n"
      "  <compiler angle=\"radian\" inertiafromgeom=\"false\" boundmass=\"0\" "
      "boundinertia=\"0\" balanceinertia=\"false\"/>\n"
      "  <option timestep=\"{:.17g}\" integrator=\"{}\" gravity=\"{}\"/>\n"
      "  <worldbody>\n",
      o.model_name, o.timestep, o.integrator, V3(model.gravity()));
  std::string close;
  for (int i = 0; i < n; ++i) {
    const rbd::Body& b = model.body(i);
    const Eigen::Quaterniond quat(b.placement.R);
    const double m = b.inertia.m;
    const Eigen::Vector3d c = m > 0.0 ? Eigen::Vector3d(b.inertia.h / m) : Eigen::Vector3d::Zero();
    Eigen::Matrix3d s;
    s << 0, -c.z(), c.y(), c.z(), 0, -c.x(), -c.y(), c.x(), 0;
    const Eigen::Matrix3d Ic = b.inertia.I - m * s.transpose() * s;
    const std::string indent(static_cast<size_t>(4 + 2 * i), ' ');
    xml +=
        fmt::format("{}<body name=\"{}\" pos=\"{}\" quat=\"{:.17g} {:.17g} {:.17g} {:.17g}\">\n",
                    indent, b.link_name, V3(b.placement.p), quat.w(), quat.x(), quat.y(), quat.z());
    xml += fmt::format(
        "{}  <inertial pos=\"{}\" mass=\"{:.17g}\" fullinertia=\"{:.17g} {:.17g} {:.17g} {:.17g} "
        "{:.17g} {:.17g}\"/>\n",
        indent, V3(c), m, Ic(0, 0), Ic(1, 1), Ic(2, 2), Ic(0, 1), Ic(0, 2), Ic(1, 2));
    const char* type = b.type == rbd::JointType::kPrismatic ? "slide" : "hinge";
    xml += fmt::format(
        "{}  <joint name=\"{}\" type=\"{}\" axis=\"{}\" armature=\"{:.17g}\" damping=\"{:.17g}\" "
        "frictionloss=\"{:.17g}\" stiffness=\"{:.17g}\" springref=\"{:.17g}\" "
        "limited=\"false\"/>\n",
        indent, b.joint_name, type, V3(b.axis), At(o.armature, i), At(o.damping, i),
        At(o.frictionloss, i), At(o.stiffness, i), At(o.springref, i));
    if (!o.body_geoms.empty()) {
      xml += fmt::format("{}  {}\n", indent, o.body_geoms[static_cast<size_t>(i)]);
    }
    close = fmt::format("{}</body>\n{}", indent, close);
  }
  xml += close + o.worldbody_extra + "  </worldbody>\n";
  if (o.motors || !o.actuator_extra.empty()) {
    xml += "  <actuator>\n";
    for (int i = 0; i < n && o.motors; ++i) {
      if (!o.motor_joints.empty() && !o.motor_joints[static_cast<size_t>(i)]) continue;
      xml += fmt::format("    <motor name=\"{}_motor\" joint=\"{}\" gear=\"1\"/>\n",
                         model.body(i).joint_name, model.body(i).joint_name);
    }
    xml += o.actuator_extra + "  </actuator>\n";
  }
  return xml + "</mujoco>\n";
}

MujocoSim::MujocoSim(const std::string& mjcf) {
  auto vfs = std::make_unique<mjVFS>();
  mj_defaultVFS(vfs.get());
  const char* name = "dynid_model.xml";
  if (mj_makeEmptyFileVFS(vfs.get(), name, static_cast<int>(mjcf.size())) != 0) {
    throw Error("MuJoCo: cannot create the in-memory model file");
  }
  const int index = mj_findFileVFS(vfs.get(), name);
  std::memcpy(vfs->filedata[index], mjcf.data(), mjcf.size());
  char error[1000] = "";
  model_ = mj_loadXML(name, vfs.get(), error, sizeof error);
  mj_deleteVFS(vfs.get());
  if (model_ == nullptr) throw Error(std::string("MuJoCo: cannot load the model: ") + error);
  data_ = mj_makeData(model_);
  if (data_ == nullptr) {
    mj_deleteModel(model_);
    throw Error("MuJoCo: cannot allocate mjData");
  }
}

MujocoSim::~MujocoSim() {
  if (data_ != nullptr) mj_deleteData(data_);
  if (model_ != nullptr) mj_deleteModel(model_);
}

}  // namespace dynid::sim
