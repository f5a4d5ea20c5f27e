// Building a module node from its descriptor: one recipe for the nodes a host starts with and
// for the spares that replace them (ModuleHost::request_replace), so a spare is exactly what a
// new module at that place would be. Pure apart from the node's constructor, which with
// JointAtStart::make_safe switches the joint off.
#pragma once
#include <cstddef>
#include <memory>
#include <string>
#include <string_view>

#include "vdcbus/core/control_gains.hpp"
#include "vdcbus/core/module_descriptor.hpp"
#include "vdcbus/drivers/joint_hardware.hpp"
#include "vdcbus/module_daemon/module_node.hpp"
#include "vdcbus/module_daemon/transition_log.hpp"
#include "vdcbus/rt/spsc_ring.hpp"

namespace vdc::moduled {

// What a hosted node is built from besides its descriptor, kept with it for its spares.
struct NodeRecipe {
    ControlGains gains;   // the control: section of --robot (a spare brings only its descriptor)
    NodeOptions options;
    std::string serial;   // the first node's serial; spare n gets spare_serial(serial, n)
};

// What a node and its identity need to live: the node, and the descriptor text its
// NodeIdentity::descriptor_text points at (heap, so moving the pair keeps the address).
struct NodeParts {
    std::unique_ptr<const std::string> descriptor_text;
    std::unique_ptr<ModuleNode> node;
};

// The serial field of DISCOVERY_REPLY holds 16 bytes.
inline constexpr std::size_t kMaxSerial = 16;
inline constexpr std::size_t kMaxName = 32;

// The serial of the n-th spare (n ≥ 1) put in for a module whose first serial was `base`:
// base + "-r" + n, the base cut short from its end so that the whole stays within kMaxSerial
// ("module-serial-01", n = 2 → "module-serial-r2"). The suffix always survives: it is what
// tells the master this is another unit.
std::string spare_serial(std::string_view base, unsigned n);

// Identity (name, serial, descriptor text and its BLAKE2b-256 hash) and ModuleNode on `joint`.
// Throws std::invalid_argument naming the module when its name is longer than kMaxName bytes
// or `serial` longer than kMaxSerial or not printable ASCII, std::runtime_error if libsodium cannot initialise.
NodeParts build_node(const ModuleDescriptor& descriptor, const NodeRecipe& recipe, std::string_view serial,
                     drv::JointHardware& joint, rt::SpscRing<TransitionRecord>* transitions,
                     JointAtStart at_start = JointAtStart::make_safe);

}  // namespace vdc::moduled
