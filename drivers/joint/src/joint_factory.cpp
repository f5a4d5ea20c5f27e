#include "vdcbus/drivers/joint_factory.hpp"

#include <algorithm>
#include <mutex>
#include <utility>

#include "vdcbus/drivers/joint_uri.hpp"
#include "vdcbus/drivers/plugin_joint.hpp"
#include "vdcbus/drivers/simulated_joint.hpp"

namespace vdc::drv {
namespace {

// The forms a user may write, whether or not this program has the driver: so that the help and
// the errors name them all, and a known but absent driver is reported as such.
struct KnownForm {
    const char* scheme;
    const char* form;
    const char* what;
};
constexpr KnownForm kKnownForms[] = {
    {"sim", "sim:SHM_NAME", "vdc-sim-arm's shared memory /dev/shm/SHM_NAME, slot K-1 for module K"},
    {"plugin", "plugin:PATH.so[:ARGS]",
     "a driver library with the C ABI of joint_plugin.h; ARGS (up to the end) go to the library"},
    {"cia402", "cia402:IFACE:NODE_ID",
     "a CiA 402 drive on SocketCAN interface IFACE, CANopen node NODE_ID; options :key=value (docs/canopen.md)"},
};

std::unique_ptr<JointHardware> make_sim(std::string_view args, const JointContext& c) {
    const std::string shm = parse_sim_args(args);
    if (c.module == 0) throw JointUriError("sim: module index 0 (K counts from 1)");
    try {
        return std::make_unique<SimulatedJoint>(shm, c.module - 1);
    } catch (const std::exception& e) {
        throw JointOpenError(e.what());
    }
}

std::unique_ptr<JointHardware> make_plugin(std::string_view args, const JointContext& c) {
    const PluginArgs p = parse_plugin_args(args);
    const ModuleDescriptor& d = c.descriptor;
    const DriveScaling& s = d.drive.scaling;
    const vdc_joint_module m{c.module,
                             d.name.c_str(),
                             d.limits.position_min,
                             d.limits.position_max,
                             d.limits.velocity,
                             d.limits.torque,
                             s.counts_per_revolution,
                             s.gear_ratio,
                             s.position_offset,
                             s.direction,
                             s.rated_torque};
    return std::make_unique<PluginJoint>(p.path, p.args, m);
}

// Function-local, so a driver's static initializer in another object may register before
// anything else of this file has run.
struct Registry {
    std::mutex mutex;
    std::vector<std::pair<std::string, JointFactory>> schemes;
    Registry() {
        schemes.emplace_back("sim", &make_sim);
        schemes.emplace_back("plugin", &make_plugin);
    }
};

Registry& registry() {
    static Registry r;
    return r;
}

JointFactory find(std::string_view scheme) {
    Registry& r = registry();
    const std::lock_guard lock(r.mutex);
    for (const auto& [name, f] : r.schemes)
        if (name == scheme) return f;
    return {};
}

const KnownForm* known(std::string_view scheme) {
    for (const KnownForm& k : kKnownForms)
        if (scheme == k.scheme) return &k;
    return nullptr;
}

std::vector<std::string> registered() {
    Registry& r = registry();
    const std::lock_guard lock(r.mutex);
    std::vector<std::string> out;
    for (const auto& s : r.schemes) out.push_back(s.first);
    return out;
}

}  // namespace

bool register_joint_scheme(std::string scheme, JointFactory factory) {
    if (!valid_joint_scheme(scheme) || !factory) return false;
    Registry& r = registry();
    const std::lock_guard lock(r.mutex);
    for (const auto& s : r.schemes)
        if (s.first == scheme) return false;
    r.schemes.emplace_back(std::move(scheme), std::move(factory));
    return true;
}

bool joint_scheme_registered(std::string_view scheme) { return static_cast<bool>(find(scheme)); }

std::string joint_uri_forms() {
    std::string out;
    for (const KnownForm& k : kKnownForms) out += (out.empty() ? "" : ", ") + std::string(k.form);
    for (const std::string& s : registered())
        if (known(s) == nullptr) out += ", " + s + ":...";
    return out;
}

std::string joint_uri_help() {
    std::string out;
    for (const KnownForm& k : kKnownForms) {
        out += "  " + std::string(k.form) + "  " + k.what;
        if (!joint_scheme_registered(k.scheme)) out += " (not built into this program)";
        out += "\n";
    }
    for (const std::string& s : registered())
        if (known(s) == nullptr) out += "  " + s + ":...  a driver built into this program\n";
    return out;
}

std::unique_ptr<JointHardware> make_joint(std::string_view uri, const JointContext& context) {
    const std::string u(uri);
    const auto bad = [&](const std::string& problem) {
        return JointUriError("joint '" + u + "': " + problem + " (allowed: " + joint_uri_forms() + ")");
    };
    JointUri parts;
    try {
        parts = split_joint_uri(uri);
    } catch (const JointUriError& e) {
        throw bad(e.what());
    }
    const JointFactory factory = find(parts.scheme);
    if (!factory) {
        if (known(parts.scheme) != nullptr)
            throw bad("the " + parts.scheme + " driver is not built into this program");
        throw bad("unknown scheme '" + parts.scheme + "'");
    }
    std::unique_ptr<JointHardware> joint;
    try {
        joint = factory(parts.args, context);
    } catch (const JointUriError& e) {  // the scheme's own words say what its arguments allow
        throw JointUriError("joint '" + u + "': " + e.what());
    } catch (const std::exception& e) {  // JointOpenError, or anything else a driver throws
        throw JointOpenError("joint '" + u + "': " + e.what());
    }
    if (!joint) throw JointOpenError("joint '" + u + "': the " + parts.scheme + " driver opened nothing");
    return joint;
}

}  // namespace vdc::drv
