#include "robot/robot_impl.hpp"

#include <console_bridge/console.h>
#include <urdf_parser/urdf_parser.h>

#include <algorithm>
#include <mutex>
#include <set>
#include <sstream>

namespace graspxfer {
namespace robot_detail {
namespace {

// ------------------------------------------------------------------ URDF parsing

// urdfdom reports its errors through console_bridge; they are captured so that the ConfigError
// carries them and the library stays silent. The handler is process-global, hence the lock.
class CapturingHandler : public console_bridge::OutputHandler {
 public:
  void log(const std::string& text, console_bridge::LogLevel level, const char*, int) override {
    if (level < console_bridge::CONSOLE_BRIDGE_LOG_ERROR) return;
    if (!messages.empty()) messages += "; ";
    messages += text;
  }
  std::string messages;
};

void check_urdf_shape(const std::string& xml, const std::string& source) {
  const std::string where = "robot URDF " + source + ": ";
  if (xml.size() > kMaxUrdfBytes) throw ConfigError(where + "larger than 8 MiB");
  int depth = 0;
  std::size_t elements = 0;
  for (std::size_t i = 0; i < xml.size(); ++i) {
    if (xml[i] != '<') continue;
    if (xml.compare(i, 4, "<!--") == 0) {
      const auto e = xml.find("-->", i + 4);
      if (e == std::string::npos) break;
      i = e + 2;
      continue;
    }
    if (xml.compare(i, 9, "<![CDATA[") == 0) {
      const auto e = xml.find("]]>", i + 9);
      if (e == std::string::npos) break;
      i = e + 2;
      continue;
    }
    const char next = i + 1 < xml.size() ? xml[i + 1] : '\0';
    if (next == '?' || next == '!') continue;
    // find the end of the tag, skipping quoted attribute values
    std::size_t j = i + 1;
    char quote = 0;
    for (; j < xml.size(); ++j) {
      if (quote) {
        if (xml[j] == quote) quote = 0;
      } else if (xml[j] == '"' || xml[j] == '\'') {
        quote = xml[j];
      } else if (xml[j] == '>') {
        break;
      }
    }
    if (j >= xml.size()) break;  // unterminated: the parser reports it
    if (next == '/') {
      if (depth > 0) --depth;
    } else if (xml[j - 1] != '/') {
      if (++depth > kMaxUrdfDepth)
        throw ConfigError(where + "XML nested deeper than " + std::to_string(kMaxUrdfDepth) + " elements");
    }
    if (next != '/' && ++elements > kMaxUrdfElements)
      throw ConfigError(where + "more than " + std::to_string(kMaxUrdfElements) + " XML elements");
    i = j;
  }
}

urdf::ModelInterfaceSharedPtr parse_urdf(const std::string& xml, const std::string& source) {
  check_urdf_shape(xml, source);
  static std::mutex mutex;
  std::lock_guard<std::mutex> lock(mutex);
  CapturingHandler handler;
  console_bridge::useOutputHandler(&handler);
  struct Restore {
    ~Restore() { console_bridge::restorePreviousOutputHandler(); }
  } restore;
  urdf::ModelInterfaceSharedPtr model;
  try {
    model = urdf::parseURDF(xml);
  } catch (const std::exception& e) {
    throw ConfigError("robot URDF " + source + ": " + e.what());
  }
  if (!model)
    throw ConfigError("robot URDF " + source + ": malformed or invalid URDF" +
                      (handler.messages.empty() ? std::string() : " (" + handler.messages + ")"));
  return model;
}

std::string link_list(const urdf::ModelInterface& model) {
  std::vector<std::string> names;
  for (const auto& kv : model.links_) names.push_back(kv.first);
  std::sort(names.begin(), names.end());
  std::string s;
  for (std::size_t i = 0; i < names.size() && i < 20; ++i) s += (i ? ", " : "") + names[i];
  if (names.size() > 20) s += ", ...";
  return s;
}

bool finite(const urdf::Pose& p) {
  double x, y, z, w;
  p.rotation.getQuaternion(x, y, z, w);
  return std::isfinite(p.position.x) && std::isfinite(p.position.y) && std::isfinite(p.position.z) &&
         std::isfinite(x) && std::isfinite(y) && std::isfinite(z) && std::isfinite(w);
}

KDL::Frame to_kdl(const urdf::Pose& p) {
  double x, y, z, w;
  p.rotation.getQuaternion(x, y, z, w);
  return KDL::Frame(KDL::Rotation::Quaternion(x, y, z, w), KDL::Vector(p.position.x, p.position.y, p.position.z));
}

}  // namespace

std::shared_ptr<Robot::Impl> build_chain(const std::string& xml, const std::string& source, const std::string& base,
                                         const std::string& tip) {
  const urdf::ModelInterfaceSharedPtr model = parse_urdf(xml, source);
  const std::string where = "robot URDF " + source;
  if (!model->getLink(base))
    throw ConfigError(where + ": unknown base link '" + base + "' (links: " + link_list(*model) + ")");
  if (!model->getLink(tip))
    throw ConfigError(where + ": unknown tip link '" + tip + "' (links: " + link_list(*model) + ")");
  if (base == tip) throw ConfigError(where + ": base and tip are the same link '" + base + "'");

  // urdfdom keeps the last of several parent joints of a link and accepts a joint from a link to
  // itself; both make the kinematic tree a graph (the walk below would never end on a cycle).
  std::map<std::string, std::string> parent_joint_of;
  for (const auto& kv : model->joints_) {
    const urdf::JointSharedPtr& j = kv.second;
    if (!j) continue;
    if (j->parent_link_name == j->child_link_name)
      throw ConfigError(where + ": joint '" + j->name + "' has link '" + j->child_link_name + "' as parent and child");
    const auto [it, fresh] = parent_joint_of.emplace(j->child_link_name, j->name);
    if (!fresh)
      throw ConfigError(where + ": link '" + j->child_link_name + "' has two parent joints ('" + it->second + "' and '" +
                        j->name + "')");
  }
  std::vector<urdf::JointConstSharedPtr> joints;
  std::set<std::string> seen;
  for (urdf::LinkConstSharedPtr link = model->getLink(tip); link->name != base;) {
    if (!link->parent_joint || !link->getParent())
      throw ConfigError(where + ": tip link '" + tip + "' is not below base link '" + base + "'");
    if (!seen.insert(link->name).second)
      throw ConfigError(where + ": the joints above link '" + link->name + "' form a cycle");
    joints.push_back(link->parent_joint);
    link = link->getParent();
  }
  std::reverse(joints.begin(), joints.end());

  auto impl = std::make_shared<Robot::Impl>();
  impl->name = model->getName();
  impl->base = base;
  impl->tip = tip;
  impl->source = source;
  std::vector<double> lower, upper;
  for (const auto& j : joints) {
    const std::string jw = where + ": joint '" + j->name + "'";
    if (!finite(j->parent_to_joint_origin_transform)) throw ConfigError(jw + " has a non-finite origin");
    const KDL::Frame origin = to_kdl(j->parent_to_joint_origin_transform);
    if (j->type == urdf::Joint::FIXED) {
      impl->chain.addSegment(KDL::Segment(j->child_link_name, KDL::Joint(j->name, KDL::Joint::Fixed), origin));
      continue;
    }
    if (j->type == urdf::Joint::PLANAR || j->type == urdf::Joint::FLOATING || j->type == urdf::Joint::UNKNOWN)
      throw ConfigError(jw + ": only revolute, continuous, prismatic and fixed joints are supported");
    if (j->mimic) throw ConfigError(jw + ": mimic joints are not supported in a kinematic chain");
    KDL::Vector a(j->axis.x, j->axis.y, j->axis.z);
    if (!(std::isfinite(a.x()) && std::isfinite(a.y()) && std::isfinite(a.z())) || a.Norm() < 1e-12)
      throw ConfigError(jw + " has a zero or non-finite axis");
    a.Normalize();
    JointKind kind = JointKind::Continuous;
    double lo = -kInf, hi = kInf;
    if (j->type != urdf::Joint::CONTINUOUS) {
      kind = j->type == urdf::Joint::PRISMATIC ? JointKind::Prismatic : JointKind::Revolute;
      if (!j->limits) throw ConfigError(jw + " has no <limit>");
      lo = j->limits->lower;
      hi = j->limits->upper;
      std::ostringstream lim;
      lim << " (lower " << lo << ", upper " << hi << ")";
      if (!std::isfinite(lo) || !std::isfinite(hi)) throw ConfigError(jw + " has non-finite limits" + lim.str());
      if (lo > hi) throw ConfigError(jw + " has inverted limits" + lim.str());
    }
    // The KDL joint turns about (or slides along) its axis through the joint frame origin, both in
    // the parent link frame; the segment then ends in the joint (= child link) frame.
    const KDL::Joint kj(j->name, origin.p, origin.M * a,
                        kind == JointKind::Prismatic ? KDL::Joint::TransAxis : KDL::Joint::RotAxis);
    impl->chain.addSegment(KDL::Segment(j->child_link_name, kj, origin));
    impl->joint_names.push_back(j->name);
    impl->kinds.push_back(kind);
    lower.push_back(lo);
    upper.push_back(hi);
  }
  impl->dof = static_cast<int>(impl->joint_names.size());
  if (impl->dof == 0)
    throw ConfigError(where + ": no movable joint between '" + base + "' and '" + tip + "'");
  impl->lower = Eigen::Map<const Eigen::VectorXd>(lower.data(), impl->dof);
  impl->upper = Eigen::Map<const Eigen::VectorXd>(upper.data(), impl->dof);

  // Zero configuration: joint axes, points on them, tip pose and a length scale.
  KDL::Frame F = KDL::Frame::Identity();
  Eigen::Vector3d prev = Eigen::Vector3d::Zero();
  double length = 0.0;
  for (unsigned s = 0; s < impl->chain.getNrOfSegments(); ++s) {
    const KDL::Segment& seg = impl->chain.getSegment(s);
    if (seg.getJoint().getType() != KDL::Joint::Fixed) {
      const Eigen::Vector3d p = to_eigen(F * seg.getJoint().JointOrigin());
      impl->axis.push_back(to_eigen(F.M * seg.getJoint().JointAxis()).normalized());
      impl->point.push_back(p);
      length += (p - prev).norm();
      prev = p;
    }
    F = F * seg.pose(0.0);
  }
  impl->T_base_tip0 = to_eigen(F);
  length += (impl->T_base_tip0.translation() - prev).norm();
  impl->length_scale = std::max(length, 1e-3);
  impl->detect_closed_form();
  return impl;
}

}  // namespace robot_detail
}  // namespace graspxfer
