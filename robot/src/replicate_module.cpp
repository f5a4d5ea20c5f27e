#include <stdexcept>
#include <string>

#include "vdcbus/robot/robot_file.hpp"

namespace vdc {

RobotDescription replicate_module(const RobotDescription& robot, std::size_t n) {
    if (n == 0) throw std::invalid_argument("replicate_module: n must be >= 1");
    if (robot.modules.empty()) throw std::invalid_argument("replicate_module: the robot has no module");
    RobotDescription out = robot;
    out.modules.assign(n, robot.modules[0]);
    for (std::size_t i = 0; i < n; ++i) out.modules[i].name = "m" + std::to_string(i + 1);
    return out;
}

}  // namespace vdc
