// Robot files (YAML, schema in docs/robot-file.md): load, validate, write, replicate.
// Every load either returns a fully validated description or throws RobotFileError.
#pragma once
#include <cstddef>
#include <string>

#include "vdcbus/core/module_descriptor.hpp"
#include "vdcbus/robot/robot_description.hpp"
#include "vdcbus/robot/robot_file_error.hpp"
#include "vdcbus/robot/rpy.hpp"

namespace vdc {

// Reads and validates a robot file. A file that cannot be read is a RobotFileError (line 0).
RobotDescription load_robot_file(const std::string& path);

// The same, from text; source_name is what the messages call the file.
RobotDescription parse_robot_yaml(const std::string& text, const std::string& source_name);

// One module as canonical YAML: the keys of a `modules:` entry (mount_rpy always present),
// doubles with 17 significant digits, so parse_module_yaml(module_to_yaml(m)) == m exactly.
// This is what a module sends the master in a descriptor read.
std::string module_to_yaml(const ModuleDescriptor& module);
ModuleDescriptor parse_module_yaml(const std::string& text, const std::string& source_name);

// A whole robot file (with its protocol: and control: sections); round-trips exactly through
// parse_robot_yaml. Throws std::invalid_argument if modules[0].mount_R is not the identity
// (the file format puts the first module's mounting in base_mount).
std::string robot_to_yaml(const RobotDescription& robot);

// n copies of robot.modules[0], named m1..mn; everything else as in robot. Used by
// `vdc-hil --modules N`. Throws std::invalid_argument if n == 0 or robot has no module.
RobotDescription replicate_module(const RobotDescription& robot, std::size_t n);

}  // namespace vdc
