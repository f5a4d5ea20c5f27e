// A whole arm as a robot file describes it, ordered from the base outwards.
#pragma once
#include <string>
#include <vector>

#include "vdcbus/core/control_gains.hpp"
#include "vdcbus/core/module_descriptor.hpp"
#include "vdcbus/protocol/config.hpp"

namespace vdc {

struct RobotDescription {
    std::string name;
    Vec3 gravity = Vec3(0.0, 0.0, -9.81);  // gravitational acceleration in the base frame, m/s²
    Pose base_mount;                       // pose of B_1 in the base frame
    Vec3 base_mount_rpy = Vec3::Zero();    // the file's rpy for base_mount.R (exact round trip)
    std::vector<ModuleDescriptor> modules;
    proto::ProtocolConfig protocol;        // optional `protocol:` section
    ControlGains control;                  // optional `control:` section
    std::string source_file;               // where it was loaded from (for messages)
};

}  // namespace vdc
