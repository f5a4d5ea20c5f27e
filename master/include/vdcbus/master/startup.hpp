// The start-up steps that need no bus (MasterNode runs the ones that do): ordering and
// checking the chain against the robot file, and building the runtime of the control cycle.
#pragma once
#include <cstddef>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "vdcbus/master/master.hpp"

namespace vdc::master {

// Order the modules (robot file order, else natural sort of names: m1 < m2 < m10, or on a bus
// that fixes addresses the node ids), check them against the robot file if any, and assign
// addresses 1..n (on such a bus: check that each module's node id is its position). Throws
// MasterError(1) naming the module and the first differing key, or the node id to set.
void assemble(std::vector<ModuleInfo>& modules, const std::optional<RobotDescription>& robot,
              bool bus_fixes_addresses = false);

// Natural order of names: digit runs compare as numbers.
bool natural_less(const std::string& a, const std::string& b);

// The runtime for the assembled chain (chain model, trajectory, laws, buffers).
std::unique_ptr<MasterRuntime> make_runtime(const MasterOptions& o, const std::vector<ModuleInfo>& modules,
                                            std::uint16_t session, const drv::Address& group,
                                            std::size_t max_message_bytes);

}  // namespace vdc::master
