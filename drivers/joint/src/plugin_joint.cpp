#include "vdcbus/drivers/plugin_joint.hpp"

#include <dlfcn.h>
#include <sys/auxv.h>

#include "vdcbus/drivers/joint_error.hpp"

namespace vdc::drv {

// The C header spells the fault bits again; they must be the same bits.
static_assert(VDC_JOINT_FAULT_ENCODER == fault::encoder && VDC_JOINT_FAULT_OVER_CURRENT == fault::over_current &&
              VDC_JOINT_FAULT_OVER_TEMPERATURE == fault::over_temperature &&
              VDC_JOINT_FAULT_POSITION_LIMIT == fault::position_limit &&
              VDC_JOINT_FAULT_COMMUNICATION == fault::communication &&
              VDC_JOINT_FAULT_MISSED_COMMAND == fault::missed_command &&
              VDC_JOINT_FAULT_DRIVE_INTERNAL == fault::drive_internal);

namespace {

std::string dl_error() {
    const char* e = ::dlerror();
    return e != nullptr ? e : "unknown dlerror";
}

// Where a bare name was looked for. With file capabilities (secure-execution mode) the loader
// ignores LD_LIBRARY_PATH and $ORIGIN, so only a path reaches the build's plugins.
std::string search_hint(const std::string& path) {
    if (path.find('/') != std::string::npos) return "";
    if (::getauxval(AT_SECURE) != 0)
        return " (this program runs with capabilities: the loader ignores LD_LIBRARY_PATH and $ORIGIN; give the "
               "plugin's absolute path)";
    return " (a name without '/' is looked for on LD_LIBRARY_PATH, in the program's RUNPATH and in the system's "
           "library directories; give a path such as ./" + path + ")";
}

// The first function the driver table lacks, or nullptr.
const char* missing_function(const vdc_joint_driver& d) noexcept {
    if (d.read == nullptr) return "read";
    if (d.command_torque == nullptr) return "command_torque";
    if (d.enable == nullptr) return "enable";
    if (d.disable == nullptr) return "disable";
    if (d.set_brake == nullptr) return "set_brake";
    if (d.faults == nullptr) return "faults";
    if (d.clear_faults == nullptr) return "clear_faults";
    if (d.destroy == nullptr) return "destroy";
    return nullptr;
}

}  // namespace

PluginJoint::PluginJoint(const std::string& path, const std::string& args, const vdc_joint_module& module)
    : path_(path) {
    // RTLD_NOW: an unresolved symbol fails here, not in the real-time cycle. RTLD_LOCAL: two
    // plugins may use the same names.
    library_ = ::dlopen(path.c_str(), RTLD_NOW | RTLD_LOCAL);
    if (library_ == nullptr)
        throw JointUriError("plugin " + path + " cannot be loaded: " + dl_error() + search_hint(path));
    try {
        ::dlerror();
        void* sym = ::dlsym(library_, VDC_JOINT_PLUGIN_ENTRY);
        if (sym == nullptr)
            throw JointUriError("plugin " + path + " is not a joint plugin: " + dl_error() + " (it must export " +
                                VDC_JOINT_PLUGIN_ENTRY + ", drivers/joint/include/vdcbus/drivers/joint_plugin.h)");
        const auto entry = reinterpret_cast<vdc_joint_plugin_entry_v1>(sym);
        vdc_joint_plugin_error error{};
        const vdc_joint_driver* d = entry(args.c_str(), &module, VDC_JOINT_PLUGIN_ABI_VERSION, &error);
        if (d == nullptr) {
            error.message[sizeof error.message - 1] = '\0';
            const std::string why = error.message[0] != '\0' ? error.message : "no reason given";
            if (error.kind == VDC_JOINT_PLUGIN_BAD_ARGS)
                throw JointUriError("plugin " + path + ": arguments '" + args + "' refused: " + why);
            throw JointOpenError("plugin " + path + " cannot open its joint: " + why);
        }
        // Only abi_version is read from a driver of another version: nothing else of its
        // layout is known, so it is neither used nor destroyed (its memory is lost).
        if (d->abi_version != VDC_JOINT_PLUGIN_ABI_VERSION)
            throw JointUriError("plugin " + path + " speaks joint plugin ABI version " +
                                std::to_string(d->abi_version) + ", this program speaks version " +
                                std::to_string(VDC_JOINT_PLUGIN_ABI_VERSION) + ": rebuild it against this joint_plugin.h");
        d_ = *d;
        if (const char* missing = missing_function(d_)) {
            if (d_.destroy != nullptr) d_.destroy(d_.context);
            throw JointUriError("plugin " + path + ": its driver has no '" + missing + "' function");
        }
    } catch (...) {
        ::dlclose(library_);
        throw;
    }
}

PluginJoint::~PluginJoint() {
    d_.disable(d_.context);
    d_.set_brake(d_.context, 1);
    d_.destroy(d_.context);
    ::dlclose(library_);
}

bool PluginJoint::read(JointReading& out) noexcept {
    vdc_joint_reading r{};
    if (d_.read(d_.context, &r) == 0) return false;
    out.position = r.position;
    out.velocity = r.velocity;
    out.has_velocity = r.has_velocity != 0;
    out.sample = r.sample;
    return true;
}

bool PluginJoint::command_torque(double torque) noexcept { return d_.command_torque(d_.context, torque) != 0; }
bool PluginJoint::enable() noexcept { return d_.enable(d_.context) != 0; }
void PluginJoint::disable() noexcept { d_.disable(d_.context); }
void PluginJoint::set_brake(bool engaged) noexcept { d_.set_brake(d_.context, engaged ? 1 : 0); }
FaultBits PluginJoint::faults() const noexcept { return d_.faults(d_.context); }
void PluginJoint::clear_faults() noexcept { d_.clear_faults(d_.context); }

}  // namespace vdc::drv
