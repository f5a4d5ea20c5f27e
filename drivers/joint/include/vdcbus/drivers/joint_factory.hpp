// Choosing a module's joint hardware by URI (vdc-moduled --joint, docs/hardware.md):
//   sim:SHM_NAME            SimulatedJoint on vdc-sim-arm's segment, slot K-1 for module K
//   plugin:PATH.so[:ARGS]   PluginJoint: a driver library with the C ABI of joint_plugin.h
//   cia402:IFACE:NODE_ID    a CiA 402 drive over SocketCAN (when built: cia402_joint.cpp)
// sim and plugin are built into every program that links this. Other drivers add their scheme
// from their own .cpp with register_joint_scheme in a static initializer, e.g.
//   static const bool registered = vdc::drv::register_joint_scheme("cia402", &make_cia402_joint);
// (drivers/joint/CMakeLists.txt links them so that the linker keeps those objects).
#pragma once
#include <functional>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "vdcbus/core/module_descriptor.hpp"
#include "vdcbus/drivers/joint_error.hpp"
#include "vdcbus/drivers/joint_hardware.hpp"

namespace vdc::drv {

// What a driver may know about the module whose joint it opens.
struct JointContext {
    unsigned module;                     // K: 1-based index of the module in the robot file
    const ModuleDescriptor& descriptor;  // module K's entry: limits, drive.scaling, name
};

// Opens the joint from the URI's text after "scheme:". Throws JointUriError (the arguments are
// wrong: say what and what is allowed) or JointOpenError (the hardware cannot be opened);
// make_joint adds the whole URI to either.
using JointFactory = std::function<std::unique_ptr<JointHardware>(std::string_view args, const JointContext&)>;

// Adds a scheme. False (and the first registration kept) when the scheme is already taken or
// is not a valid scheme name (joint_uri.hpp). Safe to call from static initializers.
bool register_joint_scheme(std::string scheme, JointFactory factory);

bool joint_scheme_registered(std::string_view scheme);

// The joint `uri` names, for module `context.module`. Throws JointUriError naming the URI: with
// the allowed forms for a missing or unknown scheme or a known one not built into this program,
// with the scheme's own explanation for bad arguments; JointOpenError naming the URI when its
// hardware cannot be opened.
std::unique_ptr<JointHardware> make_joint(std::string_view uri, const JointContext& context);

// "sim:SHM_NAME, plugin:PATH.so[:ARGS], cia402:IFACE:NODE_ID" and any other registered scheme.
std::string joint_uri_forms();

// One line per form with what it opens, "(not built into this program)" where so: for --help.
std::string joint_uri_help();

}  // namespace vdc::drv
