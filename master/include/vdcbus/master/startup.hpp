// Start-up over the bus (non-real-time; may allocate): discovery, descriptor read, assembly
// of the robot, configuration, enable, and the state commands used to stop (docs/master.md).
#pragma once
#include <memory>
#include <vector>

#include "vdcbus/drivers/transport.hpp"
#include "vdcbus/master/master.hpp"
#include "vdcbus/protocol/management.hpp"

namespace vdc::master {

struct Bus {
    drv::Transport& transport;
    drv::Address group;  // master → all destination (the bus multicast group)
};

// Broadcast DISCOVERY_REQUEST, collect replies for discovery_window_s, retry up to
// discovery_attempts times until `expected` modules answered (expected = 0: one window).
// Returns the modules with name, serial, MAC (no descriptor yet). Throws MasterError(1).
std::vector<ModuleInfo> discover(Bus& bus, const MasterOptions& o, std::size_t expected);

// DESCRIPTOR_READ in chunks (unicast), then parse_module_yaml. Throws MasterError(1).
void read_descriptor(Bus& bus, const MasterOptions& o, ModuleInfo& m);

// Order the modules (robot file order, else natural sort of names: m1 < m2 < m10), check
// them against the robot file if any, and assign addresses 1..n. Throws MasterError(1)
// naming the module and the first differing key.
void assemble(std::vector<ModuleInfo>& modules, const std::optional<RobotDescription>& robot);

// Natural order of names: digit runs compare as numbers.
bool natural_less(const std::string& a, const std::string& b);

// The runtime for the assembled chain (chain model, trajectory, laws, buffers).
std::unique_ptr<MasterRuntime> make_runtime(Bus& bus, const MasterOptions& o, const std::vector<ModuleInfo>& modules,
                                            std::uint16_t session);

// CONFIGURE every module (unicast), wait for each acceptance. Throws MasterError(1).
void configure_all(Bus& bus, const MasterOptions& o, const MasterRuntime& rt, const std::vector<ModuleInfo>& modules);

// STATE_COMMAND to every module (unicast, one at a time) and wait for its STATUS_REPORT.
// Returns the names of modules that did not accept (empty = all did).
std::vector<std::string> command_all(Bus& bus, const MasterOptions& o, const MasterRuntime& rt,
                                     const std::vector<ModuleInfo>& modules, proto::StateCommandCode cmd,
                                     double timeout_s);

}  // namespace vdc::master
